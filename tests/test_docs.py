"""The repository stands alone and its theory page is true to the code.

- No product file (code, templates, docs, specs, tests, benchmarks, scripts, CI; ``generated/`` is
  checked by its freshness test instead) points outside the repository into the design folder
  it was written from, or cites a tracker entry instead of the paper or the docs.
- ``docs/theory.md``: every relative link resolves (file, and heading anchor where one is given);
  every ``module.function`` it links exists in ``regfb_codegen`` and is public; every equation the
  page promises is written out; README and docs/spec.md link to it.
"""

from __future__ import annotations

import importlib
import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THEORY = ROOT / "docs" / "theory.md"

#: Product text: these folders (recursively) and top-level files.
PRODUCT_DIRS = ("regfb_codegen", "templates", "docs", "specs", "tests", "bench", "scripts", ".ci")
PRODUCT_FILES = ("README.md", "BENCHMARKS.md", "pyproject.toml", "constraints.txt")
SKIP_PARTS = {"__pycache__", ".pytest_cache"}

# Built so that this file's own source matches none of them (it is scanned too).
OUTSIDE = re.compile("|".join(re.escape(s) for s in ("../" + "shared", "shared" + "/design",
                                                     "shared" + "/paper")))
TRACKER = re.compile(r"\bissues?\s+#?\d+\b|\bthe\s+issue's\b", re.IGNORECASE)


def _product_files() -> list[Path]:
    files = [ROOT / f for f in PRODUCT_FILES if (ROOT / f).is_file()]
    for d in PRODUCT_DIRS:
        files += [p for p in sorted((ROOT / d).rglob("*"))
                  if p.is_file() and not SKIP_PARTS & set(p.relative_to(ROOT).parts)]
    return files


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data:
        return None  # binary (figures, archives)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _hits(pattern: re.Pattern[str]) -> list[str]:
    out = []
    for path in _product_files():
        text = _text(path)
        if text is None:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            m = pattern.search(line)
            if m:
                out.append(f"{path.relative_to(ROOT)}:{lineno}: {m.group(0)!r}")
    return out


def test_the_scan_covers_the_product_text():
    names = {p.relative_to(ROOT).as_posix() for p in _product_files()}
    for must in ("README.md", "docs/theory.md", "docs/spec.md", "specs/paper_5_1_singularity.yaml",
                 "templates/c_firmware.h.j2", "regfb_codegen/model/build.py", "tests/test_docs.py",
                 "tests/malformed/sensor_r_cartesian.yaml"):
        assert must in names


def test_patterns_find_what_they_are_meant_to_find():
    # the positive examples are assembled here, so that this file passes its own scan
    assert OUTSIDE.search("(see .." + "/" + "shared" + "/design/equations.md)")
    assert OUTSIDE.search("shared" + "/paper/regional_feedback_paper.txt")
    assert not OUTSIDE.search("a shared library, shared by both bodies")
    issue = "issue"
    for s in (f"({issue} 3, Sec. 4)", f"{issue.title()} 5.", f"{issue} #12", f"{issue}s 2",
              f"the {issue}'s target"):
        assert TRACKER.search(s), s
    for s in (f"an {issue} with 3 links", f"t{issue} 3", f"{issue}3", f"the {issue}s"):
        assert not TRACKER.search(s), s


def test_no_pointer_outside_the_repository():
    hits = _hits(OUTSIDE)
    assert not hits, "point to docs/theory.md or the paper instead:\n" + "\n".join(hits)


def test_no_tracker_reference_in_product_text():
    hits = _hits(TRACKER)
    assert not hits, "cite the paper or the docs instead:\n" + "\n".join(hits)


# ---- docs/theory.md ------------------------------------------------------------------------------

LINK = re.compile(r"(?<!!)\[([^\]]+)\]\(([^)\s]+)\)")


def _links(path: Path) -> list[tuple[str, str]]:
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # no links inside code blocks
    return LINK.findall(text)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = heading.strip().lower()
    s = "".join(c for c in s if c in " -_" or unicodedata.category(c)[0] in "LN")
    return s.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(re.sub(r"[`*]", "", h)) for h in re.findall(r"^#{1,6}\s+(.*)$", text, re.M)}


def test_slug_matches_github():
    assert _slug("Deviations from the paper") == "deviations-from-the-paper"
    assert _slug("Reference velocity and sliding vector, Eq. (53)") == \
        "reference-velocity-and-sliding-vector-eq-53"
    assert _slug("Task variables and their Jacobians, Eqs. (3)–(6)") == \
        "task-variables-and-their-jacobians-eqs-36"


def test_theory_links_resolve():
    links = _links(THEORY)
    assert len(links) > 30
    for text, target in links:
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # absolute URL: not followed here
            continue
        file_part, _, anchor = target.partition("#")
        dest = (THEORY.parent / file_part).resolve() if file_part else THEORY
        assert dest.exists(), f"[{text}]({target}): {dest} does not exist"
        assert ROOT in dest.parents or dest == ROOT, f"[{text}]({target}) leaves the repository"
        if anchor:
            assert dest.suffix == ".md", f"[{text}]({target}): anchor into a non-Markdown file"
            assert anchor in _anchors(dest), f"[{text}]({target}): no heading #{anchor}"


def test_theory_names_existing_public_functions():
    named = 0
    for text, target in _links(THEORY):
        dest = (THEORY.parent / target.partition("#")[0]).resolve()
        if ROOT / "regfb_codegen" not in dest.parents or dest.suffix != ".py":
            continue
        m = re.fullmatch(r"`(\w+)\.(\w+)`", text)
        if m is None:  # a link to a module file or a folder without a function name
            assert re.fullmatch(r"`(regfb_codegen/)?[\w/]+(\.py|/)`", text), f"[{text}]({target})"
            continue
        module, name = m.groups()
        parts = dest.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":  # a package: named by its folder
            parts = parts[:-1]
        assert module == parts[-1], f"[{text}]({target}): {module} is not {dest.name}"
        dotted = ".".join(parts)
        mod = importlib.import_module(dotted)
        assert hasattr(mod, name), f"{dotted} has no {name}"
        assert name in getattr(mod, "__all__", ()), f"{dotted}.{name} is not public"
        named += 1
    assert named >= 25


#: The equations the page writes out (the tag of each display formula).
PROMISED = ("1", "2", "3", "4", "7", "8", "10–11", "12", "15", "18", "19", "22", "23", "27", "28–29",
            "32", "33", "34", "35", "37", "38", "39", "40", "41", "47", "48", "49", "50", "51",
            "52", "53", "54", "55", "56", "57", "58", "59", "A.1", "A.2", "A.3")


@pytest.mark.parametrize("eq", PROMISED)
def test_theory_writes_out_equation(eq):
    assert f"\\tag{{{eq}}}" in THEORY.read_text(encoding="utf-8")


def test_theory_cites_the_paper_and_is_linked():
    text = THEORY.read_text(encoding="utf-8")
    assert "Xiang Li and Chien Chern Cheah" in text
    assert '"Global task-space adaptive control of robot"' in text and "*Automatica* 49(1), 2013" in text
    readme = ROOT / "README.md"
    assert ("docs/theory.md", "docs/theory.md") in [(t, g) for t, g in _links(readme)]
    spec_doc = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    assert "Equation numbers are those of the paper, see\n[docs/theory.md](theory.md)" in spec_doc
