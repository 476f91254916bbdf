"""Section ``adaptation``: the adaptation law, Eq. (55) (docs/spec.md, ``adaptation``): the
diagonal of L_d and the initial estimate theta0 (``nominal``: the robot's own parameters).
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.load.checker import Checker
from regfb_codegen.load.messages import describe, did_you_mean
from regfb_codegen.load.state import LoadState
from regfb_codegen.spec.types import Adaptation

__all__ = ["KEY", "read"]

#: The top-level key this module reads.
KEY = "adaptation"


def read(value: Any, chk: Checker, state: LoadState) -> Adaptation:
    """Read ``adaptation``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``adaptation``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Not used.

    Returns
    -------
    Adaptation
        L_d and theta0 (``None`` for ``nominal``).

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    m = c.mapping(value, "adaptation", ("L_d",), ("theta0",))
    L_d = c.vector(
        m["L_d"],
        "adaptation.L_d",
        "L_d",
        min_length=1,
        why=" (the diagonal of L_d, or one value for all)",
        gt=0,
    )
    raw = m.get("theta0", "nominal")
    theta0: tuple[float, ...] | None
    if isinstance(raw, list):
        theta0 = c.vector(raw, "adaptation.theta0", "theta0", min_length=1)
    elif raw == "nominal":
        theta0 = None
    else:
        hint = did_you_mean(raw, ["nominal"]) if isinstance(raw, str) else ""
        raise c.error(
            "adaptation.theta0",
            f"expected 'nominal' or a list of numbers, found {describe(raw)}"
            + (f" ({hint.strip()})" if hint else ""),
        )
    return Adaptation(L_d=L_d, theta0=theta0)
