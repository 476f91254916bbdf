"""Section ``name``: the spec's name, which becomes the folder ``generated/<name>/``
(docs/spec.md, Top level and Names and free text). Sets ``state.name`` (the default C prefix is
derived from it).
"""

from __future__ import annotations

import re
from typing import Any

from regfb_codegen.core.reserved import name_problem
from regfb_codegen.load.checker import Checker
from regfb_codegen.load.messages import describe
from regfb_codegen.load.state import LoadState

__all__ = ["KEY", "read", "NAME_RE", "MAX_NAME"]

#: The top-level key this module reads.
KEY = "name"

NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
MAX_NAME = 100


def read(value: Any, chk: Checker, state: LoadState) -> str:
    """Read ``name``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``name``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Receives ``name``.

    Returns
    -------
    str
        A name of letters, digits, ``_``, ``.`` and ``-`` that is a safe folder name
        (:func:`regfb_codegen.core.reserved.name_problem`).

    Raises
    ------
    SpecError
        If it is not such a name.
    """
    c = chk
    name = c.string(value, "name", "a name (a string)")
    if len(name) > MAX_NAME or not NAME_RE.fullmatch(name):
        raise c.error(
            "name",
            "expected a name of letters, digits, '_', '.' and '-' that does not start with "
            f"'.' or '-' (at most {MAX_NAME} characters; it becomes a folder name), found "
            f"{describe(name)}",
        )
    c.identifier_problem("name", "", name, name_problem(name))
    state.name = name
    return name
