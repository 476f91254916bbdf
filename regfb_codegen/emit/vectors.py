"""Golden test vectors: inputs and outputs of the symbolic model, written as C arrays.

The vectors are computed from the CasADi functions (the reference) at

- random states across the workspace (:func:`regfb_codegen.testing.sample_inputs`),
- the exact singular configurations (:func:`regfb_codegen.testing.singular_configurations`),
- region-boundary states: joint angles on the boundary of every joint region (Eqs. 7-8), tip
  positions on every x-region, reference-region and weight-region boundary (planar 2-link arms,
  by inverse kinematics), and the tip exactly on x_d (where the task boundary switches, Eq. 27),
- region states for any robot and task variable (:func:`region_configurations`): each feature
  point inside, on and across the bands of its x-regions, by damped Gauss-Newton inverse
  kinematics (a small field of view such as a microscope's is otherwise never sampled),

Every number that places a state (inverse kinematics, the smooth path of the step sequence)
is computed with :mod:`regfb_codegen.core.reproducible`, never with BLAS/LAPACK or NumPy's SIMD
transcendental loops, so the vectors are byte-identical on every CPU and BLAS kernel.

States where ``|det(I - J_x^+ A J_x)| < 0.05`` are left out: Eq. (53) is near-singular there
(q̇_r unbounded, see the README), so the values say nothing about the generated code. Plus a
firmware step sequence (``init`` then ``step`` at the control rate, with and without measured
task variables, see :func:`step_sequence`) computed in Python with the same update of theta_hat
as the generated ``step``, and the firmware's time after 2^24 and 2^31 steps computed exactly
(:func:`long_run_times`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from regfb_codegen.core import reproducible as crm
from regfb_codegen.core.reference import evaluate, reference
from regfb_codegen.core.reproducible import elementwise, matmul, matvec, norm, solve
from regfb_codegen.model.model import Model
from regfb_codegen.model.sampling import sample_inputs, singular_configurations
from regfb_codegen.spec.types import JointRegion
from regfb_codegen.symbolic.regions import unit_superellipse_points

__all__ = ["VectorSet", "boundary_configurations", "region_configurations", "golden_vectors",
           "step_sequence", "long_run_times", "overflow_expected", "OVERFLOW_QD", "c_array", "c_int_array", "STEP_PATTERN"]


@dataclass(frozen=True)
class VectorSet:
    """Inputs and reference outputs of one function: arrays (count, size) by argument name."""

    function: str
    inputs: tuple[tuple[str, np.ndarray], ...]
    outputs: tuple[tuple[str, np.ndarray], ...]
    #: 1 for states on a discontinuity of the law (tip exactly on x_d, where the task boundary of
    #: Eq. 27 switches and the Hessian of P_T jumps; continuous there with
    #: ``regions.desired.task.boundary: smooth``, docs/theory.md): compared in the double build only.
    exact_only: tuple[int, ...] = ()

    @property
    def count(self) -> int:
        return int(self.inputs[0][1].shape[0])


def _ik_planar2(l1: float, l2: float, radius: float, q1: float, elbow: float) -> np.ndarray | None:
    c2 = (radius * radius - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        return None
    return np.array([q1, elbow * crm.acos(c2)])


def boundary_configurations(model: Model, per_boundary: int = 4, seed: int = 2) -> np.ndarray:
    """Joint configurations on region boundaries (see the module docstring)."""
    rng = np.random.default_rng(seed)
    spec = model.spec
    n = model.n
    out: list[np.ndarray] = []
    for reg in spec.reaching:
        if isinstance(reg, JointRegion) and spec.r.kind == "joint":
            for edge in (reg.center - reg.half_width, reg.center + reg.half_width):
                for _ in range(per_boundary):
                    q = rng.uniform(-np.pi, np.pi, n)
                    q[reg.joint - 1] = edge
                    out.append(q)
    if (n == 2 and spec.robot.kind == "planar" and spec.x.kind == "cartesian"
            and spec.x.tool == (0.0, 0.0)):
        l1, l2 = (lk.length for lk in spec.robot.planar_links)
        radii: list[float] = []
        for ft in spec.features:
            e = ft.external
            if len(set(e.semi_axes)) == 1 and tuple(e.center) == (0.0, 0.0):
                a, c = e.semi_axes[0], e.weight.semi_axes[0]
                radii += [a, e.kappa * a, c, e.weight.kappa * c]
            for i in ft.internal:
                if len(set(i.semi_axes)) == 1 and tuple(i.center) == (0.0, 0.0):
                    b, d = i.semi_axes[0], i.weight.semi_axes[0]
                    radii += [b, i.kappa * b, d, i.weight.kappa * d]
        for radius in radii:
            for _ in range(per_boundary):
                q_ik = _ik_planar2(l1, l2, radius, rng.uniform(-np.pi, np.pi),
                                   rng.choice([-1.0, 1.0]))
                if q_ik is not None:
                    out.append(q_ik)
    return np.array(out).reshape(-1, n)


def _ik(model: Model, rows: slice, target: np.ndarray, rng: np.random.Generator,
        tries: int = 6, iters: int = 60) -> np.ndarray | None:
    """A configuration with ``x(q)[rows] = target`` by damped Gauss-Newton on the model's
    kinematics from random starts (``None`` if none converges to 1e-10 relative)."""
    kin = model.functions["kinematics"]
    n = model.n
    scale = 1.0 + float(np.abs(target).max())
    for _ in range(tries):
        q = rng.uniform(-np.pi, np.pi, n)
        lam = 1e-3
        for _ in range(iters):
            x, J = evaluate(kin, q)[:2]
            e = x.ravel()[rows] - target
            if np.abs(e).max() < 1e-10 * scale:
                return q
            Jb = J[rows, :]
            dq = solve(matmul(Jb.T, Jb) + lam * np.eye(n), -matvec(Jb.T, e))
            q = q + dq
        x = evaluate(kin, q)[0].ravel()
        if np.all(np.isfinite(x)) and np.abs(x[rows] - target).max() < 1e-10 * scale:
            return q
    return None


def region_configurations(model: Model, per_level: int = 3, seed: int = 3) -> np.ndarray:
    """Configurations that put each feature point inside and on the bands of its x-regions,
    found by inverse kinematics (any robot and task variable): inside the reference region, on
    its boundary (Eq. 34/37), across the weight band (A.2/A.3) and on the region's boundary
    (Eq. 22/23). Random states rarely land in a small field of view (a microscope)."""
    rng = np.random.default_rng(seed)
    blocks = np.cumsum([0] + [len(ft.external.center) for ft in model.spec.features])
    out: list[np.ndarray] = []
    for i, ft in enumerate(model.spec.features):
        rows = slice(int(blocks[i]), int(blocks[i + 1]))
        e = ft.external
        a, c = np.asarray(e.semi_axes), np.asarray(e.weight.semi_axes)
        wk = e.weight.kappa
        levels = [(e.center, a, 0.3 * e.kappa), (e.center, a, e.kappa), (e.center, a, 1.0),
                  (e.center, c, wk), (e.center, c, 0.5 * (1 + wk)), (e.center, c, 1.0)]
        for reg in ft.internal:
            b, d = np.asarray(reg.semi_axes), np.asarray(reg.weight.semi_axes)
            levels += [(reg.center, b, 1.0), (reg.center, b, reg.kappa),
                       (reg.center, d, reg.weight.kappa), (reg.center, d, 1.0)]
        for center, axes, rho in levels:
            for _ in range(per_level):
                u = unit_superellipse_points(rng, 1, len(center), e.order)[0]
                target = np.asarray(center) + rho * axes * u
                q = _ik(model, rows, target, rng)
                if q is not None:
                    out.append(q)
    return np.array(out).reshape(-1, model.n)


def _on_desired(model: Model, count: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
    """States with the tip on the nominal desired point x_dn(t) (planar 2-link arms)."""
    spec = model.spec
    if (model.n != 2 or spec.robot.kind != "planar" or spec.x.kind != "cartesian"
            or spec.x.tool != (0.0, 0.0)):
        return _on_desired_ik(model, count)
    l1, l2 = (lk.length for lk in spec.robot.planar_links)
    period = spec.features[0].trajectory.period
    des = model.functions["desired"]
    qs, ts = [], []
    for k in range(count):
        t = period * k / count
        target = evaluate(des, [0.0, 0.0], t)[1].ravel()  # x_d_nominal does not depend on x
        q = _ik_planar2(l1, l2, crm.hypot(*(float(v) for v in target)), 0.0, 1.0)
        if q is None:
            continue
        # rotate q1 so that the tip is at the target's angle
        tip_angle = crm.atan2(l2 * crm.sin(q[1]), l1 + l2 * crm.cos(q[1]))
        q[0] = crm.atan2(target[1], target[0]) - tip_angle
        qs.append(q)
        ts.append(t)
    return (np.array(qs), np.array(ts)) if qs else None


def _on_desired_ik(model: Model, count: int) -> tuple[np.ndarray, np.ndarray] | None:
    """States with every feature point on its nominal desired point, by inverse kinematics."""
    rng = np.random.default_rng(4)
    period = model.spec.features[0].trajectory.period
    des = model.functions["desired"]
    qs, ts = [], []
    for k in range(count):
        t = period * k / count
        target = evaluate(des, np.zeros(model.nx), t)[1].ravel()
        q = _ik(model, slice(0, model.nx), target, rng)
        if q is not None:
            qs.append(q)
            ts.append(t)
    return (np.array(qs), np.array(ts)) if qs else None


def _det_b(model: Model, q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """|det(I - J_x^+ A J_x)| of Eq. (53) at the states (q, t)."""
    count = q.shape[0]
    diag = model.functions["diagnostics"]
    ins = {"q": q.T, "qd": np.zeros((model.n, count)), "t": t.reshape(1, -1),
           "theta_hat": np.tile(np.array(model.theta_hat0).reshape(-1, 1), count),
           "theta": np.tile(np.array(model.theta_true).reshape(-1, 1), count)}
    out = reference(diag)(*[ins[n].T for n in diag.name_in()])
    return np.abs(out[diag.name_out().index("det_B")].ravel())


def _outputs(model: Model, function: str, inputs: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Outputs (count, rows * cols, column-major) of a model function by the reference
    evaluator (:mod:`regfb_codegen.core.reference`: the same bits on every machine)."""
    return reference(model.functions[function])(*inputs)


def golden_vectors(model: Model, functions: Sequence[str], random_count: int = 200,
                   seed: int = 11) -> list[VectorSet]:
    """Vectors for each function: random, singular and region-boundary states."""
    sets = []
    special = np.vstack([singular_configurations(model, per_config=4),
                         boundary_configurations(model), region_configurations(model)])
    for name in functions:
        f = model.functions[name]
        rnd = sample_inputs(model, name, random_count, seed)
        if "q" in f.name_in():
            spc = sample_inputs(model, name, special.shape[0], seed + 1, q=special)
            ins = [np.vstack([a, b]) for a, b in zip(rnd, spc, strict=True)]
        else:
            ins = rnd
        on_xd = _on_desired(model) if {"q", "t"} <= set(f.name_in()) else None
        flags = [0] * ins[0].shape[0]
        if on_xd is not None:  # the tip on x_d: the switch of the task boundary, Eq. (27)
            qs, ts = on_xd
            extra = sample_inputs(model, name, qs.shape[0], seed + 2, q=qs)
            extra[f.name_in().index("t")] = ts.reshape(-1, 1)
            ins = [np.vstack([a, b]) for a, b in zip(ins, extra, strict=True)]
            flags += [1] * qs.shape[0]
        outs = _outputs(model, name, ins)
        keep = np.all([np.all(np.isfinite(o), axis=1) for o in outs], axis=0)
        if {"q", "t"} <= set(f.name_in()):
            keep &= _det_b(model, ins[f.name_in().index("q")], ins[f.name_in().index("t")]) >= 0.05
        sets.append(VectorSet(
            function=name,
            inputs=tuple(zip(f.name_in(), [a[keep] for a in ins], strict=True)),
            outputs=tuple(zip(f.name_out(), [o[keep] for o in outs], strict=True)),
            exact_only=tuple(int(v) for v, k in zip(flags, keep, strict=True) if k),
        ))
    return sets


def _reach(model: Model, target: np.ndarray, q_start: np.ndarray, iterations: int = 400) -> np.ndarray:
    """Joint angles with x(q) = target, by damped least squares from ``q_start`` (steps of at
    most 0.1 rad, so the solution is the one reached continuously from the start)."""
    kin = model.functions["kinematics"]
    q = np.array(q_start, dtype=float)
    for _ in range(iterations):
        x, jx = evaluate(kin, q)[:2]
        e = target - x.ravel()
        if norm(e) < 1e-10:
            break
        dq = matvec(jx.T, solve(matmul(jx, jx.T) + 1e-4 * np.eye(model.nx), e))
        q = q + dq * min(1.0, 0.1 / max(float(np.abs(dq).max()), 1e-300))
    return q


#: The measurement of step k of the firmware sequence, by k % 5 (see :func:`step_sequence`).
STEP_PATTERN = ("prediction", "visible", "visible", "alternating", "invisible")


def step_sequence(model: Model, steps: int, rate_hz: float, integrator: str,
                  seed: int = 5) -> dict[str, np.ndarray]:
    """A firmware step sequence: inputs per step and the expected tau and theta_hat.

    The joint angles move from ``simulation.q0`` to a configuration with x on the nominal
    desired point x_c + x_v(0) (smoothstep, plus a small wiggle and noise), so the sequence
    crosses the regimes of the law: r-feedback, x-feedback outside the weight region, the weight
    band and w = 1 (on the 5.1 and 6-DOF specs). Step k passes, by ``k % 5``
    (:data:`STEP_PATTERN`): no measurement (``measured = 0``: the model's prediction; the
    ``x_meas`` / ``r_meas`` entries then hold decoys 0.1 * scale off and ``visible`` the invalid
    flag 2, which the step must not read); x (and r) measured with white noise of 1e-4 of the scale (the largest |x_k|, |r_k|
    along the path), every feature point visible (twice); the same with feature point i not
    visible when ``(k // 5 + i)`` is odd; the same with no point visible. An invisible point's
    ``x_meas`` entries hold decoys 0.3 * scale off.

    ``theta_hat`` starts at theta(0); at step k the controller (``controller`` or
    ``controller_measured`` of the symbolic model, at the spec's gains) is evaluated at
    ``t_k = k T`` and theta_hat is advanced by explicit Euler, ``th += T dth_k``, or the
    trapezoidal rule, ``th += T/2 (dth_k + dth_{k-1})`` (Euler at the first step). With
    ``robot.torque_limits`` the expected torque is the law's clipped to ``[-limit, limit]``
    per joint and ``saturated`` flags the clipped joints (theta_hat is not affected: the
    adaptation law (55) does not depend on tau).

    Returns
    -------
    dict of str to numpy.ndarray
        ``q``, ``qd`` (steps, n); ``measured`` (steps, 1) and ``visible`` (steps, m) as 0/1;
        ``x_meas`` (steps, nx); ``r_meas`` (steps, nr) when ``controller_measured`` takes it;
        the expected ``tau`` (steps, n), ``saturated`` (steps, n) as 0/1 and ``theta_hat``
        (steps, p) after the step.
    """
    rng = np.random.default_rng(seed)
    T = 1.0 / rate_hz
    fns = model.functions
    ctl, meas = fns["controller"], fns["controller_measured"]
    with_r = "r_meas" in meas.name_in()
    n, m = model.n, model.m
    dims = model.nx // m
    q0 = np.array(model.spec.simulation.q0, dtype=float)
    goal = _reach(model, evaluate(fns["desired"], np.zeros(model.nx), 0.0)[1].ravel(), q0)
    u = np.linspace(0.0, 1.0, steps)
    path = q0 + np.outer(u * u * (3 - 2 * u), goal - q0)
    x_all, _, r_all, _ = reference(fns["kinematics"])(path)
    x_scale = np.maximum(np.abs(x_all).max(axis=0), 1e-9)
    r_scale = np.maximum(np.abs(r_all).max(axis=0), 1e-9)
    limits = model.spec.robot.torque_limits
    out: dict[str, list[np.ndarray]] = {k: [] for k in (
        "q", "qd", "measured", "visible", "x_meas", "r_meas", "tau", "saturated", "theta_hat")}
    th = np.array(model.theta_hat0, dtype=float)
    prev = None
    for k in range(steps):
        qk = (path[k] + 0.02 * elementwise(crm.sin, 0.3 * k + np.arange(n))
              + 1e-3 * rng.standard_normal(n))
        qdk = 0.2 * elementwise(crm.cos, 0.2 * k + np.arange(n))
        x, _, r, _ = (v.ravel() for v in evaluate(fns["kinematics"], qk))
        kind = STEP_PATTERN[k % len(STEP_PATTERN)]
        if kind == "prediction":
            vis = np.full(m, 2.0)  # not a valid flag: the step must not read it
        elif kind == "visible":
            vis = np.ones(m)
        elif kind == "alternating":
            vis = np.array([float((k // 5 + i) % 2 == 0) for i in range(m)])
        else:
            vis = np.zeros(m)
        x_meas = x + 1e-4 * x_scale * rng.standard_normal(model.nx)
        r_meas = r + 1e-4 * r_scale * rng.standard_normal(model.nr)
        hidden = np.repeat(vis == 0.0, dims)
        x_meas[hidden] = x[hidden] + 0.3 * x_scale[hidden]
        if kind == "prediction":
            x_meas, r_meas = x + 0.1 * x_scale, r + 0.1 * r_scale
            tau, dth = (v.ravel() for v in evaluate(ctl, qk, qdk, k * T, th))
        else:
            args = [qk, qdk, k * T, th, x_meas, vis] + ([r_meas] if with_r else [])
            tau, dth = (v.ravel() for v in evaluate(meas, *args))
        if integrator == "trapezoidal" and prev is not None:
            th = th + 0.5 * T * (dth + prev)
        else:
            th = th + T * dth
        prev = dth
        saturated = np.zeros(n)
        if limits is not None:
            lim = np.asarray(limits, dtype=float)
            saturated = (np.abs(tau) > lim).astype(float)
            tau = np.clip(tau, -lim, lim)
        for key, val in (("q", qk), ("qd", qdk), ("measured", [float(kind != "prediction")]),
                         ("visible", vis), ("x_meas", x_meas), ("r_meas", r_meas), ("tau", tau),
                         ("saturated", saturated), ("theta_hat", th.copy())):
            out[key].append(np.asarray(val, dtype=float))
    result = {k: np.array(v) for k, v in out.items()}
    if not with_r:
        del result["r_meas"]
    return result


def long_run_times(model: Model, steps: Sequence[int], rate_hz: float) -> dict[str, np.ndarray]:
    """Reference times of the firmware after ``steps`` control periods, and the torques there.

    The firmware evaluates the law at ``k T`` modulo the trajectory period P (point 0's
    ``trajectory.period``). Here that is computed exactly, in rational arithmetic, for the
    period of the double build (``T = 1 / rate_hz`` as a double) and of the float build (that T
    rounded to float), then rounded to double; the torque is the symbolic controller's at that
    time (by the reference evaluator, :mod:`regfb_codegen.core.reference`), at ``simulation.q0`` + 0.1 rad, ``qd = 0.2`` rad/s and theta(0) (its value in
    double precision), clipped to ``robot.torque_limits`` when the spec has them.

    Returns
    -------
    dict of str to numpy.ndarray
        ``steps`` (count,) as float (exact below 2^53); ``t_double``, ``t_float`` (count,);
        ``tau_double``, ``tau_float`` (count, n); ``q``, ``qd`` (n,).
    """
    from fractions import Fraction

    period = Fraction(float(model.spec.features[0].trajectory.period))
    T_double = Fraction(1.0 / float(rate_hz))
    T_float = Fraction(float(np.float32(1.0 / float(rate_hz))))
    q = np.asarray(model.spec.simulation.q0, dtype=float) + 0.1
    qd = np.full(model.n, 0.2)
    ctl = model.functions["controller"]
    out: dict[str, np.ndarray] = {"steps": np.array([float(k) for k in steps]), "q": q, "qd": qd}
    for name, T in (("double", T_double), ("float", T_float)):
        t = np.array([float((int(k) * T) % period) for k in steps])
        out[f"t_{name}"] = t
        tau = np.array([evaluate(ctl, q, qd, tk, model.theta_hat0)[0].ravel() for tk in t])
        if model.spec.robot.torque_limits is not None:  # the firmware clamps (robot.torque_limits)
            lim = np.asarray(model.spec.robot.torque_limits, dtype=float)
            tau = np.clip(tau, -lim, lim)
        out[f"tau_{name}"] = tau
    return out


#: Joint velocity [rad/s] of the firmware's non-finite-result case, per build: its square
#: (the adaptation law's Y^T s) overflows the type.
OVERFLOW_QD = {"double": 1e300, "float": 1e30}


def overflow_expected(model: Model, q: np.ndarray) -> dict[str, bool]:
    """Whether the law overflows at ``q`` and ``qd = OVERFLOW_QD[build]`` in every joint.

    Parameters
    ----------
    model : Model
        The built model (its symbolic ``controller`` in double precision is the reference).
    q : numpy.ndarray
        Joint angles [rad], n values; theta_hat = theta(0), t = 0.

    Returns
    -------
    dict of str to bool
        ``"double"``: tau or dtheta_hat/dt is not finite at ``OVERFLOW_QD["double"]``;
        ``"float"``: one of them is not finite or larger than the largest float at
        ``OVERFLOW_QD["float"]``.
    """
    ctl = model.functions["controller"]
    result = {}
    for build, qd in OVERFLOW_QD.items():
        vals = np.concatenate([v.ravel() for v in
                               evaluate(ctl, q, np.full(model.n, qd), 0.0, model.theta_hat0)])
        big = float(np.finfo(np.float32).max) if build == "float" else math.inf
        result[build] = bool(np.any(~np.isfinite(vals)) or np.any(np.abs(vals) > big))
    return result


def c_int_array(name: str, values: np.ndarray) -> str:
    """``static const int32_t name[count][size] = {...};`` of integer-valued entries."""
    values = np.atleast_2d(np.asarray(values))
    rows = ["  {" + ", ".join(str(int(v)) for v in row) + "}" for row in values]
    return (f"static const int32_t {name}[{values.shape[0]}][{values.shape[1]}] = {{\n"
            + ",\n".join(rows) + "\n};\n")


def c_array(name: str, values: np.ndarray) -> str:
    """``static const double name[count][size] = {...};`` with round-trip literals."""
    values = np.atleast_2d(np.asarray(values, dtype=float))
    rows = []
    for row in values:
        rows.append("  {" + ", ".join(repr(float(v)) for v in row) + "}")
    return (f"static const double {name}[{values.shape[0]}][{values.shape[1]}] = {{\n"
            + ",\n".join(rows) + "\n};\n")
