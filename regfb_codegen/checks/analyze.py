"""``regfb analyze``: the closed loop linearized at the goal, continuous and sampled-data.

Setting (what "the goal" is)
----------------------------
On the moving trajectory the closed loop (plant + controller + adaptation) is time-varying and
has no equilibrium. We linearize the **regulation problem** obtained by freezing the trajectory
at ``t0`` (default 0): ``x_v(t) := x_v(t0)`` is held constant, so ``x_d = x_c + w(x) x_v(t0)``,
``x_v-dot = 0`` and ``x_f = 0`` in Eq. (51), and q_r-dot (53) no longer depends on t
(``A`` of Eq. 51 stays: it vanishes where ``w`` is locally constant, as on the whole 5.1 circle).
The law is composed from the model's named functions by :func:`law` (``kinematics``, ``weight``,
``desired`` at ``t0``, ``potential_x``, ``potential_r``, ``regressor``; checked equal to
``model.functions["controller"]`` when t is not frozen, ``law_check_max_rel_diff``).

The equilibrium is the arm at rest at the frozen goal, ``x(q*) = x_d``, ``q-dot = 0``, with the
true parameters ``theta_hat = theta`` (then ``tau* = g(q*)`` and the parameter error is zero).
The state of the linearization is ``(q, q-dot)`` with ``theta_hat`` frozen at ``theta``. With
the estimate as a state too, the adaptation adds ``p`` poles at 0 when the regressor vanishes at
rest (no gravity): marginal modes, ``poles_with_adaptation``.

The goal is a kink of the law
-----------------------------
The task potential (27), (39) uses the boundary ``x_b = lower`` where ``x_k <= x_dk`` and
``upper`` otherwise, so its stiffness ``2 k_T / (x_bk - x_dk)^2`` differs on the two sides of the
goal on every axis: the closed loop is only piecewise smooth there. Near the goal it is
*cone-wise linear*: one linear system per orthant of ``x - x_d`` (``2^dim x`` of them).
:func:`analyze` reports each one-sided linearization (``orthants``) and takes the one CasADi's
automatic differentiation returns at the goal itself (every axis on its ``lower`` side) as
``poles_continuous``. A sampled loop whose stiff side alone is unstable flips the sign of the
error every sample, i.e. alternates with the soft side: the stability of the sampled loop near
the goal is that of the **switched** map ``z_{k+1} = (Phi + Gamma K_sigma(z_k)) z_k``, with the
orthant ``sigma`` read from the sample ``J_x z_q``. ``switched_growth_factor`` is its asymptotic
per-sample growth (power iteration from several random directions, the largest), and
``max_stable_period_s`` the longest sample period (bisection) for which it is below 1 (every
shorter period down to the spec's being stable too). ``max_stable_period_s_every_orthant`` is
the (conservative) longest period for which every one-sided linearization is stable.

Sampled data
------------
The controller runs at the spec's rate with a zero-order hold and **no delay** (the firmware
computes ``tau_k`` from the measurement at ``t_k`` and holds it on ``[t_k, t_k + T)``): the plant
``(A, B)`` is discretized exactly (``control.c2d(..., "zoh")``) and closed with the static gain
``K = d tau / d (q, q-dot)``: ``x_{k+1} = (Phi + Gamma K) x_k``; ``spectral_radius`` is the
largest over the orthants at the spec's period.

Verification
------------
Nonlinear sampled runs near the goal, frozen ``t0`` as above, in a loop written here from the
model's functions (:func:`regulation_loop`: the law of :func:`law`, the true plant's RK4 step with
the torque held, ``theta_hat = theta`` held as in the linearization), starting at rest
with ``x - x_d`` along (-1, ..., -1) (every axis on its lower side). The error is
``|(x - x_d, q-dot)|`` (zero on the whole equilibrium set, which is a self-motion manifold for a
redundant arm); a run has converged when it is down by 1e3, diverged when it is not finite or
``|x - x_d|`` exceeds 5 % of the task-region size. Runs, each with its predicted growth per
sample (the switched map) and the growth fitted to the second half of the run:

``spec_rate_run``       the spec's period, offset 1e-3 of the task-region size (1 mm for 5.1);
``spec_rate_run_adaptive`` (informational) the same with the adaptation on (Euler, as the
                        firmware): with gravity the regressor does not vanish at rest and the
                        estimate's modes couple in;
``stable_run``          0.8 x ``max_stable_period_s``, offset 1e-6 of it (small enough that the
                        transient amplification of the switched map stays in the linear range);
``unstable_run``        1.25 x ``max_stable_period_s``, the same small offset;
``every_orthant_run``   0.8 x ``max_stable_period_s_every_orthant``, the 1e-3 offset;
``finite_offset_between_limits_run`` (informational) 0.8 x ``max_stable_period_s`` from the
                        1e-3 offset, when that lies well above the every-orthant limit.

``passed``: the first four ended as predicted.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["law", "goal", "analyze", "regulation_loop", "summary_lines"]

#: Offsets of the verification runs (fractions of the task-region size, in x): a finite one
#: (1 mm for the 5.1 spec) and a small one that keeps the transient inside the linear regime.
OFFSET = 1e-3
SMALL_OFFSET = 1e-6
#: A run has diverged when |x - x_d| exceeds this fraction of the task-region size.
LEAVE = 0.05
#: Offset into an orthant used to evaluate a one-sided Jacobian (units of x).
ORTHANT_EPS = 1e-9


# ------------------------------------------------------------------------------------------------
# the law, composed from the model's functions


def _gains(model: Any) -> dict[str, float]:
    return dict(zip(model.gain_names, model.gains, strict=True))


def law(model: Any, *, t0: float | None = None, qdd: str = "jtimes") -> ca.Function:
    """The control law (53)-(55) composed from the model's named functions.

    Parameters
    ----------
    model : Model
    t0 : float, optional
        ``None``: the moving-trajectory law ``(q, qd, t, theta_hat) -> (tau, theta_hat_dot)``
        (equal to ``model.functions["controller"]``). A number: the regulation law with the
        trajectory frozen at ``t0`` (see the module docstring), ``(q, qd, theta_hat) -> ...``.
    qdd : {"jtimes", "jacobian"}
        How q_r-ddot is formed: one forward directional derivative
        ``jtimes(qd_r, [q; t], [qd; 1])`` (the model's method; the 5.1 law then has 1,350
        operations) or ``jacobian(qd_r, q) qd + jacobian(qd_r, t)`` (1,988).
    """
    from regfb_codegen.model.build import small_inverse

    F = model.functions
    n, nx, p = model.n, model.nx, model.p
    g = _gains(model)
    kp, ax, ar = g["k_p"], g["alpha_x"], g["alpha_r"]
    Ks = ca.diag(ca.DM([g[f"K_s[{i}]"] for i in range(n)]))
    Ld = ca.diag(ca.DM([g[f"L_d[{i}]"] for i in range(p)]))
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    th = ca.SX.sym("theta_hat", p)
    t = ca.SX.sym("t")
    tt = t if t0 is None else ca.SX(float(t0))
    x, Jx, r, Jr = F["kinematics"](q)
    w, _ = F["weight"](x)
    xd, _xdn, A, xdf = F["desired"](x, tt)
    if t0 is not None:
        xdf = ca.SX.zeros(nx)  # x_v frozen: x_v-dot = 0 in Eq. (51)
    _, dex = F["potential_x"](x, xd)
    _, der = F["potential_r"](r)
    G = ca.mtimes(Jx, Jx.T)
    G_safe = ca.if_else(ca.mmax(w) > 0, G, ca.SX.eye(nx))  # the guard of controller.py
    Jp = ca.mtimes(Jx.T, small_inverse(G_safe))
    B = ca.SX.eye(n) - ca.mtimes([Jp, A, Jx])
    rhs = ca.mtimes(Jp, xdf) - ax * ca.mtimes(Jx.T, dex) - ar * ca.mtimes(Jr.T, der)
    qd_r = ca.mtimes(small_inverse(B), rhs)
    if qdd == "jacobian":
        qdd_r = ca.mtimes(ca.jacobian(qd_r, q), qd)
        if t0 is None:
            qdd_r = qdd_r + ca.jacobian(qd_r, t)
    elif qdd == "jtimes":
        if t0 is None:
            qdd_r = ca.jtimes(qd_r, ca.vertcat(q, t), ca.vertcat(qd, 1))
        else:
            qdd_r = ca.jtimes(qd_r, q, qd)
    else:
        raise ValueError(f"qdd must be 'jacobian' or 'jtimes', not {qdd!r}")
    s = qd - qd_r
    Y = F["regressor"](q, qd, qd_r, qdd_r)
    v = ax * ca.mtimes(Jx.T, dex) + ar * ca.mtimes(Jr.T, der)
    tau = -ca.mtimes(B.T, kp * v) - ca.mtimes(Ks, s) + ca.mtimes(Y, th)  # (54)
    th_dot = -ca.mtimes([Ld, Y.T, s])  # (55)
    if t0 is None:
        return ca.Function("law", [q, qd, t, th], [tau, th_dot],
                           ["q", "qd", "t", "theta_hat"], ["tau", "theta_hat_dot"])
    return ca.Function("regulation_law", [q, qd, th], [tau, th_dot],
                       ["q", "qd", "theta_hat"], ["tau", "theta_hat_dot"])


def _law_check(model: Any, samples: int = 200, seed: int = 0) -> float:
    """Max relative difference between :func:`law` and ``model.functions["controller"]``."""
    f, ref = law(model), model.functions["controller"]
    rng = np.random.default_rng(seed)
    th0 = np.asarray(model.theta_hat0, dtype=float)
    worst = 0.0
    for _ in range(samples):
        a = [rng.uniform(-np.pi, np.pi, model.n), rng.uniform(-1, 1, model.n),
             rng.uniform(0, float(model.spec.simulation.duration)),
             th0 * rng.uniform(0.8, 1.2, model.p)]
        for u, v in zip(f(*a), ref(*a), strict=True):
            u, v = np.asarray(u).ravel(), np.asarray(v).ravel()
            worst = max(worst, float(np.max(np.abs(u - v))) / max(float(np.max(np.abs(v))), 1e-9))
    return worst


# ------------------------------------------------------------------------------------------------
# the goal


def goal(model: Any, t0: float = 0.0, q_guess: Sequence[float] | None = None) -> dict[str, Any]:
    """The equilibrium of the frozen problem: ``x(q*) = x_d(x(q*), t0)``, at rest.

    Damped Gauss-Newton on the kinematics from ``q_guess`` (default the spec's ``q0``), steps
    limited to 0.1 rad so that it stays on the starting branch (elbow up/down).
    """
    F = model.functions
    q = np.array(model.spec.simulation.q0 if q_guess is None else q_guess, dtype=float)
    err = math.inf
    for _ in range(500):
        x, Jx, *_ = F["kinematics"](q)
        x, Jx = np.asarray(x).ravel(), np.asarray(Jx)
        xd = np.asarray(F["desired"](x, t0)[0]).ravel()
        e = xd - x
        err = float(np.linalg.norm(e))
        if err < 1e-14:
            break
        lam = 1e-3 if err > 1e-6 else 0.0
        dq = Jx.T @ np.linalg.solve(Jx @ Jx.T + lam**2 * np.eye(Jx.shape[0]), e)
        step = float(np.linalg.norm(dq))
        if step > 0.1:
            dq *= 0.1 / step
        q = q + dq
    x, Jx, *_ = F["kinematics"](q)
    xd = np.asarray(F["desired"](x, t0)[0]).ravel()
    return {"q": q, "x": np.asarray(x).ravel(), "x_d": xd, "J_x": np.asarray(Jx),
            "kinematic_error": float(np.linalg.norm(np.asarray(x).ravel() - xd))}


# ------------------------------------------------------------------------------------------------
# linear algebra helpers


def _c2d(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    import control

    nz = A.shape[0]
    d = control.c2d(control.ss(A, B, np.eye(nz), np.zeros((nz, B.shape[1]))), T, method="zoh")
    return np.asarray(d.A), np.asarray(d.B)


def _rho(M: np.ndarray, marginal: int) -> float:
    """Spectral radius without the ``marginal`` eigenvalues nearest to 1."""
    ev = np.linalg.eigvals(M)
    if marginal:
        ev = ev[np.argsort(np.abs(ev - 1.0))][marginal:]
    return float(np.max(np.abs(ev))) if ev.size else 0.0


def _poles_json(p: np.ndarray) -> list[list[float]]:
    p = np.sort_complex(np.asarray(p, dtype=complex))
    return [[float(v.real), float(v.imag)] for v in p]


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _damp(Acl: np.ndarray, marginal: int = 0) -> dict[str, Any]:
    """Poles, natural frequencies and damping (``control.damp``); ``stable``: every pole but
    the ``marginal`` ones nearest to 0 has a negative real part."""
    import control

    nz = Acl.shape[0]
    sys = control.ss(Acl, np.zeros((nz, 1)), np.eye(nz), np.zeros((nz, 1)))
    with np.errstate(invalid="ignore", divide="ignore"):
        wn, zeta, poles = control.damp(sys, doprint=False)
    order = np.lexsort((np.imag(poles), np.real(poles)))
    rest = np.asarray(poles)[np.argsort(np.abs(poles))][marginal:]
    return {"poles": _poles_json(sys.poles()),
            "natural_frequencies_rad_s": [_num(wn[i]) for i in order],
            "damping": [_num(zeta[i]) for i in order],
            "stable": bool(np.all(np.real(rest) < 0))}


def _first_crossing(fun: Any, T0: float, T_cap: float, rtol: float = 1e-3) -> float | None:
    """Largest T >= T0 with fun(t) < 1 for every scanned t in [T0, T] (geometric scan by 1.25,
    then bisection to ``rtol``); None if fun(T0) >= 1; T_cap if never crossed below it."""
    if fun(T0) >= 1.0:
        return None
    lo, hi = T0, None
    T = T0
    while T < T_cap:
        T = min(T * 1.25, T_cap)
        if fun(T) >= 1.0:
            hi = T
            break
        lo = T
    if hi is None:
        return T_cap
    while (hi - lo) > rtol * lo:
        mid = math.sqrt(lo * hi)
        if fun(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo


# ------------------------------------------------------------------------------------------------
# the switched (cone-wise linear) sampled map


def _switched_growth(mats: np.ndarray, Jx: np.ndarray, n: int, steps: int = 1500,
                     starts: int = 12, seed: int = 1, proj: np.ndarray | None = None) -> float:
    """Asymptotic per-step growth of ``z <- mats[orthant(Jx z_q)] z`` (largest over starts)."""
    rng = np.random.default_rng(seed)
    nz = mats.shape[1]
    Z = rng.normal(size=(nz, starts))
    if proj is not None:
        Z = proj @ Z
    Z /= np.linalg.norm(Z, axis=0)
    weights = 1 << np.arange(Jx.shape[0])
    acc = np.zeros(starts)
    half = steps // 2
    for k in range(steps):
        idx = ((Jx @ Z[:n]) > 0).astype(int).T @ weights  # bit k set: axis k on the upper side
        Z = np.einsum("mij,jm->im", mats[idx], Z)
        if proj is not None:
            Z = proj @ Z
        nrm = np.linalg.norm(Z, axis=0)
        nrm = np.where(nrm > 0, nrm, 1e-300)
        Z /= nrm
        if k >= half:
            acc += np.log(nrm)
    return float(np.exp(np.max(acc) / (steps - half)))


def _orthant_label(bits: Sequence[int]) -> list[str]:
    return ["upper" if b else "lower" for b in bits]


# ------------------------------------------------------------------------------------------------
# nonlinear verification


def regulation_loop(model: Any, reg_law: ca.Function, T: float, substeps: int,
                    adapt: bool = False) -> ca.Function:
    """One sample of the frozen-goal firmware loop: ``z = (q, qd, theta_hat) -> z_next``
    (tau and theta_hat-dot from ``reg_law`` at the sample, tau held over ``T`` with RK4
    substeps of the true plant; theta_hat held, or advanced by Euler when ``adapt``)."""
    from regfb_codegen.run.simulation import rk4_plant_step

    n, p = model.n, model.p
    step = rk4_plant_step(model, T, substeps)
    z = ca.SX.sym("z", 2 * n + p)
    q, qd, th = z[:n], z[n:2 * n], z[2 * n:]
    tau, thd = reg_law(q, qd, th)
    qn, qdn = step(q, qd, tau)
    return ca.Function("regulation_step", [z], [ca.vertcat(qn, qdn, th + T * thd if adapt else th)])


def _pwl_orbit(mats: np.ndarray, Jx: np.ndarray, n: int, z0: np.ndarray,
               steps: int) -> dict[str, float]:
    """The switched linear map from ``z0``: peak gains of the x error and of the state."""
    weights = 1 << np.arange(Jx.shape[0])
    z = z0.copy()
    ex0 = float(np.linalg.norm(Jx @ z0[:n]))
    e0 = float(np.linalg.norm(z0))
    gx = gz = 1.0
    for _ in range(steps):
        idx = int(((Jx @ z[:n]) > 0).astype(int) @ weights)
        z = mats[idx] @ z
        gx = max(gx, float(np.linalg.norm(Jx @ z[:n])) / ex0)
        gz = max(gz, float(np.linalg.norm(z)) / e0)
        if not np.isfinite(gz) or gz > 1e12:
            break
    return {"peak_x_error_gain": gx, "peak_state_error_gain": gz}


def _run(model: Any, reg_law: ca.Function, x_d: np.ndarray,
         z0: np.ndarray, T: float, max_steps: int, predicted: float, leave: float,
         pwl: dict[str, float], adapt: bool = False) -> dict[str, Any]:
    """One nonlinear sampled run of the frozen-goal loop (see :func:`regulation_loop`).

    The error is ``|(x - x_d, qd)|`` (m, rad/s): zero on the whole equilibrium set, which for a
    redundant arm is a self-motion manifold through q*, not the point q*. converged: the error
    below 1e-3 of its initial value; diverged: not finite, or ``|x - x_d|`` above ``leave``
    (the arm has left the neighbourhood of the goal)."""
    n = model.n
    kin = model.functions["kinematics"]
    substeps = int(min(64, max(4, math.ceil(T / 2.5e-4))))
    chunk = 500
    step = regulation_loop(model, reg_law, T, substeps, adapt).mapaccum("regulation_chunk",
                                                                       chunk)
    x0 = np.asarray(kin(z0[:n])[0]).ravel()
    ex0 = float(np.linalg.norm(x0 - x_d))
    e0 = float(math.hypot(ex0, float(np.linalg.norm(z0[n:2 * n]))))
    errs, xerrs = [e0], [ex0]
    z = z0.copy()
    outcome = "undecided"
    k = 0
    while k < max_steps:
        Z = np.asarray(step(z))
        X = np.asarray(kin.map(chunk)(Z[:n])[0])
        EX = np.linalg.norm(X - x_d[:, None], axis=0)
        E = np.hypot(EX, np.linalg.norm(Z[n:2 * n], axis=0))
        bad = ~np.isfinite(E) | ~np.isfinite(EX) | (EX > leave)
        if np.any(bad):
            j = int(np.argmax(bad))
            errs.extend(E[:j + 1].tolist())
            xerrs.extend(EX[:j + 1].tolist())
            k += j + 1
            outcome = "diverged"
            break
        errs.extend(E.tolist())
        xerrs.extend(EX.tolist())
        k += chunk
        z = Z[:, -1].copy()
        if E[-1] < 1e-3 * e0:
            outcome = "converged"
            break
    e = np.asarray(errs)
    ex = np.asarray(xerrs)
    idx = np.flatnonzero(np.isfinite(e) & (e > 0))
    tail = idx[len(idx) // 2:]
    fit = None
    if tail.size >= 4:
        fit = float(np.exp(np.polyfit(tail.astype(float), np.log(e[tail]), 1)[0]))
    finite_ex = ex[np.isfinite(ex)]
    return {"period_s": T, "rate_hz": 1.0 / T, "substeps": substeps, "adaptation": adapt,
            "predicted": "stable" if predicted < 1.0 else "unstable",
            "predicted_growth_per_sample": predicted,
            "predicted_peak_x_error_gain": pwl["peak_x_error_gain"],
            "outcome": outcome, "steps": int(k), "simulated_s": float(k * T),
            "initial_error": e0, "initial_x_error_m": ex0,
            "final_error": float(e[-1]) if np.isfinite(e[-1]) else None,
            "peak_x_error_gain": float(np.max(finite_ex)) / ex0 if finite_ex.size else None,
            "measured_growth_per_sample": fit}


# ------------------------------------------------------------------------------------------------
# analyze


def analyze(model: Any, *, t0: float = 0.0, rate_hz: float | None = None,
            verify: bool = True) -> dict[str, Any]:
    """Linearize the frozen-goal closed loop and check the sampled-data prediction.

    Parameters
    ----------
    model : Model
        The built model.
    t0 : float, optional
        Time at which the trajectory is frozen [s].
    rate_hz : float, optional
        Control rate; default ``spec.simulation.rate_hz``.
    verify : bool, optional
        Run the nonlinear sampled verification runs (see the module docstring).

    Returns
    -------
    dict
        The JSON-ready report (see the module docstring).
    """
    n, nx = model.n, model.nx
    rate = float(model.spec.simulation.rate_hz if rate_hz is None else rate_hz)
    T_spec = 1.0 / rate
    reg = law(model, t0=t0)
    theta = np.asarray(model.theta_true, dtype=float)
    gl = goal(model, t0)
    q_star, Jx = gl["q"], gl["J_x"]
    tau_star = np.asarray(reg(q_star, np.zeros(n), theta)[0]).ravel()
    qdd_star = np.asarray(model.functions["plant"](q_star, np.zeros(n), tau_star,
                                                   np.asarray(model.pi_true, dtype=float))).ravel()
    A, B = _plant_jacobians(model, q_star, tau_star)
    orthants, Ks, Ks_by_index, dq_goal = _orthant_gains(model, reg, q_star, Jx, theta)
    K_goal = Ks_by_index[0]  # what AD returns at x = x_d exactly: every axis on its lower side
    loop = _ConeWiseLoop.at_goal(A, B, Ks_by_index, K_goal, Jx, n)

    T_cap = 10.0
    per = _orthant_table(loop, orthants, Ks, T_spec, T_cap)
    goal_d = _damp(A + B @ K_goal, loop.marginal)
    T_goal = _first_crossing(loop.rho_of(K_goal), T_spec, T_cap)
    T_switched = _first_crossing(loop.switched, T_spec, T_cap)
    T_every = [o["max_stable_period_s"] for o in per]
    T_every_min = None if any(v is None for v in T_every) else min(T_every)
    ev_full, adapt_marginal = _adaptation_poles(model, reg, q_star + dq_goal, theta)

    out: dict[str, Any] = {
        "spec": model.name,
        "setting": (f"regulation at the trajectory frozen at t0 = {t0:g} s (x_v = x_v(t0), "
                    "x_v-dot = 0), arm at rest at x_d, theta_hat = theta (true, frozen); "
                    "state (q, qd); sampled: ZOH, no delay"),
        "t0": t0,
        "goal": {"q": q_star.tolist(), "x_d": gl["x_d"].tolist(),
                 "kinematic_error": gl["kinematic_error"], "tau": tau_star.tolist(),
                 "qdd_residual": float(np.max(np.abs(qdd_star)))},
        "law_check_max_rel_diff": _law_check(model),
        "rate_hz": rate,
        "period_s": T_spec,
        "delay": "none: tau_k from the measurement at t_k, held on [t_k, t_k + T)",
        "poles_continuous": goal_d["poles"],
        "natural_frequencies_rad_s": goal_d["natural_frequencies_rad_s"],
        "damping": goal_d["damping"],
        "goal_linearization_sides": _orthant_label([0] * nx),
        "continuous_stable": bool(all(o["stable"] for o in per) and goal_d["stable"]),
        "poles_with_adaptation": _poles_json(ev_full),
        "adaptation_marginal_modes": adapt_marginal,
        "marginal_modes": loop.marginal,
        "spectral_radius": max(o["spectral_radius"] for o in per),
        "spectral_radius_goal_linearization": loop.rho_of(K_goal)(T_spec),
        "switched_growth_factor": loop.switched(T_spec),
        "power_iteration_horizon_s": loop.horizon,
        "max_stable_period_s": T_switched,
        "max_stable_rate_hz": None if not T_switched else 1.0 / T_switched,
        "max_stable_period_s_goal_linearization": T_goal,
        "max_stable_period_s_every_orthant": T_every_min,
        "max_stable_period_cap_s": T_cap,
        "orthants": per,
        "matrices": {"A": A.tolist(), "B": B.tolist(), "K_goal": K_goal.tolist()},
    }
    if verify:
        out["verification"] = _verify(model, reg, q_star, gl["x_d"], Jx, theta, T_spec,
                                      T_switched, T_every_min, loop.switched, loop.maps)
    return out


def _plant_jacobians(model: Any, q_star: np.ndarray,
                     tau_star: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)``: the true plant's Jacobians in the state ``(q, q-dot)`` and in tau at rest at
    ``q_star`` under ``tau_star``."""
    n = model.n
    pi = np.asarray(model.pi_true, dtype=float)
    zs, us = ca.SX.sym("z", 2 * n), ca.SX.sym("tau", n)
    f_pl = ca.vertcat(zs[n:], model.functions["plant"](zs[:n], zs[n:], us, pi))
    jac_pl = ca.Function("jac_plant", [zs, us], [ca.jacobian(f_pl, zs), ca.jacobian(f_pl, us)])
    A, B = (np.asarray(v) for v in jac_pl(np.concatenate([q_star, np.zeros(n)]), tau_star))
    return A, B


def _orthant_gains(model: Any, reg: ca.Function, q_star: np.ndarray, Jx: np.ndarray,
                   theta: np.ndarray) -> tuple[list[tuple[int, ...]], list[np.ndarray],
                                               list[np.ndarray], np.ndarray]:
    """The controller gain ``K = d tau / d (q, q-dot)`` on each side of the kink at the goal.

    Returns ``(orthants, Ks, Ks_by_index, dq_goal)``: the orthants of ``x - x_d`` (bits, 1 =
    upper side, in ``itertools.product`` order), the one-sided gain of each, the same gains by
    orthant index (bit k, value ``1 << k``, set = axis k upper) and the joint offset into the
    all-lower orthant.
    """
    n, nx = model.n, model.nx
    zs = ca.SX.sym("z", 2 * n)
    tau_z = reg(zs[:n], zs[n:], theta)[0]
    jac_k = ca.Function("jac_law", [zs], [ca.jacobian(tau_z, zs)])
    Jp = np.linalg.pinv(Jx)
    if nx > 10:
        from regfb_codegen.errors import SpecError

        raise SpecError(f"regfb analyze enumerates the 2^dim x orthants of x - x_d: at most "
                        f"dim x = 10, found {nx} (feature points x coordinates)",
                        file=getattr(model.spec, "file", None))
    orthants = list(itertools.product((0, 1), repeat=nx))
    Ks = []
    dq_goal = Jp @ (-ORTHANT_EPS * np.ones(nx) / math.sqrt(nx))  # inside the all-lower orthant
    zero = np.zeros(n)
    for bits in orthants:
        sig = np.array([1.0 if b else -1.0 for b in bits])
        dq = Jp @ (ORTHANT_EPS * sig / math.sqrt(nx))
        Ks.append(np.asarray(jac_k(np.concatenate([q_star + dq, zero]))))
    # orthant index: bit k (value 1 << k) set = axis k upper; itertools.product puts axis 0 first
    order = [sum(b << k for k, b in enumerate(bits)) for bits in orthants]
    Ks_by_index: list[np.ndarray] = [np.empty(0)] * len(orthants)
    for i, idx in enumerate(order):
        Ks_by_index[idx] = Ks[i]
    return orthants, Ks, Ks_by_index, dq_goal


@dataclass
class _ConeWiseLoop:
    """The sampled cone-wise linear loop near the goal: plant ``(A, B)`` under zero-order hold,
    one gain per orthant, the marginal (self-motion) modes projected out."""

    A: np.ndarray
    B: np.ndarray
    Ks_by_index: list[np.ndarray]
    Jx: np.ndarray
    n: int
    marginal: int
    proj: np.ndarray | None
    horizon: float

    @classmethod
    def at_goal(cls, A: np.ndarray, B: np.ndarray, Ks_by_index: list[np.ndarray],
                K_goal: np.ndarray, Jx: np.ndarray, n: int) -> _ConeWiseLoop:
        """The loop with its marginal modes (zero poles of the goal linearization, common to the
        orthants) and its power-iteration horizon (10 time constants of the slowest
        non-marginal pole over the orthants)."""
        ev0 = np.linalg.eigvals(A + B @ K_goal)
        scale = max(1.0, float(np.max(np.abs(ev0))))
        marginal = int(np.sum(np.abs(ev0) < 1e-9 * scale))
        proj = None
        if marginal:
            import scipy.linalg

            w, vl, vr = scipy.linalg.eig(A + B @ K_goal, left=True, right=True)
            sel = np.argsort(np.abs(w))[:marginal]
            V, W = vr[:, sel], vl[:, sel]
            proj = np.real(np.eye(2 * n) - V @ np.linalg.solve(W.conj().T @ V, W.conj().T))
        slow = []
        for K in Ks_by_index:
            ev = np.linalg.eigvals(A + B @ K)
            ev = ev[np.argsort(np.abs(ev))][marginal:]
            slow.append(float(np.min(np.abs(ev.real))) if ev.size else 1.0)
        return cls(A, B, Ks_by_index, Jx, n, marginal, proj, 10.0 / max(min(slow), 1e-3))

    def rho_of(self, K: np.ndarray) -> Callable[[float], float]:
        """``T -> `` spectral radius of ``Phi(T) + Gamma(T) K`` (marginal modes excluded)."""
        def fun(T: float) -> float:
            Ad, Bd = _c2d(self.A, self.B, T)
            return _rho(Ad + Bd @ K, self.marginal)
        return fun

    def maps(self, T: float) -> np.ndarray:
        """The per-orthant sampled maps at period ``T``, by orthant index."""
        Ad, Bd = _c2d(self.A, self.B, T)
        return np.stack([Ad + Bd @ K for K in self.Ks_by_index])

    def switched(self, T: float) -> float:
        """Asymptotic per-sample growth of the switched map at period ``T``."""
        mats = self.maps(T)
        steps = int(min(40_000, max(1_000, math.ceil(self.horizon / T))))
        return _switched_growth(mats, self.Jx, self.n, steps=steps, proj=self.proj)


def _orthant_table(loop: _ConeWiseLoop, orthants: Sequence[Sequence[int]],
                   Ks: Sequence[np.ndarray], T_spec: float, T_cap: float) -> list[dict[str, Any]]:
    """Per orthant: the continuous poles and damping, the spectral radius at ``T_spec`` and the
    longest stable period up to ``T_cap``."""
    per = []
    for bits, K in zip(orthants, Ks, strict=True):
        d = _damp(loop.A + loop.B @ K, loop.marginal)
        fun = loop.rho_of(K)
        d.update(sides=_orthant_label(bits), spectral_radius=fun(T_spec),
                 max_stable_period_s=_first_crossing(fun, T_spec, T_cap))
        per.append(d)
    return per


def _adaptation_poles(model: Any, reg: ca.Function, q: np.ndarray,
                      theta: np.ndarray) -> tuple[np.ndarray, int]:
    """Poles of the loop with the estimate as a state, ``z = (q, qd, theta_hat)``, linearized at
    rest at ``q`` with ``theta_hat = theta``, and how many of them are marginal."""
    n, p = model.n, model.p
    pi = np.asarray(model.pi_true, dtype=float)
    zf = ca.SX.sym("zf", 2 * n + p)
    tau_f, thd_f = reg(zf[:n], zf[n:2 * n], zf[2 * n:])
    f_full = ca.vertcat(zf[n:2 * n], model.functions["plant"](zf[:n], zf[n:2 * n], tau_f, pi),
                        thd_f)
    A_full = np.asarray(ca.Function("jf", [zf], [ca.jacobian(f_full, zf)])(
        np.concatenate([q, np.zeros(n), theta])))
    ev_full = np.linalg.eigvals(A_full)
    adapt_marginal = int(np.sum(np.abs(ev_full) < 1e-9 * max(1.0, float(np.max(np.abs(ev_full))))))
    return ev_full, adapt_marginal


def _verify(model: Any, reg: ca.Function, q_star: np.ndarray, x_d: np.ndarray,
            Jx: np.ndarray, theta: np.ndarray, T_spec: float, T_max: float | None,
            T_every: float | None, switched: Any, maps: Any) -> dict[str, Any]:
    n = model.n
    ft = model.spec.features[0].task
    size = max(abs(float(u) - float(lo)) for lo, u in zip(ft.lower, ft.upper, strict=True))
    nx = Jx.shape[0]
    direction = -np.ones(nx) / math.sqrt(nx)  # every axis on its lower side
    dq = np.linalg.pinv(Jx) @ direction
    leave = LEAVE * size
    res: dict[str, Any] = {
        "offset_finite_m": OFFSET * size, "offset_small_m": SMALL_OFFSET * size,
        "offset_direction_x": direction.tolist(), "leave_m": leave,
        "criteria": "converged: |(x - x_d, qd)| down by 1e3; diverged: not finite or "
                    f"|x - x_d| > {leave:g} m; theta_hat = theta held (as in the "
                    "linearization), except spec_rate_run_adaptive (Euler adaptation)"}

    def run(T: float, offset: float, steps: int, adapt: bool = False) -> dict[str, Any]:
        z0 = np.concatenate([q_star + offset * dq, np.zeros(n), theta])
        pwl = _pwl_orbit(maps(T), Jx, n, np.concatenate([offset * dq, np.zeros(n)]),
                         min(steps, 20_000))
        return _run(model, reg, x_d, z0, T, steps, switched(T), leave, pwl, adapt)

    def agrees(r: dict[str, Any]) -> bool:
        return r["outcome"] == ("converged" if r["predicted"] == "stable" else "diverged")

    finite, small = OFFSET * size, SMALL_OFFSET * size
    res["spec_rate_run"] = run(T_spec, finite, 200_000)
    checks = [agrees(res["spec_rate_run"])]
    # informational: the same with the adaptation running (Euler, as the firmware)
    res["spec_rate_run_adaptive"] = run(T_spec, finite, 200_000, adapt=True)
    if T_max is not None:
        res["stable_run"] = run(0.8 * T_max, small, 40_000)
        res["unstable_run"] = run(1.25 * T_max, small, 40_000)
        checks += [agrees(res["stable_run"]), agrees(res["unstable_run"])]
    if T_every is not None:
        res["every_orthant_run"] = run(0.8 * T_every, finite, 100_000)
        checks.append(agrees(res["every_orthant_run"]))
        if T_max is not None and T_max > 1.1 * T_every:
            # informational: between the two limits, from the finite offset
            res["finite_offset_between_limits_run"] = run(0.8 * T_max, finite, 40_000)
    res["passed"] = bool(all(checks))
    return res


# ------------------------------------------------------------------------------------------------
# report


def _c(v: Sequence[float]) -> str:
    re_, im = v
    return f"{re_:.4g}" if im == 0 else f"{re_:.4g}{im:+.4g}j"


def summary_lines(rep: dict[str, Any]) -> list[str]:
    """Human-readable report of :func:`analyze`."""
    L = [f"{rep['spec']}: {rep['setting']}",
         f"goal q* = {np.round(rep['goal']['q'], 6).tolist()}, x_d = "
         f"{np.round(rep['goal']['x_d'], 6).tolist()}",
         f"continuous poles (goal linearization, sides {rep['goal_linearization_sides']}): "
         + ", ".join(_c(p) for p in rep["poles_continuous"]),
         "  natural frequencies [rad/s]: "
         + ", ".join("-" if v is None else f"{v:.4g}" for v in rep["natural_frequencies_rad_s"]),
         "  damping: " + ", ".join("-" if v is None else f"{v:.3g}" for v in rep["damping"]),
         f"continuous loop stable (every orthant): {rep['continuous_stable']}"
         + (f" ({rep['marginal_modes']} marginal pole(s) at 0: self-motion)"
            if rep["marginal_modes"] else ""),
         f"with adaptation: {rep['adaptation_marginal_modes']} marginal pole(s) at 0"]
    for o in rep["orthants"]:
        L.append(f"  orthant {o['sides']}: poles " + ", ".join(_c(p) for p in o["poles"])
                 + f"; rho({rep['period_s']:g} s) = {o['spectral_radius']:.6f}, "
                 f"max stable period {o['max_stable_period_s']}")
    def ms(v: float | None) -> str:
        return "none (unstable at the spec's rate)" if v is None else f"{v * 1e3:.4g} ms"

    L += [f"sampled at {rep['rate_hz']:g} Hz (ZOH, no delay): spectral radius "
          f"{rep['spectral_radius']:.6f} (largest over orthants), switched growth "
          f"{rep['switched_growth_factor']:.6f}",
          f"longest stable sample period: {ms(rep['max_stable_period_s'])} (switched map, "
          f"local); every one-sided linearization stable up to "
          f"{ms(rep['max_stable_period_s_every_orthant'])}; the goal linearization alone "
          f"{ms(rep['max_stable_period_s_goal_linearization'])}"]
    robust = rep["max_stable_period_s_every_orthant"]
    if robust:
        L.append(f"the spec's period {rep['period_s'] * 1e3:g} ms is {robust / rep['period_s']:.3g}"
                 f"x below the every-orthant limit")
    ver = rep.get("verification")
    if ver:
        for key in ("spec_rate_run", "spec_rate_run_adaptive", "stable_run", "unstable_run",
                    "every_orthant_run", "finite_offset_between_limits_run"):
            r = ver.get(key)
            if r:
                mg = r["measured_growth_per_sample"]
                L.append(f"  {key}: T = {r['period_s']:.5g} s, offset "
                         f"{r['initial_x_error_m']:.2g} m: predicted {r['predicted']} (growth "
                         f"{r['predicted_growth_per_sample']:.5f}, peak x gain "
                         f"{r['predicted_peak_x_error_gain']:.3g}) -> {r['outcome']} after "
                         f"{r['steps']} samples (growth {mg if mg is None else f'{mg:.5f}'}, "
                         f"peak x gain {r['peak_x_error_gain']:.3g})")
        L.append(f"verification: {'passed' if ver['passed'] else 'FAILED'}")
    return L
