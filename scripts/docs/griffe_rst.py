"""A griffe extension: the reStructuredText bits of regfb's numpydoc docstrings as Markdown.

regfb's docstrings follow numpydoc, which is reStructuredText: cross-reference roles
(``:func:`simulate```, ``:class:`~regfb_codegen.spec.Spec```), simple tables framed by ``===``
lines (the function contract of :mod:`regfb_codegen.model.model`, the exit statuses of
:mod:`regfb_codegen.errors`) and ``::`` literal blocks. mkdocstrings renders docstrings as
Markdown, where a role would show as ``:func:`` text and a table would run into one paragraph.
This extension rewrites them when griffe loads an object (the source files are not changed):

- a role becomes a code span of its target (``~`` keeps the last dotted component, as in Sphinx);
- a simple table becomes a fenced block, character for character (its columns stay aligned);
- a paragraph ending in ``::`` ends in ``:`` (the indented block after it is already a Markdown
  code block);
- a module or class attribute without a docstring takes the ``#:`` comment lines right above it
  (the Sphinx convention regfb uses for constants, e.g. ``BACKENDS``), so it is documented too.

Used by ``mkdocs.yml`` (``plugins.mkdocstrings.handlers.python.options.extensions``).
"""

from __future__ import annotations

import re
from typing import Any

from griffe import Attribute, Docstring, Extension, Object

__all__ = ["RstToMarkdown", "rst_to_markdown", "comment_docstring"]

ROLE = re.compile(r":(?:py:)?(?:func|class|mod|data|attr|meth|exc|obj|const|term):`(~?)([^`]+)`")
BORDER = re.compile(r"^\s*=+( +=+)+\s*$")


def _role(m: re.Match[str]) -> str:
    target = m.group(2).strip()
    if m.group(1):
        target = target.rsplit(".", 1)[-1]
    return f"`{target}`"


def _tables(lines: list[str]) -> list[str]:
    """Fence every simple table: top border, header, border, rows, bottom border."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        if BORDER.match(lines[i]):
            borders = [j for j in range(i, len(lines)) if BORDER.match(lines[j])][:3]
            if len(borders) == 3:
                end = borders[2]
                out += ["```text", *lines[i:end + 1], "```"]
                i = end + 1
                continue
        out.append(lines[i])
        i += 1
    return out


def comment_docstring(lines: list[str], lineno: int) -> str | None:
    """The ``#:`` comment block right above line ``lineno`` (1-based) of ``lines``, if any.

    Parameters
    ----------
    lines : list of str
        The source lines of the module.
    lineno : int
        The first line of the attribute's assignment.

    Returns
    -------
    str or None
        The comment text without the ``#:`` markers, ``None`` when there is no such block.
    """
    block: list[str] = []
    i = lineno - 2
    while i >= 0 and lines[i].lstrip().startswith("#:"):
        block.insert(0, lines[i].lstrip()[2:].strip())
        i -= 1
    return "\n".join(block) if block else None


def rst_to_markdown(text: str) -> str:
    """The docstring ``text`` with roles, simple tables and ``::`` rewritten for Markdown.

    Parameters
    ----------
    text : str
        A docstring, as griffe holds it (dedented).

    Returns
    -------
    str
        The same text where reStructuredText constructs are replaced as the module docstring
        says; text without them is returned unchanged.
    """
    text = ROLE.sub(_role, text)
    out, fenced = [], False
    for line in _tables(text.split("\n")):
        if line.startswith("```"):
            fenced = not fenced
        out.append(line if fenced else re.sub(r"(\S)::$", r"\1:", line))
    return "\n".join(out)


class RstToMarkdown(Extension):
    """Rewrite each docstring with :func:`rst_to_markdown` as griffe visits its object (and give
    ``#:``-commented attributes their comment as docstring)."""

    def on_instance(self, *, obj: Object, **kwargs: Any) -> None:
        if obj.docstring is None and isinstance(obj, Attribute) and obj.lineno is not None:
            try:
                lines = obj.module.lines
            except Exception:  # no source (a compiled module): nothing to read
                lines = []
            text = comment_docstring(lines, obj.lineno) if lines else None
            if text is not None:
                obj.docstring = Docstring(text, lineno=obj.lineno, parent=obj)
        if obj.docstring is not None:
            obj.docstring.value = rst_to_markdown(obj.docstring.value)
