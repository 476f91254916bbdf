"""The gains of the law (54)-(55): ``k_p``, ``alpha_x``, ``alpha_r``, ``K_s`` and ``L_d``.

``K_s`` and ``L_d`` are diagonal in regfb (the paper asks for positive definite matrices); a spec
gives one entry per diagonal element or one entry for all of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from regfb_codegen.spec.types import Spec

__all__ = ["ControllerGains", "adaptation_gain", "controller_gains", "diagonal_gain", "gain_names"]


def diagonal_gain(values: Sequence[float], n: int, spec: Spec, key: str) -> ca.DM:
    """The n x n diagonal gain matrix of a spec entry.

    Parameters
    ----------
    values : sequence of float
        One entry (repeated n times) or n entries.
    n : int
        Size of the matrix.
    spec : Spec
        The spec, for the location of an error.
    key : str
        Key path of ``values`` in the spec.

    Returns
    -------
    casadi.DM
        ``diag(values)``.

    Raises
    ------
    SpecError
        If ``values`` has neither 1 nor n entries.
    """
    vals = list(values)
    if len(vals) == 1:
        vals = vals * n
    if len(vals) != n:
        raise spec.error(key, f"expected 1 or {n} entries, found {len(vals)}")
    return ca.diag(ca.DM(vals))


@dataclass(frozen=True)
class ControllerGains:
    """The gains of the control law (54): scalars ``k_p``, ``alpha_x``, ``alpha_r`` and ``K_s``."""

    k_p: float
    alpha_x: float
    alpha_r: float
    K_s: ca.DM


def controller_gains(spec: Spec) -> ControllerGains:
    """The gains of (54) from ``controller`` of a spec (``K_s``: n x n diagonal).

    Parameters
    ----------
    spec : Spec
        A validated spec.

    Returns
    -------
    ControllerGains
        ``k_p``, ``alpha_x``, ``alpha_r`` and the diagonal ``K_s``.
    """
    ctl = spec.controller
    K_s = diagonal_gain(ctl.K_s, spec.robot.n, spec, "controller.K_s")
    return ControllerGains(k_p=ctl.k_p, alpha_x=ctl.alpha_x, alpha_r=ctl.alpha_r, K_s=K_s)


def adaptation_gain(spec: Spec, p: int) -> ca.DM:
    """``L_d`` of the adaptation law (55): p x p diagonal, one entry per base parameter.

    Parameters
    ----------
    spec : Spec
        A validated spec.
    p : int
        Number of base parameters.

    Returns
    -------
    casadi.DM
        The diagonal ``L_d``.
    """
    return diagonal_gain(spec.adaptation.L_d, p, spec, "adaptation.L_d")


def gain_names(n: int, p: int) -> tuple[str, ...]:
    """Names of the entries of the runtime gain vector (``codegen.gains: runtime``).

    Parameters
    ----------
    n : int
        Number of joints.
    p : int
        Number of base parameters.

    Returns
    -------
    tuple of str
        ``k_p``, ``alpha_x``, ``alpha_r``, ``K_s[0..n-1]``, ``L_d[0..p-1]`` (3 + n + p names).
    """
    return ("k_p", "alpha_x", "alpha_r", *[f"K_s[{i}]" for i in range(n)],
            *[f"L_d[{i}]" for i in range(p)])
