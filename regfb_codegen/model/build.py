"""The regional feedback controller, Eqs. (47)-(59), assembled into a frozen :class:`Model`.

Stage 2 of the pipeline: :func:`build` takes a validated :class:`~regfb_codegen.spec.Spec` and
returns a :class:`~regfb_codegen.model.Model` of named CasADi SX functions.

Quantities are built with respect to task-space symbols (``x``, ``x_d``, ``r``) first, wrapped in
named functions, and then composed with the kinematics ``x(q)``, ``r(q)``.

Deviation from the paper's formula at singular configurations (Remark 6)
-----------------------------------------------------------------------
Eq. (53) contains ``J_x^+ = J_x^T (J_x J_x^T)^{-1}``, which does not exist where ``J_x`` is
singular (``q2 = 0`` or ``pi`` for the 2-link arm). The paper's weight region keeps ``w = 0``
there, and where ``w = 0`` both ``A = u (dw/dx)^T`` and ``xd_f = w (...)`` vanish, so the law
reduces to the form of Remark 6 without ``J_x^+``. Evaluated literally, the formula would still
form ``0 * inf``. We therefore use ``G = J_x J_x^T`` only where some ``w_i > 0`` and the identity
elsewhere: ``J_x^+ := J_x^T [w > 0 ? G : I]^{-1}``. Where ``w > 0`` this is exactly the paper's
``J_x^+``; where ``w = 0`` it multiplies only zeros (``A = 0``, ``xd_f = 0``), so ``q_r``, ``tau``
and ``dtheta/dt`` equal the paper's values wherever the paper's formula is defined, and are finite
(no NaN or inf in any intermediate) at the singular configurations. The test suite checks both.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from regfb_codegen.core.expr import parse_expression
from regfb_codegen.core.reproducible import matvec
from regfb_codegen.model.model import Model
from regfb_codegen.spec.types import Spec
from regfb_codegen.symbolic.potentials import desired_potential, reaching_potential
from regfb_codegen.symbolic.regions import reaching_components, task_boundary, weight
from regfb_codegen.symbolic.robot import (
    DH_DEFAULT_FORMULATION,
    base_parameters,
    dh_dynamics,
    dh_standard_parameter_names,
    dh_standard_parameters,
    planar_dynamics,
    standard_parameter_names,
    standard_parameters,
)
from regfb_codegen.symbolic.taskspace import task_dimension, task_map

__all__ = ["build", "small_inverse"]


def small_inverse(a: ca.SX) -> ca.SX:
    """Inverse of a small square SX matrix by the adjugate (n <= 3) or symbolic LU (n > 3)."""
    n = a.shape[0]
    if n == 1:
        return 1 / a
    if n == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        adj = ca.vertcat(ca.horzcat(a[1, 1], -a[0, 1]), ca.horzcat(-a[1, 0], a[0, 0]))
        return adj / det
    if n == 3:
        cof = ca.SX.zeros(3, 3)
        for i in range(3):
            for j in range(3):
                r = [k for k in range(3) if k != i]
                c = [k for k in range(3) if k != j]
                minor = a[r[0], c[0]] * a[r[1], c[1]] - a[r[0], c[1]] * a[r[1], c[0]]
                cof[i, j] = (-1) ** (i + j) * minor
        det = a[0, 0] * cof[0, 0] + a[0, 1] * cof[0, 1] + a[0, 2] * cof[0, 2]
        return cof.T / det
    return ca.solve(a, ca.SX.eye(n))


def _diag(values: Sequence[float], n: int, spec: Spec, key: str) -> ca.DM:
    vals = list(values)
    if len(vals) == 1:
        vals = vals * n
    if len(vals) != n:
        raise spec.error(key, f"expected 1 or {n} entries, found {len(vals)}")
    return ca.diag(ca.DM(vals))


def build(spec: Spec, *, dh_formulation: str | None = None) -> Model:
    """Build the symbolic model of a spec (Eqs. 1-59) and freeze it.

    Parameters
    ----------
    spec : Spec
        A validated spec (:func:`regfb_codegen.load_spec`).
    dh_formulation : str, optional
        Dynamics formulation of a DH robot (``rnea`` or ``jacobian``,
        :data:`regfb_codegen.symbolic.robot.DH_FORMULATIONS`); default the smaller one, ``rnea``.

    Returns
    -------
    Model
        The frozen model with the named functions listed in :mod:`regfb_codegen.model`.
    """
    robot = spec.robot
    n = robot.n
    N = spec.N
    ctl = spec.controller
    kp, ax, ar = ctl.k_p, ctl.alpha_x, ctl.alpha_r
    Ks = _diag(ctl.K_s, n, spec, "controller.K_s")

    q = ca.SX.sym("q", n)
    qd = ca.SX.sym("qd", n)
    t = ca.SX.sym("t")

    # ---- kinematics, Eqs. (3)-(6)
    x_q, Jx_q = task_map(robot, spec.x, q)
    r_q, Jr_q = task_map(robot, spec.r, q)
    nx, nr = task_dimension(robot, spec.x), task_dimension(robot, spec.r)
    if nx > n:
        raise spec.error("task.x", f"dim x = {nx} exceeds the number of joints {n}")
    f_kin = ca.Function(
        "kinematics", [q], [x_q, Jx_q, r_q, Jr_q], ["q"], ["x", "J_x", "r", "J_r"]
    )

    # ---- task-space symbols: x and r as used by the law (the model's prediction x(q), r(q), or
    # a measurement), and the visibility flag of each feature point
    xs = ca.SX.sym("x", nx)
    xds = ca.SX.sym("x_d", nx)
    rs = ca.SX.sym("r", nr)
    feats = spec.features
    m = len(feats)
    vis = ca.SX.sym("visible", m)
    dims = [len(ft.external.center) for ft in feats]
    offs = np.cumsum([0] + dims)
    blk = [slice(int(offs[i]), int(offs[i + 1])) for i in range(m)]
    x_blocks = [xs[b] for b in blk]
    xd_blocks = [xds[b] for b in blk]

    # ---- potentials and regional errors, Eqs. (28)-(46)
    comps = reaching_components(spec.reaching, rs, spec.r.kind == "joint")
    pr = reaching_potential(comps, N)
    de_r = ca.gradient(pr, rs)  # Eq. (33)
    f_pot_r = ca.Function("potential_r", [rs], [kp * ar * pr, de_r], ["r"], ["P_R", "de_r"])
    pdb = desired_potential(x_blocks, xd_blocks, feats, N)
    de_x = ca.gradient(pdb, xs)  # Eq. (41), x_d held fixed
    f_pot_x = ca.Function(
        "potential_x", [xs, xds], [kp * ax * pdb, de_x], ["x", "x_d"], ["P_D", "de_x"]
    )

    # ---- weight factor (A.1)-(A.3) and desired trajectory (48)-(52)
    w = ca.vertcat(*[weight(x_blocks[i], ft.external, ft.internal) for i, ft in enumerate(feats)])
    dw_dx = ca.jacobian(w, xs)
    f_weight = ca.Function("weight", [xs], [w, dw_dx], ["x"], ["w", "dw_dx"])

    xv_parts, xc_parts = [], []
    for i, ft in enumerate(feats):
        tr = ft.trajectory
        for k, text in enumerate(tr.varying):
            xv_parts.append(parse_expression(text, ["t"]).casadi({"t": t}))
            xc_parts.append(tr.constant[k])
        for k in range(dims[i]):
            if not ft.task.lower[k] < tr.constant[k] < ft.task.upper[k]:
                raise spec.error(
                    "trajectory.constant",
                    f"the constant part x_c[{k}] = {tr.constant[k]} must lie strictly inside the "
                    f"task region ({ft.task.lower[k]}, {ft.task.upper[k]}) (Eq. 27)",
                )
    x_v = ca.vertcat(*xv_parts)
    x_c = ca.DM(xc_parts)
    xv_dot = ca.jacobian(x_v, t)

    def desired(w_: ca.SX, dw_: ca.SX) -> tuple[ca.SX, ...]:
        """x_d (49), the nominal x_d (48), A and xd_f of (51)-(52) for a weight w_(x)."""
        w_full = ca.vertcat(*[ca.repmat(w_[i], dims[i], 1) for i in range(m)])
        x_d_ = x_c + w_full * x_v  # Eq. (49)
        xb = ca.vertcat(*[task_boundary(x_blocks[i], x_d_[blk[i]], ft.task)
                          for i, ft in enumerate(feats)])
        ratio = (xb - xs) / (xb - x_d_)
        A_ = ca.SX.zeros(nx, nx)
        for i in range(m):
            u = x_v[blk[i]] * ratio[blk[i]]
            A_[blk[i], blk[i]] = ca.mtimes(u, dw_[i, blk[i]])  # Eq. (51), block of (52)
        xd_f_ = w_full * xv_dot * ratio  # Eq. (51)
        return x_d_, x_c + x_v, A_, xd_f_

    x_d, x_dn, A, xd_f = desired(w, dw_dx)
    f_desired = ca.Function(
        "desired", [xs, t], [x_d, x_dn, A, xd_f], ["x", "t"], ["x_d", "x_d_nominal", "A", "xd_f"]
    )

    # ---- the law's task-space quantities with visibility (measured x, docs/theory.md): a point
    # that is not visible has no x-feedback and zero weight (so x_d = x_c, A = 0, xd_f = 0).
    vis_full = ca.vertcat(*[ca.repmat(vis[i], dims[i], 1) for i in range(m)])
    w_v = vis * w
    dw_v = ca.mtimes(ca.diag(vis), dw_dx)
    xd_v, xdn_v, A_v, xdf_v = desired(w_v, dw_v)
    PD_v, dex_raw = f_pot_x(xs, xd_v)
    dex_v = vis_full * dex_raw
    PR_v, der_v = f_pot_r(rs)

    # ---- dynamics and regressor, Eqs. (1)-(2)
    spatial = robot.kind == "dh"
    if spatial:
        dyn = dh_dynamics(robot, dh_formulation or DH_DEFAULT_FORMULATION)
        pi_names = dh_standard_parameter_names(n)
    elif robot.kind == "planar":
        dyn = planar_dynamics(robot)
        pi_names = standard_parameter_names(n)
    else:  # pragma: no cover - the loader admits planar and dh only
        raise spec.error("robot.kind", f"unsupported robot kind {robot.kind!r}")
    keep, K, theta_names = base_parameters(dyn, pi_names)
    p = len(keep)
    Yb = dyn.Y[:, keep]
    f_reg = ca.Function(
        "regressor", [dyn.q, dyn.qd, dyn.qd_r, dyn.qdd_r], [Yb], ["q", "qd", "qd_r", "qdd_r"], ["Y"]
    )
    f_dyn = ca.Function(
        "dynamics", [dyn.q, dyn.qd, dyn.pi], [dyn.M, dyn.C, dyn.g], ["q", "qd", "pi"], ["M", "C", "g"]
    )
    tau_in = ca.SX.sym("tau", n)
    if spatial:
        # C(q, qd) qd + g as the Newton-Euler expression at qd_r = qd, qdd_r = 0: one recursion,
        # 2,141 operations for the 6-DOF spec instead of 6,021 for C qd + g with the AD'd C (the
        # plant: 4,396 instead of 8,273, equal to 4e-16)
        rhs_dyn = tau_in - ca.substitute(dyn.tau, ca.vertcat(dyn.qd_r, dyn.qdd_r),
                                         ca.vertcat(dyn.qd, ca.SX.zeros(n)))
    else:
        rhs_dyn = tau_in - ca.mtimes(dyn.C, dyn.qd) - dyn.g
    if spatial and n > 3:
        qdd = ca.solve(dyn.M, rhs_dyn)
    else:
        qdd = ca.mtimes(small_inverse(dyn.M), rhs_dyn)
    f_plant = ca.Function(
        "plant", [dyn.q, dyn.qd, tau_in, dyn.pi], [qdd], ["q", "qd", "tau", "pi"], ["qdd"]
    )

    # ---- reference velocity, Eq. (53), with the guarded pseudo-inverse (module docstring)
    active = ca.mmax(w_v) > 0
    G = ca.mtimes(Jx_q, Jx_q.T)
    G_safe = ca.if_else(active, G, ca.SX.eye(nx))
    Jp = ca.mtimes(Jx_q.T, small_inverse(G_safe))
    B = ca.SX.eye(n) - ca.mtimes([Jp, A_v, Jx_q])
    if spatial:
        # Woodbury: (I_n - U V)^-1 = I_n + U (I_nx - V U)^-1 V with U = J_x^+, V = A J_x: an
        # nx x nx inverse instead of n x n (exact; det(I_n - U V) = det(I_nx - V U)). Here
        # V U = A J_x J_x^+ = A: where some w > 0, J_x J_x^+ = G G^-1 = I; elsewhere A = 0 (the
        # module docstring). A is block diagonal (52) with rank-one blocks A_i = u_i dw_i' (51),
        # so (I - A)^-1 is blockwise Sherman-Morrison, I + A_i / (1 - tr A_i), and
        # det(I_n - J_x^+ A J_x) = prod_i (1 - dw_i' u_i). Measured: 6-DOF controller 7,997 ->
        # 7,644 operations; 8-link arm with 4 image points 31,987 -> 23,039.
        AJ = ca.mtimes(A_v, Jx_q)
        small_inv = ca.SX.zeros(nx, nx)
        det_B = ca.SX(1)
        for i in range(m):
            A_i = A_v[blk[i], blk[i]]
            small_inv[blk[i], blk[i]] = ca.SX.eye(dims[i]) + A_i / (1 - ca.trace(A_i))
            det_B = det_B * (1 - ca.trace(A_i))
        B_inv = ca.SX.eye(n) + ca.mtimes([Jp, small_inv, AJ])
    else:
        B_inv = small_inverse(B)
    th_hat = ca.SX.sym("theta_hat", p)
    Ld = _diag(spec.adaptation.L_d, p, spec, "adaptation.L_d")
    # q_r depends on q, t and the task variables the law uses; along the motion x and r move
    # with the model Jacobians (Eqs. 3-4), so qdd_r = dq_r/dq qd + dq_r/dx J_x qd
    # + dq_r/dr J_r qd + dq_r/dt, one forward directional derivative (no joint acceleration).
    wrt = ca.vertcat(q, xs, rs, t)
    direction = ca.vertcat(qd, ca.mtimes(Jx_q, qd), ca.mtimes(Jr_q, qd), 1)

    # Y theta_hat and Y' s of (54)-(55) for a DH chain. Its regressor is the Jacobian of the
    # Newton-Euler tau(pi) = Y pi (2); as Y_b theta = Y E theta (E puts the base parameters at
    # their columns `keep`), Y_b theta_hat = tau(E theta_hat) (one recursion) and
    # Y_b' s = E' d(s' tau(pi))/d pi (its adjoint), without forming the n x p matrix Y_b: the
    # 6-DOF spec's controller has 7,997 operations instead of 9,724, equal to 2.5e-15 (normwise,
    # 2,000 random states). The planar Lagrangian tau is not smaller than Y (1,398 operations
    # instead of 1,312 for the 5.1 spec): there Y is formed as before.
    E = ca.DM.zeros(dyn.pi.shape[0], p)
    for a, j in enumerate(keep):
        E[j, a] = 1.0

    def newton_euler_products(qd_r_: ca.SX, qdd_r_: ca.SX, s_: ca.SX) -> tuple[ca.SX, ca.SX]:
        tau_pi = ca.substitute(dyn.tau, ca.vertcat(dyn.q, dyn.qd, dyn.qd_r, dyn.qdd_r),
                               ca.vertcat(q, qd, qd_r_, qdd_r_))
        Y_th = ca.substitute(tau_pi, dyn.pi, ca.mtimes(E, th_hat))
        return Y_th, ca.mtimes(E.T, ca.gradient(ca.dot(s_, tau_pi), dyn.pi))

    def law(kp_: Any, ax_: Any, ar_: Any, Ks_: Any, Ld_: Any) -> tuple[ca.SX, ...]:
        """Eqs. (53)-(55) for given gains (numbers, or symbols for the tunable controller)."""
        rhs = ca.mtimes(Jp, xdf_v) - ax_ * ca.mtimes(Jx_q.T, dex_v) - ar_ * ca.mtimes(Jr_q.T, der_v)
        qd_r_ = ca.mtimes(B_inv, rhs)
        qdd_r_ = ca.jtimes(qd_r_, wrt, direction)
        s_ = qd - qd_r_
        if spatial:
            Y_th, Yt_s = newton_euler_products(qd_r_, qdd_r_, s_)
            th_dot_ = -ca.mtimes(Ld_, Yt_s)  # (55)
        else:
            Y_ = f_reg(q, qd, qd_r_, qdd_r_)
            Y_th = ca.mtimes(Y_, th_hat)
            th_dot_ = -ca.mtimes([Ld_, Y_.T, s_])  # (55)
        v_ = ax_ * ca.mtimes(Jx_q.T, dex_v) + ar_ * ca.mtimes(Jr_q.T, der_v)
        tau_ = -ca.mtimes(B.T, kp_ * v_) - ca.mtimes(Ks_, s_) + Y_th  # (54)
        return qd_r_, qdd_r_, s_, v_, tau_, th_dot_

    # substitutions: the model's prediction (x = x(q), r = r(q), every point visible), and the
    # measured form, where r comes from a sensor only when it is an image (a camera gives it,
    # e.g. the wide-angle camera of Eq. 17); a joint or Cartesian r is r(q) from the encoders
    r_measured = spec.r.kind == "image"
    pred_in, pred_out = [xs, rs, vis], [x_q, r_q, ca.SX(ca.DM.ones(m))]
    meas_in = [q, qd, t, th_hat, xs, vis] + ([rs] if r_measured else [])
    meas_names = ["q", "qd", "t", "theta_hat", "x_meas", "visible"] + (["r_meas"] if r_measured else [])

    def predicted(*exprs: ca.SX) -> list[ca.SX]:
        return ca.substitute(list(exprs), pred_in, pred_out)

    def measured(*exprs: ca.SX) -> list[ca.SX]:
        return list(exprs) if r_measured else ca.substitute(list(exprs), [rs], [r_q])

    # the controller functions read an invisible feature point's x_meas nowhere: it is replaced by
    # x_c (strictly inside the task region, Eq. 27) through if_else_zero, so a camera that lost
    # the point may report anything there, NaN included. The value is the same either way: with
    # visible = 0 the point's w, dw/dx, A, xd_f and Delta epsilon_x vanish (Eqs. 41, 51-52).
    x_safe = ca.if_else(vis_full > 0, xs, x_c)

    def measured_ctl(*exprs: ca.SX) -> list[ca.SX]:
        return ca.substitute(measured(*exprs), [xs], [x_safe])

    qd_r_s, qdd_r_s, s_s, v_s, tau_s, th_dot_s = law(kp, ax, ar, Ks, Ld)
    qd_r, qdd_r, s, v, tau, th_dot = predicted(qd_r_s, qdd_r_s, s_s, v_s, tau_s, th_dot_s)
    f_qd_ref = ca.Function("qd_ref", [q, t], [qd_r], ["q", "t"], ["qd_r"])
    f_qdd_ref = ca.Function("qdd_ref", [q, qd, t], [qdd_r], ["q", "qd", "t"], ["qdd_r"])
    f_ctl = ca.Function(
        "controller", [q, qd, t, th_hat], [tau, th_dot], ["q", "qd", "t", "theta_hat"],
        ["tau", "theta_hat_dot"],
    )
    f_ctl_meas = ca.Function(
        "controller_measured", meas_in, measured_ctl(tau_s, th_dot_s), meas_names,
        ["tau", "theta_hat_dot"],
    )
    # the same law with the controller gains as an input (codegen.gains: runtime)
    gain_names = ("k_p", "alpha_x", "alpha_r", *[f"K_s[{i}]" for i in range(n)],
                  *[f"L_d[{i}]" for i in range(p)])
    gains_sym = ca.SX.sym("gains", len(gain_names))
    *_, tau_g, th_dot_g = law(gains_sym[0], gains_sym[1], gains_sym[2],
                              ca.diag(gains_sym[3:3 + n]), ca.diag(gains_sym[3 + n:]))
    f_ctl_tunable = ca.Function(
        "controller_tunable", [q, qd, t, th_hat, gains_sym], predicted(tau_g, th_dot_g),
        ["q", "qd", "t", "theta_hat", "gains"], ["tau", "theta_hat_dot"],
    )
    # ... and on measured task variables (the firmware step with a measurement, runtime gains)
    f_ctl_meas_tunable = ca.Function(
        "controller_measured_tunable", [*meas_in, gains_sym], measured_ctl(tau_g, th_dot_g),
        [*meas_names, "gains"], ["tau", "theta_hat_dot"],
    )
    gains_value = (kp, ax, ar, *[float(Ks[i, i]) for i in range(n)],
                   *[float(Ld[i, i]) for i in range(p)])

    # ---- Lyapunov function (58) and the right side of (59)
    th = ca.SX.sym("theta", p)
    acc = ca.SX.sym("a", n)
    zero = ca.SX.zeros(n)
    M_th = ca.jacobian(ca.mtimes(f_reg(q, zero, zero, acc), th), acc)  # M(q) in base parameters
    dth = th - th_hat
    V_s = 0.5 * ca.mtimes([s_s.T, M_th, s_s]) + PD_v + PR_v
    V_s += 0.5 * ca.mtimes([dth.T, ca.diag(1.0 / ca.diag(Ld)), dth])
    Vdot_s = -ca.mtimes([s_s.T, Ks, s_s]) - kp * ca.sumsqr(v_s)
    V, Vdot = predicted(V_s, Vdot_s)
    f_lyap = ca.Function(
        "lyapunov", [q, qd, t, th_hat, th], [V, Vdot], ["q", "qd", "t", "theta_hat", "theta"],
        ["V", "Vdot"],
    )
    r_act = ca.if_else(ca.norm_inf(der_v) > 0, 1, 0)
    x_act = ca.if_else(ca.norm_inf(dex_v) > 0, 1, 0)
    if not spatial:
        # det(I_n - J^+ A J) = det(I_nx - A J J^+) (Sylvester): the smaller of the two, expanded
        # by CasADi's symbolic determinant up to 6 x 6 (NaN beyond: a diagnostic only); a DH
        # chain has the product of its Sherman-Morrison blocks (above), for any number of points
        B_det = B if n <= nx else ca.SX.eye(nx) - ca.mtimes([A_v, Jx_q, Jp])
        det_B = ca.det(B_det) if B_det.shape[0] <= 6 else ca.SX(float("nan"))
    diag_out = [xs, xd_v, xdn_v, w_v, dex_v, der_v, s_s, qd_r_s, V_s, Vdot_s, r_act, x_act, det_B]
    diag_names = ["x", "x_d", "x_d_nominal", "w", "de_x", "de_r", "s", "qd_r", "V", "Vdot",
                  "r_active", "x_active", "det_B"]
    f_diag = ca.Function(
        "diagnostics", [q, qd, t, th_hat, th], predicted(*diag_out),
        ["q", "qd", "t", "theta_hat", "theta"], diag_names,
    )
    # the diagnostics of the measured law (simulation with a sensor model; not generated)
    f_diag_meas = ca.Function(
        "diagnostics_measured", [*meas_in[:4], th, *meas_in[4:]], measured(*diag_out),
        [*meas_names[:4], "theta", *meas_names[4:]], diag_names,
    )

    functions = {
        f.name(): f
        for f in (f_ctl, f_diag, f_plant, f_kin, f_pot_r, f_pot_x, f_weight, f_desired,
                  f_qd_ref, f_qdd_ref, f_reg, f_dyn, f_lyap, f_ctl_tunable, f_ctl_meas,
                  f_ctl_meas_tunable, f_diag_meas)
    }

    std = dh_standard_parameters if spatial else standard_parameters
    pi_nom = std(robot.links)
    pi_true = std(spec.simulation.plant)
    if spec.adaptation.theta0 is None:
        theta0 = matvec(K, pi_nom)
    else:
        theta0 = np.array(spec.adaptation.theta0, dtype=float)
        if theta0.shape != (p,):
            raise spec.error(
                "adaptation.theta0",
                f"expected 'nominal' or {p} numbers (the base parameters {list(theta_names)}), "
                f"found {theta0.size}",
            )
    return Model(
        spec=spec,
        n=n,
        nx=nx,
        nr=nr,
        m=m,
        theta_names=theta_names,
        pi_names=pi_names,
        base_matrix=tuple(tuple(float(v) for v in row) for row in K),
        theta_hat0=tuple(float(v) for v in theta0),
        pi_true=tuple(float(v) for v in pi_true),
        theta_true=tuple(float(v) for v in matvec(K, pi_true)),
        functions=functions,
        gain_names=gain_names,
        gains=tuple(float(g) for g in gains_value),
    )
