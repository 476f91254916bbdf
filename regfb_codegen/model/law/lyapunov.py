"""The Lyapunov function, Eq. (58), and the right side of its derivative, Eq. (59).

``V = 1/2 s^T M(q) s + P_D(x) + P_R(r) + 1/2 Delta theta^T L_d^{-1} Delta theta`` (58) with
``M(q)`` written in base parameters, ``M(q; theta) = d(Y_d(q, 0, 0, a) theta)/da``, and the true
``theta`` an input; ``Vdot = -s^T K_s s - k_p |alpha_x J_x^T de_x + alpha_r J_r^T de_r|^2`` (59)
is the right side of (59), not a derivative of ``V``. The model function ``lyapunov``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.model.law.gains import ControllerGains
from regfb_codegen.model.law.law import Law
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.variants import Substitution
from regfb_codegen.model.law.visibility import Visible

__all__ = ["Lyapunov", "lyapunov"]


@dataclass(frozen=True)
class Lyapunov:
    """``V`` (58) and ``Vdot`` (59) in the law's symbols; the predicted function ``lyapunov``."""

    V: ca.SX
    Vdot: ca.SX
    function: ca.Function


def lyapunov(sym: Symbols, robot: RobotDynamics, vis: Visible, num: Law, sub: Substitution,
             gains: ControllerGains, L_d: ca.DM) -> Lyapunov:
    """``V`` of (58) and the right side of (59) for the law with the spec's gains.

    Parameters
    ----------
    sym : Symbols
        The law's symbols (``theta``, ``a``).
    robot : RobotDynamics
        The regressor (for ``M(q)`` in base parameters).
    vis : Visible
        ``P_D`` and ``P_R`` with visibility.
    num : Law
        The law with the spec's gains (``s``, ``v``).
    sub : Substitution
        The predicted substitution.
    gains : ControllerGains
        ``k_p`` and ``K_s``.
    L_d : casadi.DM
        The adaptation gain.

    Returns
    -------
    Lyapunov
        ``V``, ``Vdot`` and the function ``lyapunov``.
    """
    q, qd, t, th_hat, th, acc = sym.q, sym.qd, sym.t, sym.theta_hat, sym.theta, sym.a
    zero = ca.SX.zeros(q.shape[0])
    M_th = ca.jacobian(ca.mtimes(robot.regressor(q, zero, zero, acc), th), acc)  # M(q), base params
    dth = th - th_hat
    s = num.s
    V_s = 0.5 * ca.mtimes([s.T, M_th, s]) + vis.P_D + vis.P_R
    V_s += 0.5 * ca.mtimes([dth.T, ca.diag(1.0 / ca.diag(L_d)), dth])
    Vdot_s = -ca.mtimes([s.T, gains.K_s, s]) - gains.k_p * ca.sumsqr(num.v)
    V, Vdot = sub.predicted(V_s, Vdot_s)
    f_lyap = ca.Function(
        "lyapunov", [q, qd, t, th_hat, th], [V, Vdot], ["q", "qd", "t", "theta_hat", "theta"],
        ["V", "Vdot"],
    )
    return Lyapunov(V=V_s, Vdot=Vdot_s, function=f_lyap)
