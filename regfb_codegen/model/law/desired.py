"""The weight factor, Eqs. (A.1)-(A.3), and the desired trajectory with its terms, Eqs. (48)-(52).

``x_di = x_ci + w_i(x_i) x_vi(t)`` (49) blends the constant part ``x_c`` and the time-varying part
``x_v`` of the trajectory (48) by the weight factor ``w_i`` of Appendix A, so that ``x_d`` is at
rest wherever the weight is zero (47). ``dx_a/dt = A dx/dt + xd_f`` (51) with the block-diagonal
``A`` of (52): the terms of the reference velocity (53).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from regfb_codegen.core.expr import parse_expression
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.task import FeatureBlocks
from regfb_codegen.spec.types import Feature, Spec
from regfb_codegen.symbolic.regions import task_speed_ratio, weight

__all__ = ["Desired", "DesiredTerms", "Trajectory", "desired_terms", "trajectory",
           "weight_and_desired"]


@dataclass(frozen=True)
class Trajectory:
    """The desired trajectory (48): constant part ``x_c``, time-varying part ``x_v(t)`` and its
    time derivative ``xv_dot`` (by automatic differentiation of the spec's expressions)."""

    x_c: ca.DM
    x_v: ca.SX
    xv_dot: ca.SX


def trajectory(spec: Spec, sym: Symbols, blocks: FeatureBlocks) -> Trajectory:
    """The parts of the desired trajectory (48) of every feature point.

    Parameters
    ----------
    spec : Spec
        A validated spec.
    sym : Symbols
        The law's symbols (``t``).
    blocks : FeatureBlocks
        The feature-point blocks.

    Returns
    -------
    Trajectory
        ``x_c``, ``x_v(t)`` and ``dx_v/dt``.

    Raises
    ------
    SpecError
        If a constant part is not strictly inside its task region (27): on its boundary the
        ratio of (50) divides by zero.
    """
    xv_parts, xc_parts = [], []
    for i, ft in enumerate(spec.features):
        tr = ft.trajectory
        for k, text in enumerate(tr.varying):
            xv_parts.append(parse_expression(text, ["t"]).casadi({"t": sym.t}))
            xc_parts.append(tr.constant[k])
        for k in range(blocks.dims[i]):
            if not ft.task.lower[k] < tr.constant[k] < ft.task.upper[k]:
                raise spec.error(
                    "trajectory.constant",
                    f"the constant part x_c[{k}] = {tr.constant[k]} must lie strictly inside the "
                    f"task region ({ft.task.lower[k]}, {ft.task.upper[k]}) (Eq. 27)",
                )
    x_v = ca.vertcat(*xv_parts)
    x_c = ca.DM(xc_parts)
    xv_dot = ca.jacobian(x_v, sym.t)
    return Trajectory(x_c=x_c, x_v=x_v, xv_dot=xv_dot)


@dataclass(frozen=True)
class DesiredTerms:
    """``x_d`` (49), the nominal ``x_c + x_v`` (48), ``A`` (51)-(52) and ``xd_f`` (51)."""

    x_d: ca.SX
    x_d_nominal: ca.SX
    A: ca.SX
    xd_f: ca.SX


def desired_terms(features: Sequence[Feature], blocks: FeatureBlocks, x: ca.SX,
                  traj: Trajectory, w: ca.SX, dw_dx: ca.SX) -> DesiredTerms:
    """``x_d`` (49), the nominal ``x_d`` (48), ``A`` and ``xd_f`` of (51)-(52) for a weight w(x).

    Block i of ``A`` is the rank-one product ``u_i (dw_i/dx_i)^T`` with
    ``u_i = x_vi * (x_bi - x_i) / (x_bi - x_di)`` (elementwise), the ratio of (50) with the
    per-side boundaries ``x_b`` of the task region (27).

    Parameters
    ----------
    features : sequence of Feature
        The spec's feature points (their task regions).
    blocks : FeatureBlocks
        The feature-point blocks.
    x : casadi.SX
        The task variable ``x``.
    traj : Trajectory
        The desired trajectory's parts.
    w : casadi.SX
        The weight of each feature point (m).
    dw_dx : casadi.SX
        Its Jacobian (m x nx).

    Returns
    -------
    DesiredTerms
        ``x_d``, ``x_c + x_v``, ``A``, ``xd_f``.
    """
    nx = x.shape[0]
    blk = blocks.slices
    w_full = blocks.per_axis(w)
    x_d = traj.x_c + w_full * traj.x_v  # Eq. (49)
    ratio = ca.vertcat(*[task_speed_ratio(blocks.x[i], x_d[blk[i]], ft.task)
                         for i, ft in enumerate(features)])
    A = ca.SX.zeros(nx, nx)
    for i in range(len(blk)):
        u = traj.x_v[blk[i]] * ratio[blk[i]]
        A[blk[i], blk[i]] = ca.mtimes(u, dw_dx[i, blk[i]])  # Eq. (51), block of (52)
    xd_f = w_full * traj.xv_dot * ratio  # Eq. (51)
    return DesiredTerms(x_d=x_d, x_d_nominal=traj.x_c + traj.x_v, A=A, xd_f=xd_f)


@dataclass(frozen=True)
class Desired:
    """The weight ``w(x)`` (A.1) with ``dw/dx``, the trajectory, the terms of (48)-(52) with every
    feature point visible, and the model functions ``weight`` and ``desired``."""

    w: ca.SX
    dw_dx: ca.SX
    trajectory: Trajectory
    terms: DesiredTerms
    weight: ca.Function
    desired: ca.Function


def weight_and_desired(spec: Spec, sym: Symbols, blocks: FeatureBlocks) -> Desired:
    """The weight factor (A.1)-(A.3) of each feature point and the desired trajectory (48)-(52).

    Parameters
    ----------
    spec : Spec
        A validated spec.
    sym : Symbols
        The law's symbols (``x``, ``t``).
    blocks : FeatureBlocks
        The feature-point blocks.

    Returns
    -------
    Desired
        The weight, its Jacobian (automatic differentiation), the trajectory, ``x_d``, ``A``,
        ``xd_f``, and the functions ``weight`` and ``desired``.
    """
    feats = spec.features
    xs = sym.x
    w = ca.vertcat(*[weight(blocks.x[i], ft.external, ft.internal) for i, ft in enumerate(feats)])
    dw_dx = ca.jacobian(w, xs)
    f_weight = ca.Function("weight", [xs], [w, dw_dx], ["x"], ["w", "dw_dx"])
    traj = trajectory(spec, sym, blocks)
    terms = desired_terms(feats, blocks, xs, traj, w, dw_dx)
    f_desired = ca.Function(
        "desired", [xs, sym.t], [terms.x_d, terms.x_d_nominal, terms.A, terms.xd_f], ["x", "t"],
        ["x_d", "x_d_nominal", "A", "xd_f"]
    )
    return Desired(w=w, dw_dx=dw_dx, trajectory=traj, terms=terms, weight=f_weight,
                   desired=f_desired)
