"""Section ``description``: free text about the spec, several lines allowed (docs/spec.md, Top
level and Names and free text); it reaches generated files only escaped
(:mod:`regfb_codegen.core.escape`).
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.load.checker import Checker
from regfb_codegen.load.state import LoadState

__all__ = ["KEY", "read"]

#: The top-level key this module reads.
KEY = "description"


def read(value: Any, chk: Checker, state: LoadState) -> str:
    """Read ``description`` (optional: the builder passes ``""`` when it is absent).

    Parameters
    ----------
    value : Any
        The plain YAML data under ``description``; ``null`` reads as ``""``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Not used (the description tells later sections nothing).

    Returns
    -------
    str
        The text, stripped of leading and trailing white space.

    Raises
    ------
    SpecError
        If it is not printable text (:meth:`Checker.text`).
    """
    if value is None:
        value = ""
    return chk.text(value, "description", lines=True).strip()
