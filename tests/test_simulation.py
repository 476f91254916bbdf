"""Tests of the simulation harness (:mod:`regfb_codegen.run.simulation`) and the figure.

Most tests run on a small stand-in: a 2-link planar arm with a Cartesian PD controller that has
the function contract of :class:`regfb_codegen.model.Model` (``controller``, ``diagnostics``,
``plant``, ``kinematics``, ``desired``), so the harness is checked independently of the real
regional feedback model. For constant x_d its V = 1/2 qd' M qd + 1/2 k_p |x - x_d|^2 is an exact
Lyapunov function with dV/dt = -k_d |qd|^2. The last tests close the loop on the real Sec. 5.1
spec when :func:`regfb_codegen.build` is available.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from regfb_codegen import spec as S
from regfb_codegen.core.numeric import FastFunction
from regfb_codegen.run.simulation import (
    SimulationResult,
    compute_metrics,
    rk4_plant_step,
    simulate,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC_51 = os.path.join(ROOT, "specs", "paper_5_1_singularity.yaml")

L1 = L2 = 0.3609


# --------------------------------------------------------------------------------------------------
# Stand-in model
# --------------------------------------------------------------------------------------------------
def _spec(amplitude: float, duration: float = 2.0, rate: float = 1000.0,
          q0=(1.6266085, 0.0270418)) -> S.Spec:
    """A Spec (the real dataclasses) with the geometry of Sec. 5.1."""
    ext = S.DesiredExternal(center=(0.0, 0.0), semi_axes=(0.718, 0.718), order=2, kappa=0.65,
                            k_x=6000.0, weight=S.Weight(semi_axes=(0.4667, 0.4667), kappa=0.85))
    inn = S.DesiredInternal(center=(0.0, 0.0), semi_axes=(0.112, 0.112), order=2, kappa=1.5,
                            k_x=2e5, k_c=0.1, weight=S.Weight(semi_axes=(0.25, 0.25), kappa=0.7))
    traj = S.Trajectory(constant=(-0.35, 0.13),
                        varying=(f"{amplitude}*cos(0.4*t - pi/2)", f"{amplitude}*sin(0.4*t - pi/2)"),
                        period=2 * math.pi / 0.4)
    feat = S.Feature(external=ext, internal=(inn,),
                     task=S.TaskRegion(lower=(-0.51, -0.51), upper=(0.51, 0.51), k_T=0.3),
                     trajectory=traj)
    links = (S.Link(L1, 1.6, (0.18, 0.0), 0.02), S.Link(L2, 0.8, (0.16, 0.0), 0.01))
    return S.Spec(
        name="standin", description="PD stand-in",
        robot=S.Robot(kind="planar", links=links, gravity=(0.0, 0.0)),
        r=S.TaskVariable("joint"), x=S.TaskVariable("cartesian"),
        reaching=(S.JointRegion("external", 200.0, 2, 0.0, math.pi / 15),
                  S.JointRegion("internal", 200.0, 2, math.pi, math.pi / 10)),
        features=(feat,), N=4,
        controller=S.Controller(k_p=1.0, alpha_x=1.0, alpha_r=1.0, K_s=(5e-4, 5e-4)),
        adaptation=S.Adaptation(L_d=(1e-3,), theta0=None),
        simulation=S.Simulation(plant=(S.PlantLink(1.92, (0.19, 0.0), 0.024),
                                       S.PlantLink(0.96, (0.17, 0.01), 0.012)),
                                q0=tuple(q0), qd0=(0.0, 0.0), duration=duration, rate_hz=rate,
                                rtol=1e-10, atol=1e-12, mode="sampled", backend="symbolic"),
        codegen=S.Codegen(prefix="standin"))


@dataclass(frozen=True)
class StandIn:
    """Model-like object with the function contract of :class:`regfb_codegen.model.Model`."""

    spec: S.Spec
    n: int
    nx: int
    nr: int
    m: int
    theta_names: tuple
    pi_names: tuple
    theta_hat0: tuple
    pi_true: tuple
    theta_true: tuple
    functions: MappingProxyType = field(repr=False)


def _dynamics(q, qd, pi):
    """M, C of a planar 2-link arm; pi = (m, cx, cy, I) per link (I about the centre of mass)."""
    m1, cx1, cy1, I1, m2, cx2, cy2, I2 = (pi[i] for i in range(8))
    c1 = ca.vertcat(cx1 * ca.cos(q[0]) - cy1 * ca.sin(q[0]), cx1 * ca.sin(q[0]) + cy1 * ca.cos(q[0]))
    a = q[0] + q[1]
    c2 = ca.vertcat(L1 * ca.cos(q[0]) + cx2 * ca.cos(a) - cy2 * ca.sin(a),
                    L1 * ca.sin(q[0]) + cx2 * ca.sin(a) + cy2 * ca.cos(a))
    J1, J2 = ca.jacobian(c1, q), ca.jacobian(c2, q)
    M = m1 * J1.T @ J1 + m2 * J2.T @ J2 + ca.vertcat(ca.horzcat(I1 + I2, I2), ca.horzcat(I2, I2))
    n = 2
    C = ca.SX.zeros(n, n)
    dM = [ca.jacobian(M[:, k], q) for k in range(n)]  # dM[k][i, j] = dM_ik/dq_j
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(0.5 * (dM[j][i, k] + dM[k][i, j] - dM[j][k, i]) * qd[k] for k in range(n))
    return M, C


def make_standin(amplitude: float = 0.0, kp: float = 40.0, kd: float = 2.0, gamma: float = 0.5,
                 **spec_kw) -> StandIn:
    """Cartesian PD on a 2-link arm, tracking x_c + amplitude [cos, sin](0.4 t - pi/2)."""
    spec = _spec(amplitude, **spec_kw)
    q, qd, t = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("t")
    th, theta, tau, pi = ca.SX.sym("theta_hat", 2), ca.SX.sym("theta", 8), ca.SX.sym("tau", 2), \
        ca.SX.sym("pi", 8)
    x = ca.vertcat(L1 * ca.cos(q[0]) + L2 * ca.cos(q[0] + q[1]),
                   L1 * ca.sin(q[0]) + L2 * ca.sin(q[0] + q[1]))
    J = ca.jacobian(x, q)
    xd = ca.vertcat(-0.35 + amplitude * ca.cos(0.4 * t - ca.pi / 2),
                    0.13 + amplitude * ca.sin(0.4 * t - ca.pi / 2))
    e = x - xd
    u = -J.T @ (kp * e) - kd * qd
    thd = -gamma * (th - ca.DM([1.0, -2.0]))  # independent of the state: Euler is checkable
    f = {}
    f["controller"] = ca.Function("controller", [q, qd, t, th], [u, thd],
                                  ["q", "qd", "t", "theta_hat"], ["tau", "theta_hat_dot"])
    M, C = _dynamics(q, qd, pi)
    f["plant"] = ca.Function("plant", [q, qd, tau, pi], [ca.solve(M, tau - C @ qd)],
                             ["q", "qd", "tau", "pi"], ["qdd"])
    Mt, _ = _dynamics(q, qd, theta)
    V = 0.5 * qd.T @ Mt @ qd + 0.5 * kp * ca.sumsqr(e)
    Vdot = -kd * ca.sumsqr(qd)
    r_act = ca.if_else(q[1] ** 2 < (ca.pi / 15) ** 2, 1, 0)
    f["diagnostics"] = ca.Function(
        "diagnostics", [q, qd, t, th, theta],
        [x, xd, xd, ca.SX(1), e, ca.SX.zeros(2), qd, ca.SX.zeros(2), V, Vdot, r_act, ca.SX(1),
         ca.det(J)],
        ["q", "qd", "t", "theta_hat", "theta"],
        ["x", "x_d", "x_d_nominal", "w", "de_x", "de_r", "s", "qd_r", "V", "Vdot", "r_active",
         "x_active", "det_B"])
    f["kinematics"] = ca.Function("kinematics", [q], [x, J, q, ca.SX.eye(2)], ["q"],
                                  ["x", "J_x", "r", "J_r"])
    xs = ca.SX.sym("x", 2)
    f["desired"] = ca.Function("desired", [xs, t], [xd, xd, ca.SX.zeros(2), ca.SX.zeros(2, 2),
                                                    ca.SX.zeros(2)],
                               ["x", "t"], ["x_d", "x_d_nominal", "xd_a", "A", "xd_f"])
    pi_true = (1.92, 0.19, 0.0, 0.024, 0.96, 0.17, 0.01, 0.012)
    return StandIn(spec=spec, n=2, nx=2, nr=2, m=1, theta_names=("a", "b"),
                   pi_names=tuple(f"pi{i}" for i in range(8)), theta_hat0=(0.0, 0.0),
                   pi_true=pi_true, theta_true=pi_true, functions=MappingProxyType(f))


class PyBackend:
    """A backend object wrapping the stand-in controller the slow way (like a generated module)."""

    kind = "test-object"

    def __init__(self, model):
        self.f = model.functions["controller"]

    def controller(self, q, qd, t, theta_hat):
        tau, thd = self.f(q, qd, t, theta_hat)
        return np.asarray(tau).ravel(), np.asarray(thd).ravel()


@pytest.fixture(scope="module")
def reg():
    return make_standin(amplitude=0.0)


@pytest.fixture(scope="module")
def trk():
    return make_standin(amplitude=0.1)


# --------------------------------------------------------------------------------------------------
# Plant integration
# --------------------------------------------------------------------------------------------------
def test_fast_call_matches_casadi(reg):
    f = reg.functions["plant"]
    fast = FastFunction(f)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = [rng.normal(size=2), rng.normal(size=2), rng.normal(size=2), np.array(reg.pi_true)]
        np.testing.assert_array_equal(fast(*a)[0], np.asarray(f(*a)).ravel())


def test_rk4_plant_matches_solve_ivp(reg):
    """Fixed-step RK4 (4 substeps at 1 kHz) against solve_ivp (rtol 1e-12) over 1 s of ZOH torque."""
    T = 1e-3
    step = FastFunction(rk4_plant_step(reg, T, 4))
    plant = FastFunction(reg.functions["plant"])
    pi = np.array(reg.pi_true)
    q, qd = np.array([0.4, 1.1]), np.array([0.5, -0.8])
    y = np.concatenate([q, qd])
    for k in range(1000):
        tau = np.array([0.6 * math.sin(3 * k * T), -0.3 + 0.4 * math.cos(5 * k * T)])
        qn, qdn = step(q, qd, tau)
        q, qd = qn.copy(), qdn.copy()
        sol = solve_ivp(lambda _t, z, tau=tau: np.concatenate([z[2:], plant(z[:2], z[2:], tau, pi)[0]]),
                        (0, T), y, method="DOP853", rtol=1e-12, atol=1e-14)
        y = sol.y[:, -1]
    assert np.max(np.abs(np.concatenate([q, qd]) - y)) < 1e-8
    assert np.max(np.abs(qd)) > 0.1  # the test moved the arm


# --------------------------------------------------------------------------------------------------
# Metrics on synthetic arrays
# --------------------------------------------------------------------------------------------------
def _synthetic():
    t = np.arange(11) * 0.5  # 0 ... 5 s
    x = np.zeros((11, 2))
    x_d = np.zeros((11, 2))
    x_d[:, 0] = [3, 4, 0, 0, 0, 0, 0, 0.1, 0.2, 0.0, 0.05]
    x_d[:, 1] = [4, 3, 0, 0, 0, 0, 0, 0.0, 0.0, 0.3, 0.12]   # |e| = 5,5,0,...,0.1,0.2,0.3,0.13
    x_dn = x_d.copy()
    x_dn[9] = [0.0, 0.4]
    V = np.array([10, 8, 8, 9, 6, 0, 0, 1e-3, 5e-4, 5e-4, 4e-4])
    Vdot = np.array([-1, -2, -1e-3, 0.5, -2, 0, 0, -1, -1, -1, -1])
    r_active = np.array([1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 0])
    tau = np.zeros((11, 2))
    tau[:, 0] = [0, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2]
    tau[:, 1] = [0, 0, 0, 0, 0, -3, -3.5, -3.5, -3.5, -3.5, -3.5]  # largest step 3 at t = 2.0
    det_B = np.linspace(1.0, 0.25, 11)
    diag = dict(x=x, x_d=x_d, x_d_nominal=x_dn, V=V, Vdot=Vdot, r_active=r_active, det_B=det_B)
    return t, tau, diag


def test_metrics_by_hand():
    t, tau, diag = _synthetic()
    m = compute_metrics(t, tau, diag, period=1.5)
    assert m["tracking_error_final"] == pytest.approx(0.13)
    assert m["tracking_error_max_last_period"] == pytest.approx(0.3)  # t in [3.5, 5]
    assert m["nominal_error_max_last_period"] == pytest.approx(0.4)
    assert m["time_left_r_region"] == 1.0
    assert m["time_r_region_final_exit"] == 3.0
    # V rises 8 -> 9 at t = 1.0 (1/8) and 0 -> 1e-3 at t = 3.0 (1e-3 / max(0, tiny)): with the
    # default floor the second dominates, with a floor of 1e-2 it is 0.1 < 1/8
    m2 = compute_metrics(t, tau, diag, period=1.5, tiny=1e-2)
    assert m2["lyapunov_max_increase"] == pytest.approx(1 / 8)
    assert m2["lyapunov_max_increase_at"] == 1.0
    assert m["lyapunov_max_increase_at"] == 3.0
    assert m["lyapunov_max_increase"] == pytest.approx(1e-3 / np.finfo(float).tiny)
    assert m["lyapunov_max_increase_abs"] == pytest.approx(1.0)
    assert m["vdot_max"] == 0.5
    assert m["torque_max_jump"] == 3.0
    assert m["det_B_min"] == 0.25
    assert m["x_start"] == [0.0, 0.0]


def test_lyapunov_rate_mismatch():
    """dV against the trapezoid integral of Vdot: ~0 for a consistent pair, the offset otherwise."""
    t = np.linspace(0.0, 2.0, 2001)
    V = np.exp(-t)
    diag = dict(x=np.zeros((t.size, 2)), x_d=np.zeros((t.size, 2)),
                x_d_nominal=np.zeros((t.size, 2)), V=V, Vdot=-np.exp(-t),
                r_active=np.zeros(t.size))
    tau = np.zeros((t.size, 2))
    m = compute_metrics(t, tau, diag, period=1.0)
    assert m["lyapunov_rate_mismatch"] < 1e-10  # trapezoid error h^3/12 ~ 1e-10
    m = compute_metrics(t, tau, dict(diag, Vdot=-np.exp(-t) + 0.1), period=1.0)
    assert m["lyapunov_rate_mismatch"] == pytest.approx(0.1 * 1e-3, rel=1e-6)


def test_metrics_edge_cases():
    t, tau, diag = _synthetic()
    diag = dict(diag, V=np.linspace(5, 1, 11), r_active=np.ones(11))
    m = compute_metrics(t, tau, diag, period=100.0)  # the period covers the whole run
    assert m["lyapunov_max_increase"] == 0.0 and m["lyapunov_max_increase_at"] is None
    assert m["time_left_r_region"] is None and m["time_r_region_final_exit"] is None
    assert m["tracking_error_max_last_period"] == pytest.approx(5.0)
    m = compute_metrics(t, tau, dict(diag, r_active=np.zeros(11)), period=1.0)
    assert m["time_left_r_region"] == 0.0 and m["time_r_region_final_exit"] == 0.0


# --------------------------------------------------------------------------------------------------
# Closed loop on the stand-in
# --------------------------------------------------------------------------------------------------
def test_continuous_lyapunov_and_metrics(reg):
    res = simulate(reg, backend="symbolic", mode="continuous", duration=2.0)
    m = res.metrics
    assert m["success"] and m["mode"] == "continuous" and m["backend"] == "symbolic"
    assert res.t.shape == (2001,) and res.q.shape == (2001, 2) and res.theta_hat.shape == (2001, 2)
    assert m["steps"] > 100
    # exact Lyapunov function of the stand-in: V non-increasing up to the solver tolerance
    assert m["lyapunov_max_increase"] < 1e-7
    assert m["vdot_max"] <= 0.0
    np.testing.assert_allclose(res.x[0], m["x_start"])
    np.testing.assert_allclose(res.x[0], [-0.05, 0.72], atol=1e-6)
    # theta_hat follows the controller's own law exactly: th = c + (th0 - c) exp(-gamma t)
    c = np.array([1.0, -2.0])
    np.testing.assert_allclose(res.theta_hat[-1], c - c * math.exp(-0.5 * 2.0), rtol=1e-7)
    # V(t) - V(0) = integral of Vdot (trapezoid on the 1 kHz grid)
    integral = np.sum(0.5 * (res.Vdot[1:] + res.Vdot[:-1]) * np.diff(res.t))
    assert res.V[-1] - res.V[0] == pytest.approx(integral, rel=1e-5)


def test_sampled_euler_and_zoh(reg):
    res = simulate(reg, backend="symbolic", mode="sampled", duration=1.0)
    m = res.metrics
    assert m["steps"] == 1001 and m["mode"] == "sampled" and m["substeps"] == 4
    c = np.array([1.0, -2.0])
    k = np.arange(1001)[:, None]
    np.testing.assert_allclose(res.theta_hat, c - c * (1 - 0.5e-3) ** k, rtol=1e-12, atol=1e-15)
    # the ZOH loop reproduces tau_k = controller(state_k)
    f = reg.functions["controller"]
    for j in (0, 17, 500, 1000):
        tau, thd = f(res.q[j], res.qd[j], res.t[j], res.theta_hat[j])
        np.testing.assert_allclose(res.tau[j], np.asarray(tau).ravel(), rtol=1e-14, atol=1e-15)
    # the sampled run converges to the continuous one at first order in T (ZOH delay)
    cont = simulate(reg, backend="symbolic", mode="continuous", duration=1.0)
    e1 = np.max(np.abs(res.q - cont.q))
    fine = simulate(reg, backend="symbolic", mode="sampled", duration=1.0, rate_hz=2000.0)
    e2 = np.max(np.abs(fine.q[::2] - cont.q))
    assert e1 < 5e-3 and 1.8 < e1 / e2 < 2.2
    # the backend object path gives the same numbers as the fast symbolic path
    obj = simulate(reg, backend=PyBackend(reg), mode="sampled", duration=0.2)
    np.testing.assert_allclose(obj.q, res.q[:201], rtol=0, atol=1e-13)
    assert obj.backend == "test-object"


def test_sampled_rk4_against_per_interval_solve_ivp(trk):
    """The whole sampled loop with solve_ivp per interval instead of RK4 gives the same run."""
    res = simulate(trk, backend="symbolic", mode="sampled", duration=0.5)
    plant = FastFunction(trk.functions["plant"])
    pi = np.array(trk.pi_true)
    T = 1e-3
    y = np.concatenate([res.q[0], res.qd[0]])
    for k in range(500):
        tau = res.tau[k]  # the controller output is a function of the state: compare states
        sol = solve_ivp(lambda _t, z, tau=tau: np.concatenate([z[2:], plant(z[:2], z[2:], tau, pi)[0]]),
                        (0, T), y, method="DOP853", rtol=1e-12, atol=1e-14)
        y = sol.y[:, -1]
        assert np.max(np.abs(y - np.concatenate([res.q[k + 1], res.qd[k + 1]]))) < 1e-8 + 1e-9 * k


def test_continuous_with_backend_object(trk):
    a = simulate(trk, backend="symbolic", mode="continuous", duration=0.3)
    b = simulate(trk, backend=PyBackend(trk), mode="continuous", duration=0.3)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-12)
    assert a.metrics["steps"] == b.metrics["steps"]


class NaNAfter(PyBackend):
    """Returns NaN torques from t >= t_bad on (a diverging controller)."""

    kind = "nan-after"

    def __init__(self, model, t_bad):
        super().__init__(model)
        self.t_bad = t_bad

    def controller(self, q, qd, t, theta_hat):
        tau, thd = super().controller(q, qd, t, theta_hat)
        return (tau * np.nan if t >= self.t_bad else tau), thd


def test_failures_keep_partial_results(reg):
    res = simulate(reg, backend=NaNAfter(reg, 0.1005), mode="sampled", duration=1.0)
    m = res.metrics
    assert not m["success"] and "non-finite" in m["message"] and "0.101" in m["message"]
    assert res.t[-1] == pytest.approx(0.1) and np.all(np.isfinite(res.tau))
    assert m["steps"] == 102 and m["duration"] == pytest.approx(0.1)
    res = simulate(reg, backend="symbolic", mode="continuous", duration=1.0, max_steps=200)
    m = res.metrics
    assert not m["success"] and "budget of 200" in m["message"]
    assert 0.0 < res.t[-1] < 1.0 and m["steps"] <= 230
    assert np.all(np.isfinite(res.q)) and res.q.shape == (res.t.size, 2)
    json.dumps(m, allow_nan=False)


def test_bad_arguments(reg):
    with pytest.raises(ValueError, match="mode"):
        simulate(reg, mode="fast")
    with pytest.raises(ValueError, match="backend"):
        simulate(reg, backend="fortran")
    with pytest.raises(TypeError):
        simulate(reg, backend=object())
    with pytest.raises(ValueError, match="duration"):
        simulate(reg, duration=0.0)
    with pytest.raises(ValueError, match="method"):
        simulate(reg, mode="continuous", duration=0.1, method="Euler")


def test_spec_defaults(reg):
    res = simulate(reg, duration=0.05)  # the stand-in spec says sampled / symbolic
    assert res.mode == "sampled" and res.backend == "symbolic" and res.t.size == 51
    m = replace(reg, spec=replace(reg.spec, simulation=replace(reg.spec.simulation, duration=0.02,
                                                                 rate_hz=500.0)))
    res = simulate(m)
    assert res.t.size == 11 and res.t[-1] == pytest.approx(0.02)


# --------------------------------------------------------------------------------------------------
# I/O and figure
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tracked(trk):
    return simulate(trk, backend="symbolic", mode="sampled", duration=3.0)


def _assert_same(a: SimulationResult, b: SimulationResult):
    for k in ("t", "q", "qd", "theta_hat", "tau", "theta_hat_dot"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert list(a.diagnostics) == list(b.diagnostics)
    for k in a.diagnostics:
        assert a.diagnostics[k].shape == b.diagnostics[k].shape, k
        np.testing.assert_array_equal(a.diagnostics[k], b.diagnostics[k])
    assert (a.backend, a.mode, a.spec_name) == (b.backend, b.mode, b.spec_name)
    assert json.dumps(a.metrics, sort_keys=True) == json.dumps(b.metrics, sort_keys=True)


def test_npz_round_trip(tracked, tmp_path):
    p = tmp_path / "run.npz"
    tracked.save_npz(str(p))
    _assert_same(tracked, SimulationResult.load_npz(str(p)))


def test_csv_round_trip(tracked, tmp_path):
    p = tmp_path / "run.csv"
    tracked.to_csv(str(p))
    with open(p) as fh:
        assert fh.readline().startswith("# regfb-simulation {")
        header = fh.readline().strip().split(",")
    assert header[:3] == ["t", "q[1]", "q[2]"] and "V" in header and "x_d_nominal[2]" in header
    _assert_same(tracked, SimulationResult.from_csv(str(p)))


def test_metrics_are_json(tracked):
    s = json.dumps(tracked.metrics, allow_nan=False)
    m = json.loads(s)
    for k in ("tracking_error_final", "tracking_error_max_last_period", "time_left_r_region",
              "lyapunov_max_increase", "torque_max_jump", "backend", "mode", "steps", "vdot_max",
              "det_B_min", "duration", "wall_time_s", "x_start", "nominal_error_max_last_period"):
        assert k in m, k


def test_png_written_and_deterministic(tracked, trk, tmp_path):
    from regfb_codegen.tools.plotting import plot_result, region_curves

    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_result(tracked, trk, str(a))
    plot_result(tracked, trk, str(b))
    data = a.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
    assert data == b.read_bytes()
    assert b"Software" not in data and b"matplotlib" not in data
    curves = {lab: pts for lab, pts, _ in region_curves(trk) if lab}
    # the r-region image of q2 = +-pi/15 is the circle of radius |p| at q2 = pi/15
    rad = math.hypot(L1 + L2 * math.cos(math.pi / 15), L2 * math.sin(math.pi / 15))
    np.testing.assert_allclose(np.hypot(*curves["r-region boundaries (image in x)"].T), rad, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(*curves["$f_E=0$"].T), 0.718, rtol=1e-12)


# --------------------------------------------------------------------------------------------------
# The real Sec. 5.1 model
# --------------------------------------------------------------------------------------------------
def _build_51():
    from regfb_codegen import build, load_spec

    return build(load_spec(SPEC_51))


@pytest.fixture(scope="module")
def model51():
    return _build_51()


def test_51_continuous_lyapunov(model51):
    """5 s of the continuous closed loop: V non-increasing up to solver tolerance, (59) <= 0."""
    t0 = time.perf_counter()
    res = simulate(model51, backend="symbolic", mode="continuous", duration=5.0)
    m = res.metrics
    assert m["success"], m["message"]
    assert time.perf_counter() - t0 < 30
    np.testing.assert_allclose(m["x_start"], [-0.05, 0.72], atol=1e-5)
    assert np.all(np.isfinite(res.tau)) and np.all(np.isfinite(res.V))
    assert res.r_active[0] == 1.0  # starts next to the singularity, on r-feedback
    assert m["vdot_max"] <= 1e-9
    assert m["lyapunov_max_increase"] < 1e-6


def test_51_sampled_matches_continuous_and_backends(model51):
    """The first 5 s: sampled (1 kHz ZOH) close to continuous; generated Python and C identical
    to the symbolic controller inside the same loop."""
    cont = simulate(model51, backend="symbolic", mode="continuous", duration=5.0)
    samp = simulate(model51, backend="symbolic", mode="sampled", duration=5.0)
    assert samp.metrics["success"] and samp.metrics["steps"] == 5001
    assert np.max(np.abs(samp.q - cont.q)) < 2e-3  # O(T) effect of the hold: 6e-4 rad seen
    assert samp.metrics["time_left_r_region"] == pytest.approx(cont.metrics["time_left_r_region"],
                                                               abs=2e-3)
    gen = os.path.join(ROOT, "generated", model51.name)
    for kind in ("python", "c"):
        other = simulate(model51, backend=kind, mode="sampled", duration=1.0, generated_dir=gen)
        assert other.backend == kind
        np.testing.assert_allclose(other.tau, samp.tau[:1001], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(other.q, samp.q[:1001], rtol=1e-12, atol=1e-14)
