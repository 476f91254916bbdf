"""Section ``controller``: the gains of the control law, Eqs. (53)-(54) (docs/spec.md,
``controller``): k_p, alpha_x, alpha_r and the diagonal of K_s (one per joint).
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.load.checker import Checker
from regfb_codegen.load.state import LoadState
from regfb_codegen.spec.types import Controller

__all__ = ["KEY", "read"]

#: The top-level key this module reads.
KEY = "controller"


def read(value: Any, chk: Checker, state: LoadState) -> Controller:
    """Read ``controller``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``controller``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Gives ``n``.

    Returns
    -------
    Controller
        The gains, each > 0.

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    m = c.mapping(value, "controller", ("k_p", "alpha_x", "alpha_r", "K_s"))
    return Controller(
        k_p=c.number(m["k_p"], "controller.k_p", "k_p", gt=0),
        alpha_x=c.number(m["alpha_x"], "controller.alpha_x", "alpha_x", gt=0),
        alpha_r=c.number(m["alpha_r"], "controller.alpha_r", "alpha_r", gt=0),
        K_s=c.vector(
            m["K_s"],
            "controller.K_s",
            "K_s",
            length=state.n,
            why=f" (the diagonal of K_s, one per joint: {state.n} joints)",
            gt=0,
        ),
    )
