"""The law on the model's prediction and on measurements, with fixed or runtime gains.

The law is built in the task symbols ``x``, ``r`` and the flags ``visible``. Its *predicted*
form substitutes the model's ``x(q)``, ``r(q)`` and every point visible (the functions
``controller``, ``controller_tunable``, ``qd_ref``, ``qdd_ref``); its *measured* form keeps ``x``
and the flags as inputs, and ``r`` when it is an image (a camera gives it, e.g. the wide-angle
camera of Eq. 17), while a joint or Cartesian ``r`` is ``r(q)`` from the encoders
(``controller_measured``, ``controller_measured_tunable``; docs/theory.md, deviation 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.desired import Desired
from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.model.law.gains import ControllerGains, gain_names
from regfb_codegen.model.law.kinematics import Kinematics
from regfb_codegen.model.law.law import Law, law
from regfb_codegen.model.law.reference import Reference
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.visibility import Visible
from regfb_codegen.spec.types import Spec

__all__ = ["Controllers", "Substitution", "controllers", "substitution"]


@dataclass(frozen=True)
class Substitution:
    """How the task symbols are replaced: by the prediction or by the measured inputs.

    ``inputs``, ``names``: the measured functions' inputs after ``q, qd, t, theta_hat``
    (``x_meas``, ``visible`` and, when r is an image, ``r_meas``), with their leading four;
    ``all_visible``: the flags of the prediction (ones); ``x_safe``: ``x`` where the point is
    visible and ``x_c`` elsewhere.
    """

    sym: Symbols
    kin: Kinematics
    all_visible: ca.SX
    r_measured: bool
    inputs: tuple[ca.SX, ...]
    names: tuple[str, ...]
    x_safe: ca.SX

    def predicted(self, *exprs: ca.SX) -> list[ca.SX]:
        """``exprs`` with ``x = x(q)``, ``r = r(q)`` and every feature point visible.

        Parameters
        ----------
        *exprs : casadi.SX
            Expressions in the law's symbols.

        Returns
        -------
        list of casadi.SX
            The expressions in ``q``, ``qd``, ``t``, ``theta_hat``, ``theta``, ``gains``.
        """
        sym = self.sym
        return ca.substitute(list(exprs), [sym.x, sym.r, sym.visible],
                             [self.kin.x, self.kin.r, self.all_visible])

    def measured(self, *exprs: ca.SX) -> list[ca.SX]:
        """``exprs`` with ``r = r(q)`` unless r is measured (an image); ``x`` stays an input.

        Parameters
        ----------
        *exprs : casadi.SX
            Expressions in the law's symbols.

        Returns
        -------
        list of casadi.SX
            The expressions in the measured functions' inputs.
        """
        return list(exprs) if self.r_measured else ca.substitute(list(exprs), [self.sym.r],
                                                                 [self.kin.r])

    def measured_ctl(self, *exprs: ca.SX) -> list[ca.SX]:
        """:meth:`measured`, then ``x`` replaced by ``x_safe`` (an invisible point's ``x`` unread).

        The controller functions read an invisible feature point's ``x_meas`` nowhere: it is
        replaced by ``x_c`` (strictly inside the task region, Eq. 27) through ``if_else``, so a
        camera that lost the point may report anything there, NaN included. The value is the same
        either way: with ``visible = 0`` the point's ``w``, ``dw/dx``, ``A``, ``xd_f`` and
        Delta epsilon_x vanish (Eqs. 41, 51-52).

        Parameters
        ----------
        *exprs : casadi.SX
            Expressions in the law's symbols.

        Returns
        -------
        list of casadi.SX
            The expressions in the measured functions' inputs.
        """
        return ca.substitute(self.measured(*exprs), [self.sym.x], [self.x_safe])


def substitution(spec: Spec, sym: Symbols, kin: Kinematics, des: Desired,
                 vis: Visible) -> Substitution:
    """The substitutions of the predicted and the measured law.

    Parameters
    ----------
    spec : Spec
        A validated spec (the kind of r).
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``x(q)``, ``r(q)``.
    des : Desired
        The trajectory (``x_c``).
    vis : Visible
        The visibility flags over each point's axes.

    Returns
    -------
    Substitution
        The substitutions and the measured functions' inputs.
    """
    r_measured = spec.r.kind == "image"
    all_visible = ca.SX(ca.DM.ones(sym.visible.shape[0]))
    inputs = [sym.q, sym.qd, sym.t, sym.theta_hat, sym.x, sym.visible]
    inputs += [sym.r] if r_measured else []
    names = ["q", "qd", "t", "theta_hat", "x_meas", "visible"] + (["r_meas"] if r_measured else [])
    x_safe = ca.if_else(vis.per_axis > 0, sym.x, des.trajectory.x_c)
    return Substitution(sym=sym, kin=kin, all_visible=all_visible, r_measured=r_measured,
                        inputs=tuple(inputs), names=tuple(names), x_safe=x_safe)


@dataclass(frozen=True)
class Controllers:
    """The law with the spec's gains (``law``, in the task symbols) and the controller functions.

    ``gain_names`` and ``gains``: the entries of the runtime gain vector and the spec's values.
    """

    law: Law
    qd_ref: ca.Function
    qdd_ref: ca.Function
    controller: ca.Function
    controller_measured: ca.Function
    controller_tunable: ca.Function
    controller_measured_tunable: ca.Function
    gain_names: tuple[str, ...]
    gains: tuple[float, ...]


def controllers(sym: Symbols, kin: Kinematics, vis: Visible, ref: Reference,
                robot: RobotDynamics, sub: Substitution, gains: ControllerGains,
                L_d: ca.DM) -> Controllers:
    """The law (53)-(55) with the spec's gains and with runtime gains, predicted and measured.

    Parameters
    ----------
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``J_x(q)``, ``J_r(q)``.
    vis : Visible
        The task-space quantities with visibility.
    ref : Reference
        The pieces of (53).
    robot : RobotDynamics
        The robot's dynamics and regressor.
    sub : Substitution
        The predicted and measured substitutions.
    gains : ControllerGains
        ``k_p``, ``alpha_x``, ``alpha_r``, ``K_s``.
    L_d : casadi.DM
        The adaptation gain of (55).

    Returns
    -------
    Controllers
        ``qd_ref``, ``qdd_ref``, ``controller``, ``controller_measured``, ``controller_tunable``,
        ``controller_measured_tunable``.
    """
    q, qd, t, th_hat = sym.q, sym.qd, sym.t, sym.theta_hat
    n, p = q.shape[0], th_hat.shape[0]
    meas_in, meas_names = list(sub.inputs), list(sub.names)
    kp, Ks = gains.k_p, gains.K_s
    num = law(sym, kin, vis, ref, robot, kp, gains.alpha_x, gains.alpha_r, Ks, L_d)
    qd_r, qdd_r, _s, _v, tau, th_dot = sub.predicted(num.qd_r, num.qdd_r, num.s, num.v, num.tau,
                                                   num.theta_hat_dot)
    f_qd_ref = ca.Function("qd_ref", [q, t], [qd_r], ["q", "t"], ["qd_r"])
    f_qdd_ref = ca.Function("qdd_ref", [q, qd, t], [qdd_r], ["q", "qd", "t"], ["qdd_r"])
    f_ctl = ca.Function(
        "controller", [q, qd, t, th_hat], [tau, th_dot], ["q", "qd", "t", "theta_hat"],
        ["tau", "theta_hat_dot"],
    )
    f_ctl_meas = ca.Function(
        "controller_measured", meas_in, sub.measured_ctl(num.tau, num.theta_hat_dot), meas_names,
        ["tau", "theta_hat_dot"],
    )
    # the same law with the controller gains as an input (codegen.gains: runtime)
    names = gain_names(n, p)
    g = sym.gains
    tun = law(sym, kin, vis, ref, robot, g[0], g[1], g[2], ca.diag(g[3:3 + n]), ca.diag(g[3 + n:]))
    f_ctl_tunable = ca.Function(
        "controller_tunable", [q, qd, t, th_hat, g], sub.predicted(tun.tau, tun.theta_hat_dot),
        ["q", "qd", "t", "theta_hat", "gains"], ["tau", "theta_hat_dot"],
    )
    # ... and on measured task variables (the firmware step with a measurement, runtime gains)
    f_ctl_meas_tunable = ca.Function(
        "controller_measured_tunable", [*meas_in, g], sub.measured_ctl(tun.tau, tun.theta_hat_dot),
        [*meas_names, "gains"], ["tau", "theta_hat_dot"],
    )
    values = (kp, gains.alpha_x, gains.alpha_r, *[float(Ks[i, i]) for i in range(n)],
              *[float(L_d[i, i]) for i in range(p)])
    return Controllers(law=num, qd_ref=f_qd_ref, qdd_ref=f_qdd_ref, controller=f_ctl,
                       controller_measured=f_ctl_meas, controller_tunable=f_ctl_tunable,
                       controller_measured_tunable=f_ctl_meas_tunable, gain_names=names,
                       gains=tuple(float(v) for v in values))
