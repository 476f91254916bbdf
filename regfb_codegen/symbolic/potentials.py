"""Potentials and regional errors, Eqs. (28)-(46).

``P_R(r)`` and ``P_D(x; x_d)`` are built as SX expressions of task-space symbols; the regional
errors are their gradients by automatic differentiation (Eqs. 33 and 41), with ``x_d`` held as a
given (a separate symbol), as the paper's partial derivative requires. The explicit gradients
(42)-(45) are checked against these in the test suite.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from regfb_codegen.spec.types import DesiredExternal, DesiredInternal, Feature, TaskRegion
from regfb_codegen.symbolic.regions import RegionComponent, superellipse, task_function

__all__ = [
    "reaching_potential",
    "external_potential",
    "internal_potential",
    "internal_potential_max",
    "task_potential",
    "desired_potential",
]


def reaching_potential(components: Sequence[RegionComponent], N: int) -> ca.SX:
    """``sum_i [P_Ei(r) + sum_j P_Iij(r)]`` of Eq. (32) without the factor ``k_p alpha_r``.

    ``P_E = k_r/N max(0, h)^N`` (28), ``P_I = k_r/N min(0, h)^N`` (29); a vector-valued region
    such as Eq. (15) contributes one term per component.
    """
    total = ca.SX(0)
    for c in components:
        clip = ca.fmax(0, c.h) if c.side == "external" else ca.fmin(0, c.h)
        total += c.k_r / N * clip**N
    return total


def external_potential(x: ca.SX, reg: DesiredExternal, N: int) -> ca.SX:
    """``P_Ei(x) = k_xE/N^2 {min[0, [min(0, f_E)]^N - (kappa^n - 1)^N]}^N``, Eq. (35)."""
    f = superellipse(x, reg.center, reg.semi_axes, reg.order)
    c = (reg.kappa**reg.order - 1.0) ** N
    return reg.k_x / N**2 * ca.fmin(0, ca.fmin(0, f) ** N - c) ** N


def internal_potential(x: ca.SX, reg: DesiredInternal, N: int) -> ca.SX:
    """``P_Iij(x) = k_xI/N^2 {min[0, [min(0, f_Ir)]^N - (1/kappa^n - 1)^N]}^N``, Eq. (38)."""
    f_r = superellipse(x, reg.center, reg.semi_axes, reg.order, scale=reg.kappa)
    c = (1.0 / reg.kappa**reg.order - 1.0) ** N
    return reg.k_x / N**2 * ca.fmin(0, ca.fmin(0, f_r) ** N - c) ** N


def internal_potential_max(reg: DesiredInternal, N: int) -> float:
    """The value of (38) outside the reference region: ``k_xI/N^2 (1/kappa^n - 1)^{N^2}``."""
    return reg.k_x / N**2 * (1.0 / reg.kappa**reg.order - 1.0) ** (N * N)


def task_potential(x: ca.SX, x_d: ca.SX, task: TaskRegion, N: int) -> ca.SX:
    """``P_Ti(x) = k_T/N {1 - [min(0, f_T)]^N}``, Eq. (39)."""
    return task.k_T / N * (1 - ca.fmin(0, task_function(x, x_d, task)) ** N)


def desired_potential(
    xs: Sequence[ca.SX], xds: Sequence[ca.SX], features: Sequence[Feature], N: int
) -> ca.SX:
    """The brace of Eq. (40), i.e. ``P_D / (k_p alpha_x)``:

    ``sum_i { P_i prod_j P_Iij + sum_j k_cij [P_Iij,max - P_Iij] }`` with ``P_i = P_Ti + P_Ei``;
    Eq. (46) when feature i has no internal region.
    """
    total = ca.SX(0)
    for x, x_d, ft in zip(xs, xds, features, strict=True):
        p_i = task_potential(x, x_d, ft.task, N) + external_potential(x, ft.external, N)
        prod = ca.SX(1)
        offset = ca.SX(0)
        for reg in ft.internal:
            p_ij = internal_potential(x, reg, N)
            prod = prod * p_ij
            offset += reg.k_c * (internal_potential_max(reg, N) - p_ij)
        total += p_i * prod + offset
    return total


