"""The control law and the adaptation law, Eqs. (53)-(55), for given gains.

``s = qd - qd_r`` and ``qd_r`` (53), ``qdd_r`` (its directional derivative along the motion;
docs/theory.md, deviation 3), ``tau`` (54) and ``dtheta_hat/dt`` (55), in the law's symbols:
``x`` and ``r`` are still free (the prediction ``x(q)``, ``r(q)`` or a measurement is substituted by
:mod:`~regfb_codegen.model.law.variants`). The gains are numbers or, for the tunable
controller, entries of the runtime gain vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.model.law.kinematics import Kinematics
from regfb_codegen.model.law.reference import Reference
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.visibility import Visible

__all__ = ["Law", "law", "newton_euler_products"]


def newton_euler_products(robot: RobotDynamics, sym: Symbols, qd_r: ca.SX, qdd_r: ca.SX,
                          s: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``Y_d theta_hat`` of (54) and ``Y_d^T s`` of (55) for a DH chain, without forming ``Y_d``.

    Its regressor is the Jacobian of the Newton-Euler ``tau(pi) = Y pi`` (2); as
    ``Y_b theta = Y E theta`` (``E`` puts the base parameters at their columns),
    ``Y_b theta_hat = tau(E theta_hat)`` (one recursion) and ``Y_b^T s = E^T d(s^T tau(pi))/d pi``
    (its adjoint), without the n x p matrix ``Y_b``: the 6-DOF spec's controller has 7,997
    operations instead of 9,724, equal to 2.5e-15 (normwise, 2,000 random states). The planar
    Lagrangian tau is not smaller than Y (1,398 operations instead of 1,312 for the 5.1 spec):
    there :func:`law` forms ``Y``.

    Parameters
    ----------
    robot : RobotDynamics
        The robot's dynamics (``tau``, ``E``).
    sym : Symbols
        The law's symbols (``q``, ``qd``, ``theta_hat``).
    qd_r, qdd_r : casadi.SX
        The reference velocity and acceleration.
    s : casadi.SX
        The sliding vector ``qd - qd_r``.

    Returns
    -------
    tuple of casadi.SX
        ``Y_d theta_hat`` and ``Y_d^T s``.
    """
    dyn = robot.dyn
    tau_pi = ca.substitute(robot.tau, ca.vertcat(dyn.q, dyn.qd, dyn.qd_r, dyn.qdd_r),
                           ca.vertcat(sym.q, sym.qd, qd_r, qdd_r))
    Y_th = ca.substitute(tau_pi, dyn.pi, ca.mtimes(robot.E, sym.theta_hat))
    return Y_th, ca.mtimes(robot.E.T, ca.gradient(ca.dot(s, tau_pi), dyn.pi))


@dataclass(frozen=True)
class Law:
    """``qd_r``, ``qdd_r``, ``s`` (53), ``v = alpha_x J_x^T de_x + alpha_r J_r^T de_r`` (the
    vector of (59)), ``tau`` (54) and ``theta_hat_dot`` (55)."""

    qd_r: ca.SX
    qdd_r: ca.SX
    s: ca.SX
    v: ca.SX
    tau: ca.SX
    theta_hat_dot: ca.SX


def law(sym: Symbols, kin: Kinematics, vis: Visible, ref: Reference, robot: RobotDynamics,
        k_p: float | ca.SX, alpha_x: float | ca.SX, alpha_r: float | ca.SX,
        K_s: ca.DM | ca.SX, L_d: ca.DM | ca.SX) -> Law:
    """Eqs. (53)-(55) for given gains (numbers, or symbols for the tunable controller).

    ``tau = -B^T k_p v - K_s s + Y_d theta_hat`` (54) with ``B = I_n - J_x^+ A J_x`` and
    ``dtheta_hat/dt = -L_d Y_d^T s`` (55); for a DH chain ``Y_d theta_hat`` and ``Y_d^T s`` are
    Newton-Euler products (:func:`newton_euler_products`), for a planar chain ``Y_d`` is formed.

    Parameters
    ----------
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``J_x(q)``, ``J_r(q)``.
    vis : Visible
        ``xd_f``, Delta epsilon_x, Delta epsilon_r with visibility.
    ref : Reference
        ``J_x^+``, ``B``, ``B^{-1}`` and the direction of ``qdd_r``.
    robot : RobotDynamics
        The robot's dynamics and regressor.
    k_p, alpha_x, alpha_r : float or casadi.SX
        The scalar gains.
    K_s, L_d : casadi.DM or casadi.SX
        The diagonal gain matrices.

    Returns
    -------
    Law
        The law in the symbols ``q``, ``qd``, ``t``, ``theta_hat``, ``x``, ``r``, ``visible``.
    """
    q, qd = sym.q, sym.qd
    Jx_q, Jr_q = kin.J_x, kin.J_r
    dex_v, der_v = vis.de_x, vis.de_r
    rhs = (ca.mtimes(ref.J_pinv, vis.terms.xd_f) - alpha_x * ca.mtimes(Jx_q.T, dex_v)
           - alpha_r * ca.mtimes(Jr_q.T, der_v))
    qd_r = ca.mtimes(ref.B_inv, rhs)  # (53)
    qdd_r = ca.jtimes(qd_r, ref.wrt, ref.direction)
    s = qd - qd_r  # (53)
    if robot.spatial:
        Y_th, Yt_s = newton_euler_products(robot, sym, qd_r, qdd_r, s)
        th_dot = -ca.mtimes(L_d, Yt_s)  # (55)
    else:
        Y = robot.regressor(q, qd, qd_r, qdd_r)
        Y_th = ca.mtimes(Y, sym.theta_hat)
        th_dot = -ca.mtimes([L_d, Y.T, s])  # (55)
    v = alpha_x * ca.mtimes(Jx_q.T, dex_v) + alpha_r * ca.mtimes(Jr_q.T, der_v)
    tau = -ca.mtimes(ref.B.T, k_p * v) - ca.mtimes(K_s, s) + Y_th  # (54)
    return Law(qd_r=qd_r, qdd_r=qdd_r, s=s, v=v, tau=tau, theta_hat_dot=th_dot)
