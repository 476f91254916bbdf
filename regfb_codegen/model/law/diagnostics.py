"""The diagnostics of the law: the intermediate quantities of (41)-(59) for plots and checks.

``x``, ``x_d`` (49), ``x_d_nominal`` (48), ``w`` (A.1), ``de_x`` (41), ``de_r`` (33), ``s`` and
``qd_r`` (53), ``V`` (58), ``Vdot`` (59), which feedback is active, and ``det_B`` =
``det(I_n - J_x^+ A J_x)``, the matrix inverted in (53) (docs/theory.md, deviation 7), on the
model's prediction (``diagnostics``) and on measured task variables (``diagnostics_measured``,
used by the simulation with a sensor model; not generated).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.kinematics import Kinematics
from regfb_codegen.model.law.law import Law
from regfb_codegen.model.law.lyapunov import Lyapunov
from regfb_codegen.model.law.reference import Reference
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.variants import Substitution
from regfb_codegen.model.law.visibility import Visible

__all__ = ["DIAGNOSTICS", "Diagnostics", "determinant_of_b", "diagnostics"]

#: the outputs of ``diagnostics`` and ``diagnostics_measured``, in order
DIAGNOSTICS = ("x", "x_d", "x_d_nominal", "w", "de_x", "de_r", "s", "qd_r", "V", "Vdot",
               "r_active", "x_active", "det_B")


@dataclass(frozen=True)
class Diagnostics:
    """The model functions ``diagnostics`` and ``diagnostics_measured``."""

    diagnostics: ca.Function
    diagnostics_measured: ca.Function


def determinant_of_b(sym: Symbols, kin: Kinematics, vis: Visible, ref: Reference) -> ca.SX:
    """``det(I_n - J_x^+ A J_x)`` of (53).

    A DH chain has it from the Sherman-Morrison blocks of its inverse (any number of points). For
    a planar chain, ``det(I_n - J^+ A J) = det(I_nx - A J J^+)`` (Sylvester): the smaller of the
    two, expanded by CasADi's symbolic determinant up to 6 x 6 (NaN beyond: a diagnostic only).

    Parameters
    ----------
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``J_x(q)``.
    vis : Visible
        ``A`` with visibility.
    ref : Reference
        ``J_x^+``, ``B`` and, for a DH chain, ``det B``.

    Returns
    -------
    casadi.SX
        ``det B`` in the law's symbols.
    """
    if ref.det_B is not None:
        return ref.det_B
    n, nx = sym.q.shape[0], sym.x.shape[0]
    B_det = ref.B if n <= nx else ca.SX.eye(nx) - ca.mtimes([vis.terms.A, kin.J_x, ref.J_pinv])
    return ca.det(B_det) if B_det.shape[0] <= 6 else ca.SX(float("nan"))


def diagnostics(sym: Symbols, kin: Kinematics, vis: Visible, ref: Reference, num: Law,
                lyap: Lyapunov, sub: Substitution) -> Diagnostics:
    """The diagnostics functions, predicted and measured (outputs :data:`DIAGNOSTICS`).

    Parameters
    ----------
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``J_x(q)``.
    vis : Visible
        The task-space quantities with visibility.
    ref : Reference
        The pieces of (53).
    num : Law
        The law with the spec's gains.
    lyap : Lyapunov
        ``V`` and ``Vdot``.
    sub : Substitution
        The predicted and measured substitutions.

    Returns
    -------
    Diagnostics
        ``diagnostics`` and ``diagnostics_measured``.
    """
    q, qd, t, th_hat, th = sym.q, sym.qd, sym.t, sym.theta_hat, sym.theta
    r_act = ca.if_else(ca.norm_inf(vis.de_r) > 0, 1, 0)
    x_act = ca.if_else(ca.norm_inf(vis.de_x) > 0, 1, 0)
    det_B = determinant_of_b(sym, kin, vis, ref)
    terms = vis.terms
    diag_out = [sym.x, terms.x_d, terms.x_d_nominal, vis.w, vis.de_x, vis.de_r, num.s, num.qd_r,
                lyap.V, lyap.Vdot, r_act, x_act, det_B]
    names = list(DIAGNOSTICS)
    f_diag = ca.Function(
        "diagnostics", [q, qd, t, th_hat, th], sub.predicted(*diag_out),
        ["q", "qd", "t", "theta_hat", "theta"], names,
    )
    meas_in, meas_names = list(sub.inputs), list(sub.names)
    f_diag_meas = ca.Function(
        "diagnostics_measured", [*meas_in[:4], th, *meas_in[4:]], sub.measured(*diag_out),
        [*meas_names[:4], "theta", *meas_names[4:]], names,
    )
    return Diagnostics(diagnostics=f_diag, diagnostics_measured=f_diag_meas)
