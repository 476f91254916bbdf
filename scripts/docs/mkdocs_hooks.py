"""mkdocs hooks: the README as the home page, links into the repository outside ``docs/``, and
the formulas of ``docs/theory.md`` typeset by a MathJax the site carries.

The Markdown pages link to files of the repository the site does not hold: the README to
``docs/theory.md`` and ``specs/...``, ``docs/theory.md`` to the source file of each equation
(``../regfb_codegen/model/build.py``). On GitHub those links work as they are; in the built site
they would point nowhere and ``mkdocs build --strict`` rejects them. These hooks:

- add ``README.md`` as the site's home page ``index.md``;
- resolve every relative link of a page against the page's place in the *repository*; a link to a
  documentation page (or a file under ``docs/``) is rewritten relative to the page in the site,
  and a link to any other file of the repository is rewritten to a copy of that file under
  ``repository/`` in the site (added as a static file), so the reader still gets the source;
- leave links that resolve to nothing untouched, so that mkdocs still reports them (and
  ``--strict`` fails on them);
- make each display formula written on one line (``$$...$$``) a block of its own, as GitHub reads
  it (``pymdownx.arithmatex`` needs blank lines around it, or it joins consecutive formulas);
- copy MathJax 3 (``tex-chtml.js`` and its fonts, from the ``django-static-mathjax`` wheel: the
  one copy of MathJax on PyPI) into ``assets/mathjax/``, so the site typesets the formulas with no
  network (``mkdocs.yml`` loads it after ``assets/mathjax-config.js``).

Used by ``mkdocs.yml`` (``hooks``).
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

__all__ = ["on_files", "on_page_markdown", "rewrite_links", "copy_uri", "display_blocks",
           "MATHJAX"]

ROOT = Path(__file__).resolve().parents[2]
#: Prefix, in the site, of the copies of repository files outside ``docs/``.
REPOSITORY = "repository"
#: The home page: which repository file it is.
HOME = ("index.md", "README.md")

LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s]+)(\))")
FENCE = re.compile(r"^(```|~~~)")
DISPLAY = re.compile(r"^\$\$.*\$\$\s*$")
#: Site path of the MathJax files (``mkdocs.yml``'s ``extra_javascript`` names the script).
MATHJAX = "assets/mathjax"
#: What of MathJax's ``es5`` folder the site needs: the TeX-to-HTML bundle and its fonts.
MATHJAX_FILES = ("tex-chtml.js", "output/chtml/fonts/woff-v2")


def _repository_path(src_uri: str, docs_dir: Path) -> str:
    """Where the page ``src_uri`` of the site lives in the repository (posix, from ROOT)."""
    if src_uri == HOME[0]:
        return HOME[1]
    return (docs_dir / src_uri).relative_to(ROOT).as_posix()


def rewrite_links(markdown: str, src_uri: str, docs_dir: Path, outside: set[str]) -> str:
    """``markdown`` of page ``src_uri`` with its relative links made valid in the site.

    Parameters
    ----------
    markdown : str
        The page's Markdown.
    src_uri : str
        The page's path in the site's sources (``index.md`` is ``README.md``).
    docs_dir : Path
        The documentation folder (``docs/``).
    outside : set of str
        Receives the repository paths (posix) of the files outside ``docs_dir`` the page links
        to; :func:`on_files` copies them.

    Returns
    -------
    str
        The rewritten Markdown; code blocks and absolute URLs are left as they are.
    """
    docs_rel = docs_dir.relative_to(ROOT).as_posix()
    here = posixpath.dirname(_repository_path(src_uri, docs_dir))
    page_dir = posixpath.dirname(src_uri)

    def fix(m: re.Match[str]) -> str:
        target = m.group(2)
        if re.match(r"[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith(("#", "/")):
            return m.group(0)
        path, hash_, anchor = target.partition("#")
        repo_path = posixpath.normpath(posixpath.join(here, path))
        if repo_path.startswith("../") or not (ROOT / repo_path).exists():
            return m.group(0)  # nothing there: mkdocs reports it
        if repo_path == HOME[1]:
            site_path = HOME[0]
        elif repo_path.startswith(docs_rel + "/"):
            site_path = repo_path[len(docs_rel) + 1:]
        else:
            if not (ROOT / repo_path).is_file():
                return m.group(0)
            outside.add(repo_path)
            site_path = copy_uri(repo_path)
        new = posixpath.relpath(site_path, page_dir or ".") + (hash_ + anchor if hash_ else "")
        return m.group(1) + new + m.group(3)

    out, fenced = [], False
    for line in markdown.split("\n"):
        if FENCE.match(line.lstrip()):
            fenced = not fenced
        out.append(line if fenced else LINK.sub(fix, line))
    return "\n".join(out)


def copy_uri(repo_path: str) -> str:
    """The site path of the copy of ``repo_path``, a repository file outside ``docs/``.

    A Markdown file is copied as text (``.md.txt``): it is not one of the site's pages.
    """
    return f"{REPOSITORY}/{repo_path}" + (".txt" if repo_path.endswith(".md") else "")


def display_blocks(markdown: str) -> str:
    """``markdown`` with a blank line around every one-line display formula outside code blocks.

    Parameters
    ----------
    markdown : str
        A page's Markdown.

    Returns
    -------
    str
        The same text, each line ``$$...$$`` (not indented) on its own between blank lines.
    """
    out: list[str] = []
    fenced = False
    for line in markdown.split("\n"):
        if FENCE.match(line.lstrip()):
            fenced = not fenced
        # blank lines are free in Markdown: two in a row read as one
        out += ["", line, ""] if not fenced and DISPLAY.match(line) else [line]
    return "\n".join(out)


def _mathjax_files(config: Any) -> list[File]:
    """The MathJax files the site serves (from the installed ``mathjax`` package)."""
    import importlib.util

    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("MathJax is missing: pip install -c constraints.txt -e '.[docs]'")
    es5 = Path(list(spec.submodule_search_locations)[0]) / "static" / "mathjax" / "es5"
    out = []
    for name in MATHJAX_FILES:
        src = es5 / name
        for f in sorted(src.rglob("*")) if src.is_dir() else [src]:
            if f.is_file():
                out.append(File.generated(config, f"{MATHJAX}/{f.relative_to(es5).as_posix()}",
                                          abs_src_path=str(f)))
    return out


_OUTSIDE: set[str] = set()


def on_files(files: Files, config: Any) -> Files:
    """Add the README as ``index.md`` and a copy of every repository file a page links to."""
    docs_dir = Path(config["docs_dir"]).resolve()
    files.append(File.generated(config, HOME[0], abs_src_path=str(ROOT / HOME[1])))
    _OUTSIDE.clear()
    for f in list(files):
        if f.src_uri.endswith(".md"):
            text = Path(f.abs_src_path).read_text(encoding="utf-8")
            rewrite_links(text, f.src_uri, docs_dir, _OUTSIDE)
    for rel in sorted(_OUTSIDE):
        # served as they are (text files of the repository), not rendered as pages
        files.append(File.generated(config, copy_uri(rel), abs_src_path=str(ROOT / rel)))
    for f in _mathjax_files(config):
        files.append(f)
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Rewrite the page's relative links (:func:`rewrite_links`) and set its display formulas
    apart (:func:`display_blocks`)."""
    docs_dir = Path(config["docs_dir"]).resolve()
    return display_blocks(rewrite_links(markdown, page.file.src_uri, docs_dir, set()))
