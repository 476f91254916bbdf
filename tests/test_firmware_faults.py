"""Firmware that reports faults, keeps its time resolution and applies actuator limits.

``<prefix>_step`` refuses a non-finite input (NaN, +-Inf in q, qd, a visible point's x_meas,
r_meas) with ``E_INPUT`` and a non-finite result with ``E_OUTPUT``: the state (theta_hat, time,
counter) stays unchanged bit for bit and the output is the documented safe one (zero torque).
``<prefix>_init`` rejects a non-finite theta_hat(0), periods outside [1e-6, 1] s (and runtime
gains that are not finite and > 0), leaving a state that step refuses. The firmware's time is
k T modulo the trajectory period, kept in integers, and is checked here after 2^24, 2^31 and
2^40 steps against k T mod P computed exactly in rational arithmetic. ``robot.torque_limits``
clamps the torque (``outputs.saturated``) in the firmware and in the simulated plant, every
backend and mode.

On the host the C library of every committed spec and of the two test specs in
``tests/fw_specs/`` is driven through ctypes (the double build); the generated test runner
(``make test``, ``test-float``, ``test-fenv``, ``test-fast-math``, ``test-cortex-m4`` on QEMU's
mps2-an386) runs the same cases in C, on a fresh 5.1 folder and on the torque-limit spec.
Independent references: the symbolic model (CasADi) for torques, whether a state overflows and
what a clipped torque is; Python's ``fractions`` for the time; the documented status codes.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import re
import subprocess
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from regfb_codegen import build, generate, load_backend, load_spec
from regfb_codegen.errors import SpecError
from regfb_codegen.run.simulation import rk4_plant_step, simulate
from regfb_codegen.testing import sample_inputs

ROOT = Path(__file__).resolve().parents[1]
SPECS = {p.stem: p for p in [*sorted((ROOT / "specs").glob("*.yaml")),
                             ROOT / "tests" / "fw_specs" / "planar4_two_points.yaml",
                             ROOT / "tests" / "fw_specs" / "planar2_torque_limits.yaml"]}
LIMITS_SPEC = SPECS["planar2_torque_limits"]

# the documented status codes (<prefix>_fw.h, README "Safety and limits")
OK, E_NULL, E_FLAG, E_INPUT, E_OUTPUT, E_STATE, E_PERIOD, E_THETA, E_GAINS = (
    0, -1, -2, -3, -4, -5, -6, -7, -8)
BAD = (math.nan, math.inf, -math.inf)


def _import(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module", params=sorted(SPECS))
def fw(request):
    """The c backend's library of one spec (built from fresh sources, cached), its binding and
    the hooks set_steps / time."""
    model = build(load_spec(str(SPECS[request.param])))
    backend = load_backend(model, "c")
    folder = Path(backend.location).parent
    prefix = model.spec.codegen.prefix
    module = _import(folder / f"{prefix}_ctypes.py", f"fwf_{prefix}_ctypes")
    lib = module.load(folder)
    dll = ctypes.CDLL(str(lib.path))
    init, step = dll[f"{prefix}_init"], dll[f"{prefix}_step"]
    set_steps, get_time = dll[f"{prefix}_set_steps"], dll[f"{prefix}_time"]
    init.argtypes = [ctypes.POINTER(module.State), ctypes.POINTER(module.Params)]
    step.argtypes = [ctypes.POINTER(module.State), ctypes.POINTER(module.Inputs),
                     ctypes.POINTER(module.Outputs)]
    set_steps.argtypes = [ctypes.POINTER(module.State), ctypes.c_uint64]
    get_time.argtypes = [ctypes.POINTER(module.State), ctypes.POINTER(ctypes.c_double)]
    init.restype = step.restype = set_steps.restype = get_time.restype = ctypes.c_int32
    q = np.asarray(model.spec.simulation.q0, dtype=float) + 0.1
    x, _, r, _ = (np.array(v).ravel() for v in model.functions["kinematics"](q))
    return SimpleNamespace(
        name=request.param, model=model, module=module, lib=lib, prefix=prefix, folder=folder,
        init=init, step=step, set_steps=set_steps, get_time=get_time, q=q, qd=np.full(model.n, 0.2), x=x, r=r,
        with_r="r_meas" in model.functions["controller_measured"].name_in(),
        runtime=model.spec.codegen.gains == "runtime", T=float(module.PERIOD),
        P=float(model.spec.features[0].trajectory.period),
        limits=model.spec.robot.torque_limits)


def _bytes(obj) -> bytes:
    return ctypes.string_at(ctypes.addressof(obj), ctypes.sizeof(obj))


def _copy(obj):
    new = type(obj)()
    ctypes.memmove(ctypes.addressof(new), ctypes.addressof(obj), ctypes.sizeof(obj))
    return new


def _inputs(fw, measured: int, q=None, qd=None):
    inp = fw.module.Inputs()
    inp.q[:] = list(fw.q if q is None else q)
    inp.qd[:] = list(fw.qd if qd is None else qd)
    inp.measured = measured
    inp.visible[:] = [1] * fw.model.m
    inp.x_meas[:] = list(fw.x)
    if fw.with_r:
        inp.r_meas[:] = list(fw.r)
    return inp


def _moved_state(fw):
    """A state after three steps: theta_hat, the time and the counter are not initial."""
    st = fw.lib.init()
    out = fw.module.Outputs()
    for k in range(3):
        assert fw.lib.step_struct(st, _inputs(fw, k % 2, q=fw.q + 0.01 * k), out) == OK
    return st


def _is_safe(out, theta_hat) -> bool:
    """tau = +0.0 and saturated = 0 in every joint, theta_hat as given (bit for bit)."""
    return (all(v == 0.0 and math.copysign(1.0, v) == 1.0 for v in out.tau)
            and list(out.saturated) == [0] * len(out.saturated)
            and np.array(out.theta_hat).tobytes() == np.array(theta_hat, dtype=float).tobytes())


def _refused(fw, st, bad_inputs, want: int) -> None:
    """step on bad_inputs returns want, leaves st unchanged and writes the safe output; then st
    steps on good inputs exactly as a copy taken before the fault."""
    before, copy = _bytes(st), _copy(st)
    out = fw.module.Outputs()
    out.tau[:] = [7.0] * fw.model.n
    assert fw.lib.step_struct(st, bad_inputs, out) == want
    assert _bytes(st) == before
    assert _is_safe(out, list(st.theta_hat))
    a, b = fw.module.Outputs(), fw.module.Outputs()
    assert fw.lib.step_struct(st, _inputs(fw, 0), a) == OK
    assert fw.lib.step_struct(copy, _inputs(fw, 0), b) == OK
    assert _bytes(st) == _bytes(copy) and _bytes(a) == _bytes(b)


# --------------------------------------------------------------------------------------------
# step: non-finite inputs and results


def test_nonfinite_inputs_are_refused_and_change_nothing(fw):
    """NaN, +Inf, -Inf in every entry of q and qd (predicted and measured steps), of x_meas
    (every point visible) and of r_meas: E_INPUT, state unchanged, tau = 0."""
    m, cases = fw.model, 0
    st = _moved_state(fw)
    for bad in BAD:
        for name, count in (("q", m.n), ("qd", m.n)):
            for i in range(count):
                for measured in (0, 1):
                    inp = _inputs(fw, measured)
                    getattr(inp, name)[i] = bad
                    _refused(fw, st, inp, E_INPUT)
                    cases += 1
        for name, count in (("x_meas", m.nx), *((("r_meas", m.nr),) if fw.with_r else ())):
            for i in range(count):
                inp = _inputs(fw, 1)
                getattr(inp, name)[i] = bad
                _refused(fw, st, inp, E_INPUT)
                cases += 1
    assert cases == 3 * (4 * m.n + m.nx + (m.nr if fw.with_r else 0))


def test_nonfinite_measurement_not_read_is_no_fault(fw):
    """measured = 0: x_meas is not read; an invisible point's x_meas (NaN, Inf) is not read:
    status 0, the step is taken, and it equals the step with finite decoys there."""
    m = fw.model
    d = m.nx // m.m
    for bad in BAD:
        st = _moved_state(fw)
        inp = _inputs(fw, 0)
        inp.x_meas[:] = [bad] * m.nx
        steps = st.steps
        assert fw.lib.step_struct(st, inp, fw.module.Outputs()) == OK and st.steps == steps + 1
        for j in range(m.m):
            a, b = _moved_state(fw), _moved_state(fw)
            ia, ib = _inputs(fw, 1), _inputs(fw, 1)
            ia.visible[j] = ib.visible[j] = 0
            for e in range(j * d, (j + 1) * d):
                ia.x_meas[e], ib.x_meas[e] = bad, 123.0
            oa, ob = fw.module.Outputs(), fw.module.Outputs()
            assert fw.lib.step_struct(a, ia, oa) == OK and fw.lib.step_struct(b, ib, ob) == OK
            assert _bytes(a) == _bytes(b) and _bytes(oa) == _bytes(ob)
            assert all(math.isfinite(v) for v in oa.tau)


def test_a_state_whose_result_overflows_is_refused(fw):
    """qd = 1e300 (finite): the symbolic controller's result is not finite there (Y^T s
    overflows), so step returns E_OUTPUT, keeps the state and writes tau = 0."""
    qd = np.full(fw.model.n, 1e300)
    tau, thd = (np.array(v).ravel() for v in fw.model.functions["controller"](
        fw.q, qd, 0.0, fw.model.theta_hat0))
    assert not np.all(np.isfinite(np.concatenate([tau, thd])))
    st = _moved_state(fw)
    for measured in (0, 1):
        _refused(fw, st, _inputs(fw, measured, qd=qd), E_OUTPUT)


def test_step_on_a_state_that_is_not_initialised(fw):
    st = fw.module.State()  # zero-filled, as static storage
    out = fw.module.Outputs()
    out.tau[:] = [3.0] * fw.model.n
    assert fw.lib.step_struct(st, _inputs(fw, 0), out) == E_STATE
    assert _is_safe(out, [0.0] * fw.model.p) and _bytes(st) == bytes(ctypes.sizeof(st))
    assert fw.set_steps(st, 5) == E_STATE
    assert fw.get_time(st, ctypes.byref(ctypes.c_double())) == E_STATE


# --------------------------------------------------------------------------------------------
# init


def _params(fw, **changes):
    p = fw.module.Params()
    p.theta_hat0[:] = list(fw.module.THETA_HAT0)
    p.period = fw.T
    if fw.runtime:
        p.gains[:] = list(fw.module.GAINS)
    for k, v in changes.items():
        setattr(p, k, v)
    return p


def _init_status(fw, params) -> tuple[object, int]:
    st = _moved_state(fw)  # a usable state: a failed init must make it unusable
    return st, int(fw.init(ctypes.byref(st), ctypes.byref(params)))


def _unusable(fw, st) -> None:
    out = fw.module.Outputs()
    assert st.ready == 0
    assert fw.lib.step_struct(st, _inputs(fw, 0), out) == E_STATE
    assert _is_safe(out, [0.0] * fw.model.p)
    assert fw.set_steps(st, 5) == E_STATE


def test_init_rejects_nonfinite_theta_hat0(fw):
    for i in range(fw.model.p):
        for bad in BAD:
            theta = list(fw.module.THETA_HAT0)
            theta[i] = bad
            p = _params(fw)
            p.theta_hat0[:] = theta
            st, status = _init_status(fw, p)
            assert status == E_THETA
            _unusable(fw, st)


@pytest.mark.parametrize("period", [0.0, -0.0, -1.0, math.nan, math.inf, -math.inf, 1e9, 1e-30,
                                    5e-324, 0.999e-6, 1.0000001])
def test_init_rejects_periods_outside_the_range(fw, period):
    st, status = _init_status(fw, _params(fw, period=period))
    assert status == E_PERIOD
    _unusable(fw, st)


def test_init_accepts_the_ends_of_the_period_range(fw):
    for period in (1e-6, 1.0, fw.T):
        assert fw.P >= 1.0
        st, status = _init_status(fw, _params(fw, period=period))
        assert status == OK and st.ready != 0 and st.steps == 0


def test_init_rejects_bad_runtime_gains(fw):
    if not fw.runtime:
        pytest.skip("constant gains")
    for i in range(len(fw.module.GAINS)):
        for bad in (*BAD, 0.0, -1.0):
            gains = list(fw.module.GAINS)
            gains[i] = bad
            p = _params(fw)
            p.gains[:] = gains
            st, status = _init_status(fw, p)
            assert status == E_GAINS
            _unusable(fw, st)


def test_init_and_step_null_arguments(fw):
    init, step = fw.init, fw.step
    st = fw.lib.init()
    assert init(None, ctypes.byref(_params(fw))) == E_NULL
    assert init(ctypes.byref(st), None) == E_NULL and st.ready == 0
    st = fw.lib.init()
    before = _bytes(st)
    assert step(ctypes.byref(st), None, ctypes.byref(fw.module.Outputs())) == E_NULL
    assert step(ctypes.byref(st), ctypes.byref(_inputs(fw, 0)), None) == E_NULL
    assert _bytes(st) == before


def test_header_documents_the_status_codes(fw):
    header = (fw.folder / f"{fw.prefix}_fw.h").read_text()
    P = fw.prefix.upper()
    found = {name: int(v) for name, v in
             re.findall(rf"^#define {P}_(OK|E_\w+) \(?(-?\d+)\)?$", header, re.M)}
    assert found == {"OK": OK, "E_NULL": E_NULL, "E_FLAG": E_FLAG, "E_INPUT": E_INPUT,
                     "E_OUTPUT": E_OUTPUT, "E_STATE": E_STATE, "E_PERIOD": E_PERIOD,
                     "E_THETA": E_THETA, "E_GAINS": E_GAINS}
    for name in found:  # each one is explained in the table
        assert re.search(rf"^ \*\s+-?\d+\s+{P}_{name}: \S", header, re.M), name
    assert f"#define {P}_PERIOD_MIN" in header and f"#define {P}_PERIOD_MAX" in header


# --------------------------------------------------------------------------------------------
# time


LONG_RUNS = (0, 1, 2**24 - 1, 2**24, 2**24 + 1, 2**31 - 1, 2**31, 2**31 + 1, 2**32 + 12345,
             2**40, 10**13 + 7)


def _time(fw, st) -> float:
    t = ctypes.c_double()
    assert fw.get_time(st, ctypes.byref(t)) == OK
    return t.value


def test_time_after_long_runs_is_k_T_modulo_the_period(fw):
    """set_steps(k), then the time of the next step against k T mod P in rational arithmetic
    (T the double period, P the trajectory period): within the documented 2 eps P + 2^-31 T;
    and the torque there is the symbolic controller's at that t."""
    P, T = Fraction(fw.P), Fraction(fw.T)
    bound = 2 * 2.0**-53 * fw.P + 2.0**-31 * fw.T
    ctl = fw.model.functions["controller"]
    for k in LONG_RUNS:
        st = fw.lib.init()
        assert fw.set_steps(st, k) == OK and st.steps == k
        ref = float((k * T) % P)
        d = abs(_time(fw, st) - ref)
        assert min(d, fw.P - d) <= bound, (k, d, bound)
        out = fw.module.Outputs()
        assert fw.lib.step_struct(st, _inputs(fw, 0), out) == OK
        want = np.array(ctl(fw.q, fw.qd, ref, fw.model.theta_hat0)[0]).ravel()
        if fw.limits is not None:
            want = np.clip(want, -np.array(fw.limits), np.array(fw.limits))
        np.testing.assert_allclose(list(out.tau), want, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(want).max()))


def test_time_is_k_T_bit_for_bit_in_the_first_period_and_stepping_equals_setting(fw):
    st = fw.lib.init()
    ratio = Fraction(fw.P) / Fraction(fw.T)  # P / T in control periods, exactly
    R = st.period_steps
    assert R == math.floor(ratio) and st.period_frac == math.floor((ratio - R) * 2**64)
    for k in (0, 1, 7, R // 2, R):  # the first trajectory period: t = k T as in the simulation
        assert fw.set_steps(st, k) == OK and _time(fw, st) == k * fw.T
    assert fw.set_steps(st, R + 1) == OK and 0.0 <= _time(fw, st) < fw.T  # wrapped
    for k in (R, 2**24, 2**31, 2**40):  # across the first wrap and at the long runs
        a, b = fw.lib.init(), fw.lib.init()
        assert fw.set_steps(a, k - 3) == OK and fw.set_steps(b, k + 3) == OK
        for _ in range(6):
            assert fw.lib.step_struct(a, _inputs(fw, 0), fw.module.Outputs()) == OK
        assert (a.steps, a.phase_steps, a.phase_frac) == (b.steps, b.phase_steps, b.phase_frac)


def test_float_counter_would_lose_the_period_without_the_reduction():
    """What the reduction fixes: float(k) * float(T) at k = 2^24 + 1 is off by T from k T
    (the float spacing at 16777 s is 2 ms); the firmware's float t stays within 2 eps P
    (measured in the float build: make test-float, test_c_runner_fault_checks)."""
    T = np.float32(1e-3)
    k = 2**24 + 1
    naive = float(np.float32(k) * T)
    exact = k * Fraction(float(T))
    assert abs(Fraction(naive) - exact) >= Fraction(float(T)) * Fraction(1, 2)


# --------------------------------------------------------------------------------------------
# torque limits


def test_step_clamps_to_the_torque_limits_and_flags_it(fw):
    """With robot.torque_limits: tau = clip(symbolic tau), saturated = |tau| > limit, theta_hat
    as without limits (55 does not use tau). Without: tau = the symbolic tau, saturated = 0."""
    m = fw.model
    ctl = m.functions["controller"]
    ins = sample_inputs(m, "controller", 60, seed=41)
    hits = 0
    for k in range(ins[0].shape[0]):
        q, qd, th0 = ins[0][k], ins[1][k], ins[3][k]
        p = _params(fw)
        p.theta_hat0[:] = list(th0)
        st = fw.module.State()
        assert fw.init(ctypes.byref(st), ctypes.byref(p)) == OK
        out = fw.module.Outputs()
        assert fw.lib.step_struct(st, _inputs(fw, 0, q=q, qd=qd), out) == OK
        tau, thd = (np.array(v).ravel() for v in ctl(q, qd, 0.0, th0))
        assert list(out.theta_hat) == list(th0 + fw.T * thd)
        if fw.limits is None:
            assert list(out.tau) == list(tau) and list(out.saturated) == [0] * m.n
        else:
            lim = np.array(fw.limits)
            assert list(out.tau) == list(np.clip(tau, -lim, lim))
            assert list(out.saturated) == [int(v) for v in np.abs(tau) > lim]
            hits += int(np.any(np.abs(tau) > lim))
    if fw.limits is not None:
        assert 0 < hits < ins[0].shape[0]  # both cases exercised


@pytest.fixture(scope="module")
def limited():
    return build(load_spec(str(LIMITS_SPEC)))


def _spec_variant(tmp_path, old: str, new: str) -> object:
    text = LIMITS_SPEC.read_text()
    assert old in text
    path = tmp_path / "variant.yaml"
    path.write_text(text.replace(old, new))
    return build(load_spec(str(path)))


@pytest.mark.parametrize("backend", ["symbolic", "python", "c"])
def test_sampled_simulation_applies_the_limits_to_the_plant(limited, backend):
    """Every sample: tau = clip(controller(q_k, qd_k, t_k, theta_hat_k)) (the symbolic law),
    and (q, qd) advance by the RK4 plant step under that clipped torque."""
    res = simulate(limited, backend=backend, mode="sampled", duration=1.0)
    assert res.metrics["success"]
    lim = np.array(limited.spec.robot.torque_limits)
    N = res.t.size
    tau, _ = (np.array(v).T for v in limited.functions["controller"].map(N)(
        res.q.T, res.qd.T, res.t.reshape(1, -1), res.theta_hat.T))
    np.testing.assert_allclose(res.tau, np.clip(tau, -lim, lim), rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(res.tau) <= lim)
    sat = np.any(np.abs(tau) > lim, axis=1)
    assert 50 < np.count_nonzero(sat) < N and res.metrics["torque_saturated_samples"] == \
        np.count_nonzero(np.any(np.abs(res.tau) >= lim, axis=1))
    step = rk4_plant_step(limited, 1e-3, 4)
    for k in range(0, N - 1, 37):
        qn, qdn = (np.array(v).ravel() for v in step(res.q[k], res.qd[k], res.tau[k]))
        np.testing.assert_allclose(res.q[k + 1], qn, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(res.qd[k + 1], qdn, rtol=1e-10, atol=1e-13)


def test_continuous_simulation_applies_the_limits_every_backend(limited):
    """Continuous mode: the clamp is inside the right-hand side; the three backends agree, the
    samples' torques stay within the limits, and the run follows the sampled one (1 kHz ZOH)."""
    runs = {b: simulate(limited, backend=b, mode="continuous", duration=1.0)
            for b in ("symbolic", "python", "c")}
    lim = np.array(limited.spec.robot.torque_limits)
    sampled = simulate(limited, backend="c", mode="sampled", duration=1.0)
    for b, r in runs.items():
        assert r.metrics["success"], b
        assert np.all(np.abs(r.tau) <= lim) and r.metrics["torque_saturated_samples"] > 50
        np.testing.assert_allclose(r.q, runs["symbolic"].q, rtol=0, atol=1e-7)
    assert np.abs(runs["symbolic"].q - sampled.q).max() < 1e-3  # measured 1.5e-4 rad
    free = simulate(build(load_spec(str(ROOT / "specs" / "paper_5_1_singularity.yaml"))),
                    backend="symbolic", mode="continuous", duration=1.0)
    assert np.abs(free.q - runs["symbolic"].q).max() > 1e-3  # the limits change the motion
    assert np.abs(free.tau).max() > 2 * lim.max()


def test_limits_that_are_never_reached_change_nothing_bit_for_bit(limited, tmp_path):
    """Limits far above the torques give the run of the spec without the key, bit for bit, in
    the Python and the C sampled loop and in continuous mode; without the key no metric on
    saturation is reported."""
    none = _spec_variant(tmp_path, "  torque_limits: [0.03, 0.015]\n", "")
    assert none.spec.robot.torque_limits is None
    huge = _spec_variant(tmp_path, "[0.03, 0.015]", "[1e6, 1e6]")
    for backend, mode in (("python", "sampled"), ("c", "sampled"), ("symbolic", "continuous")):
        a = simulate(none, backend=backend, mode=mode, duration=0.5)
        b = simulate(huge, backend=backend, mode=mode, duration=0.5)
        assert "torque_saturated_samples" not in a.metrics
        assert b.metrics["torque_saturated_samples"] == 0
        for key in ("q", "qd", "theta_hat", "tau"):
            assert np.array_equal(getattr(a, key), getattr(b, key)), (backend, mode, key)


def test_c_sampled_loop_is_used_and_clamps(limited):
    """The c backend's sampled mode runs the loop of <prefix>_sim.c (templates/c_sim.c.j2),
    which clamps in C: it equals the Python loop to rounding."""
    be = load_backend(limited, "c")
    assert be.sampled_loop is not None and be.sampled_loop.available
    c = simulate(limited, backend=be, mode="sampled", duration=1.0)
    py = simulate(limited, backend="python", mode="sampled", duration=1.0)
    assert np.abs(c.tau - py.tau).max() <= 1e-12 * np.abs(py.tau).max()
    assert np.abs(c.q - py.q).max() <= 1e-12


# --------------------------------------------------------------------------------------------
# spec


def test_torque_limits_in_the_spec(limited):
    assert limited.spec.robot.torque_limits == (0.03, 0.015)
    assert load_spec(str(SPECS["paper_5_1_singularity"])).robot.torque_limits is None


def test_every_trajectory_must_repeat_with_point_0s_period(tmp_path):
    text = SPECS["planar4_two_points"].read_text()
    old = '  - {constant: [0.5, 0.4], varying: ["0.05*cos(t)", "0.05*sin(t)"], period: 2*pi}'
    assert old in text
    path = tmp_path / "two_periods.yaml"
    path.write_text(text.replace(old, '  - {constant: [0.5, 0.4], varying: ["0.05*cos(0.5*t)", '
                                      '"0.05*sin(0.5*t)"], period: 4*pi}'))
    with pytest.raises(SpecError) as err:
        load_spec(str(path))
    assert err.value.key == "trajectory[1].period"
    assert "trajectory[0].period" in str(err.value) and "repeat" in str(err.value)
    # a point whose period divides point 0's is fine
    path.write_text(text.replace(old, '  - {constant: [0.5, 0.4], varying: ["0.05*cos(2*t)", '
                                      '"0.05*sin(2*t)"], period: pi}'))
    assert load_spec(str(path)).features[1].trajectory.period == pytest.approx(math.pi)


# --------------------------------------------------------------------------------------------
# the generated C test runner: host, fast-math and Cortex-M4


def _make(folder: Path, *targets: str) -> str:
    p = subprocess.run(["make", "-s", *targets], cwd=folder, capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, f"make {targets} failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p.stdout + p.stderr


FAULT_LINES = ("ok   step.faults", "ok   step.overflow", "ok   init.rejects", "ok   time.t (")


def _time_errors(out: str) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in
            re.findall(r"^ok   time\.t .*worst (\S+) s, bound (\S+) s\)", out, re.M)]


@pytest.fixture(scope="module")
def fresh_p51(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fwf") / "p51"
    generate(build(load_spec(str(SPECS["paper_5_1_singularity"]))), folder)
    return folder


def test_c_runner_fault_checks_host(fresh_p51):
    """make test / test-float: the fault, init and time checks in C, double and float; the
    float time after 2^24, 2^31, 2^40 steps within 2 eps P (1.9e-6 s here). (make test-fenv
    runs them too, without the overflow case, with FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW
    trapping: tests/test_firmware.py on the generated folder.)"""
    double = _make(fresh_p51, "test")
    single = _make(fresh_p51, "test-float")
    for out in (double, single):
        assert all(line in out for line in FAULT_LINES) and "PASSED" in out
    (d_err, d_bound), = _time_errors(double)
    (f_err, f_bound), = _time_errors(single)
    assert d_err <= d_bound < 1e-12 and f_err <= f_bound < 2e-6
    assert "qd = 1e+30" in single and "qd = 1e+300" in double


def test_c_runner_fault_checks_under_fast_math(fresh_p51):
    """-ffast-math with gcc and clang, double and float: the bit-pattern tests still refuse
    NaN and Inf (isfinite() would be folded to 1 there)."""
    out = _make(fresh_p51, "test-fast-math")
    assert out.count("PASSED") == 4
    for line in FAULT_LINES:
        assert out.count(line) == 4, line


def test_c_runner_fault_checks_cortex_m4(fresh_p51):
    out = _make(fresh_p51, "test-cortex-m4")
    assert out.count("PASSED") == 2 and "double build" in out and "float build" in out
    for line in FAULT_LINES:
        assert out.count(line) == 2, line


def test_c_runner_saturation(tmp_path):
    """The torque-limit spec's folder: the golden step sequence with clamped torques (flags
    compared in double), in double and float."""
    folder = tmp_path / "lim"
    generate(build(load_spec(str(LIMITS_SPEC))), folder)
    header = (folder / "regfb_lim_fw.h").read_text()
    assert "#define REGFB_LIM_TORQUE_LIMITS { REGFB_LIM_REAL_C(0.03, 0.03f)" in header
    for target in ("test", "test-float"):
        out = _make(folder, target)
        m = re.search(r"invisible feature points, (\d+) saturated joint torques", out)
        assert m and 50 < int(m.group(1)) < 400 and "PASSED" in out
        assert "FAIL" not in out
