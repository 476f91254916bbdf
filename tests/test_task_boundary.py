"""The smooth task boundary (docs/theory.md, "Smooth task boundary"), a deviation from Eq. (27).

Eq. (27) selects the boundary of the side of ``x_dk`` the point is on, so the Hessian of ``P_T``
(39) jumps across the planes ``x_k = x_dk`` and with it ``qdd_r`` and ``Y theta_hat`` of (54).
``regions.desired.task.boundary: smooth`` blends the two sides' boundary distances with a C^2
switch of ``x_k - x_dk`` over a declared width. Checked here: equal to the paper's potential
beyond the width, a continuous Hessian across the plane, the ratio of (50)-(51) that the
Lyapunov argument (58)-(59) needs, a single minimum at ``x_d`` for any side ratio, and the torque
jump of the 5.1 spec across the plane.
"""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.spec.types import TaskRegion
from regfb_codegen.symbolic.potentials import task_potential
from regfb_codegen.symbolic.regions import task_function, task_speed_ratio

SPEC = Path(__file__).resolve().parents[1] / "specs" / "paper_5_1_singularity.yaml"
N = 4
#: the 5.1 task region (specs/paper_5_1_singularity.yaml)
LOWER, UPPER, K_T = (-0.51, -0.51), (0.51, 0.51), 18.0
WIDTH = 0.02


def _task(boundary: str, lower=LOWER, upper=UPPER, width=WIDTH) -> TaskRegion:
    return TaskRegion(lower=lower, upper=upper, k_T=K_T, boundary=boundary,
                      width=width if boundary == "smooth" else 0.0)


def _functions(task: TaskRegion) -> tuple[ca.Function, ca.Function, ca.Function]:
    x, xd = ca.SX.sym("x", 2), ca.SX.sym("xd", 2)
    p = task_potential(x, xd, task, N)
    grad = ca.gradient(p, x)
    return (ca.Function("P", [x, xd], [p]), ca.Function("g", [x, xd], [grad]),
            ca.Function("f", [x, xd], [task_function(x, xd, task)]))


def _fd_hessian(grad: ca.Function, x: np.ndarray, xd: np.ndarray, h: float,
                side: int) -> np.ndarray:
    """One-sided finite differences of the gradient (``side`` -1 / +1 along every axis)."""
    g0 = np.asarray(grad(x, xd), float).ravel()
    cols = []
    for k in range(2):
        d = np.zeros(2)
        d[k] = side * h
        cols.append((np.asarray(grad(x + d, xd), float).ravel() - g0) / (side * h))
    return np.column_stack(cols)


def test_smooth_potential_equals_per_side_beyond_the_width() -> None:
    P_ps, _, f_ps = _functions(_task("per_side"))
    P_sm, _, f_sm = _functions(_task("smooth"))
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(400):
        xd = np.array([-0.35, 0.13]) + rng.uniform(-0.1, 0.1, 2)
        e = rng.uniform(-0.6, 0.6, 2)
        if np.any(np.abs(e) < WIDTH):
            continue
        x = xd + e
        a, b = float(P_ps(x, xd)), float(P_sm(x, xd))
        assert abs(a - b) <= 1e-12, (x, xd, a, b)
        assert abs(float(f_ps(x, xd)) - float(f_sm(x, xd))) <= 1e-12
        checked += 1
    assert checked > 200
    # inside the width they differ (else the blend would be a no-op): the two sides' distances
    # at x_d = (-0.35, 0.13) are 0.16 and 0.86 m
    xd = np.array([-0.35, 0.13])
    x = xd + np.array([0.3 * WIDTH, 0.05])
    assert abs(float(P_ps(x, xd)) - float(P_sm(x, xd))) > 1e-6


def test_hessian_continuous_across_the_plane() -> None:
    xd = np.array([-0.35, 0.13])
    h = 1e-7
    for axis in range(2):
        x = xd.copy()
        x[1 - axis] += 0.04  # on the plane x_axis = x_d,axis, inside the region (f_T < 0)
        jumps = {}
        for boundary in ("per_side", "smooth"):
            _, grad, _ = _functions(_task(boundary))
            lo = _fd_hessian(grad, x, xd, h, -1)
            hi = _fd_hessian(grad, x, xd, h, +1)
            jumps[boundary] = np.abs(hi - lo).max() / np.abs(hi).max()
        # the paper's switch: d^2 P_T/dx_k^2 ~ 1/b_k^2 changes by (0.86/0.16)^2 ~ 29x across it
        assert jumps["per_side"] > 0.5, jumps
        assert jumps["smooth"] < 1e-4, jumps


def test_speed_ratio_is_the_one_the_lyapunov_argument_needs() -> None:
    """(50)-(51): ratio_k = -(dT_k/dx_dk)/(dT_k/dx_k), so that dP_T/dt along x_d(t) is
    -(dP_T/dx) xd_a in V-dot (Appendix B); checked against automatic differentiation."""
    for boundary in ("per_side", "smooth"):
        task = _task(boundary, lower=(-0.41, -0.51), upper=(0.51, 0.2))
        x, xd = ca.SX.sym("x", 2), ca.SX.sym("xd", 2)
        f = task_function(x, xd, task)
        dfx, dfxd = ca.jacobian(f, x), ca.jacobian(f, xd)
        fn = ca.Function("r", [x, xd], [task_speed_ratio(x, xd, task), dfx, dfxd])
        rng = np.random.default_rng(11)
        for _ in range(200):
            xdv = np.array([-0.35, 0.13]) + rng.uniform(-0.05, 0.05, 2)
            e = rng.uniform(-2, 2, 2) * WIDTH * rng.choice([0.05, 1, 10])
            ratio, gx, gxd = (np.asarray(v, float).ravel() for v in fn(xdv + e, xdv))
            ok = np.abs(gx) > 1e-9
            want = -gxd[ok] / gx[ok]
            assert np.allclose(ratio[ok], want, rtol=1e-9, atol=1e-12), (boundary, e)
            assert np.all(ratio <= 1 + 1e-15)


@pytest.mark.parametrize("lo_dist,up_dist", [(0.9, 0.06), (0.06, 0.9), (0.5, 0.5), (2.0, 0.01)])
def test_single_minimum_at_x_d_for_any_side_ratio(lo_dist: float, up_dist: float) -> None:
    """Each term of the smooth f_T grows strictly with |x_k - x_dk| (its slope has the sign of
    x_k - x_dk), whatever the ratio of the sides: x_d stays the only stationary point of P_T
    inside the region (Remark 5)."""
    xd = np.array([0.0, 0.0])
    task = _task("smooth", lower=(-lo_dist, -1.0), upper=(up_dist, 1.0), width=0.05)
    _, _, f = _functions(task)
    x, xdv = ca.SX.sym("x", 2), ca.SX.sym("xd", 2)
    df = ca.Function("df", [x, xdv], [ca.gradient(task_function(x, xdv, task), x)])
    for e in np.concatenate([np.linspace(-0.2, -1e-6, 4001), np.linspace(1e-6, 0.2, 4001)]):
        g = float(np.asarray(df(xd + np.array([e, 0.0]), xd))[0, 0])
        assert g * e > 0, (e, g)
    assert float(f(xd, xd)) == -1.0


def _smooth_spec(tmp_path: Path, width: float) -> Path:
    text = SPEC.read_text()
    text, n = re.subn(r"^(      k_T: .*)$", rf"\1\n      boundary: smooth\n      width: {width!r}",
                      text, count=1, flags=re.M)
    assert n == 1
    path = tmp_path / "p51_smooth.yaml"
    path.write_text(text)
    return path


def _tip_at(model, target: np.ndarray, q: np.ndarray) -> np.ndarray:
    kin = model.functions["kinematics"]
    for _ in range(60):
        x, J = (np.asarray(v, float) for v in kin(q)[:2])
        q = q + np.linalg.solve(J, target - x.ravel())
    return (q + np.pi) % (2 * np.pi) - np.pi


def _torques_across_plane(model, t: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """tau at the tip x_d(t) -/+ eps along x_1 (same t, qd, theta_hat)."""
    des, ctrl, kin = (model.functions[k] for k in ("desired", "controller", "kinematics"))
    q = np.array(model.spec.simulation.q0, float)
    qd = np.array([0.4, 0.4])
    out = []
    for sgn in (-1, 1):
        for _ in range(30):  # x_d depends on x through the weight (A.1): a fixed point
            x = np.asarray(kin(q)[0], float).ravel()
            xd = np.asarray(des(x, t)[0], float).ravel()
            q = _tip_at(model, xd + np.array([sgn * eps, 0.0]), q)
        out.append(np.asarray(ctrl(q, qd, t, np.array(model.theta_hat0))[0], float).ravel())
    return out[0], out[1]


def test_torque_jump_across_the_plane_shrinks(tmp_path: Path) -> None:
    """The 5.1 spec at t = 9 s, qd = 0.4 rad/s, nominal theta_hat: tau jumps by ~8 N m across
    x_1 = x_d1 (Eq. 27's switch); with the smooth boundary the change over the same 2e-6 m is
    ~2e-5 N m (measured 4e5x smaller); asserted: 1e4x."""
    eps = 1e-6
    lo, hi = _torques_across_plane(build(load_spec(SPEC)), 9.0, eps)
    jump_ps = np.abs(hi - lo).max()
    assert jump_ps > 5.0, (lo, hi)
    lo_s, hi_s = _torques_across_plane(build(load_spec(_smooth_spec(tmp_path, 0.0102))), 9.0, eps)
    jump_sm = np.abs(hi_s - lo_s).max()
    assert jump_sm < jump_ps * 1e-4, (jump_ps, jump_sm)
    # and the smooth torque at the plane lies between the two sides' torques
    assert np.all(np.minimum(lo, hi) - 1e-3 <= lo_s) and np.all(lo_s <= np.maximum(lo, hi) + 1e-3)


def test_default_is_per_side() -> None:
    spec = load_spec(SPEC)
    assert spec.features[0].task.boundary == "per_side"
    assert spec.features[0].task.width == 0.0
