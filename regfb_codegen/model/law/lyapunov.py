"""The Lyapunov function, Eq. (58), and the right side of its derivative, Eq. (59).

``V = 1/2 s^T M(q) s + P_D(x) + P_R(r) + 1/2 Delta theta^T L_d^{-1} Delta theta`` (58) with
``M(q)`` written in base parameters, ``M(q; theta) = d(Y_d(q, 0, 0, a) theta)/da``, and the true
``theta`` an input; ``Vdot = -s^T K_s s - k_p |alpha_x J_x^T de_x + alpha_r J_r^T de_r|^2`` (59)
is the right side of (59), not a derivative of ``V``. The model function ``lyapunov``.

With modelled joint friction (``robot.joints``; docs/theory.md, "Friction and armature") the
right side gains ``-s^T F_v s - sum_i F_c,i s_i (tanh(qd_i / v_s,i) - tanh(qd_r,i / v_s,i))``
(``F_v``, ``F_c`` the true values, entries of ``theta``): the closed loop (57) on a plant whose
friction has the model's form is ``M sdot + C s + B^T k_p v + K_s s + F_v s + F_c (sgn(qd) -
sgn(qd_r)) + Y_d Delta theta = 0``, and both added terms are ``<= 0`` as ``tanh`` is increasing.
The armature needs nothing: it is part of ``M(q; theta)`` through its regressor column.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.model.law.friction import smooth_sign
from regfb_codegen.model.law.gains import ControllerGains
from regfb_codegen.model.law.law import Law
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.variants import Substitution
from regfb_codegen.model.law.visibility import Visible

__all__ = ["Lyapunov", "lyapunov", "friction_dissipation"]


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
    Vdot_s -= friction_dissipation(robot, th, qd, num.qd_r)
    V, Vdot = sub.predicted(V_s, Vdot_s)
    f_lyap = ca.Function(
        "lyapunov", [q, qd, t, th_hat, th], [V, Vdot], ["q", "qd", "t", "theta_hat", "theta"],
        ["V", "Vdot"],
    )
    return Lyapunov(V=V_s, Vdot=Vdot_s, function=f_lyap)


def friction_dissipation(robot: RobotDynamics, theta: ca.SX, qd: ca.SX, qd_r: ca.SX) -> ca.SX:
    """``s^T F_v s + sum_i F_c,i s_i (tanh(qd_i / v_s,i) - tanh(qd_r,i / v_s,i))`` (``>= 0``).

    The friction part of the right side of (59) for the modelled viscous and Coulomb entries
    (0 without them), ``s = qd - qd_r``, ``F_v``, ``F_c`` the entries of ``theta`` of those
    base parameters: the friction columns are never combined with other columns.

    Parameters
    ----------
    robot : RobotDynamics
        The base parameters and the declared joint effects.
    theta : casadi.SX
        The (true) base parameters.
    qd, qd_r : casadi.SX
        The joint velocity and the reference velocity (53).

    Returns
    -------
    casadi.SX
        The scalar, subtracted from the right side of (59).

    Raises
    ------
    ValueError
        If a friction column is not a base parameter of its own (it cannot be, as it is the
        only column in ``qd_r`` alone; the check guards the base-parameter reduction).
    """
    out = ca.SX(0)
    jm = robot.joints
    if jm is None:
        return out
    first = len(robot.pi_names) - len(jm.slots)
    for k, sl in enumerate(jm.slots):
        if not sl.modelled or sl.effect == "armature":
            continue
        j = first + k
        rows = [a for a in range(robot.p) if robot.K[a, j] != 0.0]
        if len(rows) != 1 or robot.keep[rows[0]] != j or (robot.K[rows[0]] != 0.0).sum() != 1:
            raise ValueError(f"the friction parameter {sl.name} is not a base parameter of its "
                             "own")
        i, f = sl.joint, theta[rows[0]]
        s_i = qd[i] - qd_r[i]
        if sl.effect == "viscous":
            out += f * s_i * s_i
        else:
            assert sl.model_smoothing is not None
            out += f * s_i * (smooth_sign(qd[i], sl.model_smoothing)
                              - smooth_sign(qd_r[i], sl.model_smoothing))
    return out
