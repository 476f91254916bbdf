"""Section ``potential``: the order N of all potentials, Eqs. (28)-(29), (35), (38)-(39)
(docs/spec.md, ``potential``).
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.core.limits import MAX_ORDER
from regfb_codegen.load.checker import Checker
from regfb_codegen.load.state import LoadState

__all__ = ["KEY", "read"]

#: The top-level key this module reads.
KEY = "potential"


def read(value: Any, chk: Checker, state: LoadState) -> int:
    """Read ``potential``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``potential``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Not used.

    Returns
    -------
    int
        N, an even integer >= 2 (at most :data:`regfb_codegen.core.limits.MAX_ORDER`).

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    return c.integer(
        c.mapping(value, "potential", ("order",))["order"],
        "potential.order",
        "order",
        even=True,
        ge=2,
        cap=MAX_ORDER,
    )
