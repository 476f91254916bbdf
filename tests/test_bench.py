"""``regfb bench --quick`` on the 5.1 spec: every key, sane numbers, the NumPy reference.

Nothing here is a pass/fail on time: the timings are only checked to be positive and finite.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.cli import main
from regfb_codegen.tools.bench import (
    NUMPY_REFERENCE_TOLERANCE,
    REFERENCE_PATH,
    load_reference,
    scaling_markdown,
    scaling_rows,
)
from regfb_codegen.tools.bench.common import load_py

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"

TIMES = ("c_step_ns", "c_python_binding_step_ns", "python_generated_step_ns",
         "casadi_function_step_ns", "casadi_buffer_step_ns", "numpy_reference_step_ns",
         "generate_and_compile_s")
COUNTS = ("callgrind_instructions_per_step", "casadi_operation_count")


@pytest.fixture(scope="module")
def result():
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["bench", str(SPEC), "--quick", "--json"])
    assert code == 0
    return json.loads(out.getvalue())


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def test_one_object_with_machine_and_spec(result):
    assert result["quick"] is True and result["passed"] is True
    m = result["machine"]
    for key in ("cpu_model", "logical_cpus", "python", "casadi", "numpy", "cc", "c_flags"):
        assert m[key], key
    assert set(result["specs"]) == {"paper_5_1_singularity"}


def test_every_key_present_and_positive(result):
    r = result["specs"]["paper_5_1_singularity"]
    for key in TIMES + COUNTS:
        assert _positive(r[key]), (key, r.get(key))
    assert all(_positive(v) for v in r["c_step_ns_samples"])
    for key in ("fast_call", "library_call", "backend_numpy"):
        assert _positive(r["c_python_binding_variants_ns"][key])
    for key in ("core_c", "core_object_text", "controller_text"):
        assert _positive(r["generated_code_bytes"][key])
    assert r["generated_code_bytes"]["controller_text"] <= r["generated_code_bytes"][
        "core_object_text"]
    for part in ("load_spec", "build", "render", "compile_core_object"):
        assert _positive(r["generate_and_compile_breakdown_s"][part])
    # the parts add up to the total (the render runs no Cortex-M4 measurement any more)
    assert sum(r["generate_and_compile_breakdown_s"].values()) == pytest.approx(
        r["generate_and_compile_s"], rel=1e-6)
    assert set(r["sim_throughput"]) == {"symbolic", "python", "c", "c_python_loop"}
    assert all(_positive(v) for v in r["sim_throughput"].values())
    assert r["sim_rate_hz"] == 1000.0
    for key in ("speedup_vs_casadi_function", "speedup_vs_casadi_buffer", "speedup_vs_numpy",
                "speedup_vs_python_generated"):
        assert _positive(r["ratios"][key])
    # the ratios are those of the same run
    assert r["ratios"]["speedup_vs_numpy"] == pytest.approx(
        r["numpy_reference_step_ns"] / r["c_step_ns"])
    assert r["ratios"]["binding_overhead_ns"] == pytest.approx(
        r["c_python_binding_step_ns"] - r["c_step_ns"])
    assert {t["key"] for t in r["targets"]} >= {"c_step_ns", "speedup_vs_numpy"}
    for ex in r["experiments"].values():
        assert _positive(ex["c_step_ns"]) and _positive(ex["callgrind_instructions_per_step"])
        assert ex["max_rel_diff_vs_casadi"] < 1e-12
    # flags that do not change the arithmetic: bit-identical to CasADi
    for flags, v in r["c_step_ns_by_flags"].items():
        assert _positive(v["c_step_ns"]), flags
        if "-ffp-contract=fast" not in flags and "-m" not in flags:
            assert v["max_rel_diff_vs_casadi"] == 0, flags
    assert _positive(r["c_step_ns_by_flags"]["-std=c99 -O2 -fno-tree-slp-vectorize"][
        "callgrind_instructions_per_step"])


def test_implementations_agree(result):
    r = result["specs"]["paper_5_1_singularity"]
    assert r["c_harness_check"]["passed"] and r["c_harness_check"]["max_rel_diff_vs_casadi"] == 0
    assert r["c_python_binding_check_max_rel_diff"] == 0
    chk = r["numpy_reference_check"]
    assert chk["passed"] and chk["tolerance"] == NUMPY_REFERENCE_TOLERANCE
    assert chk["max_rel_diff"] <= NUMPY_REFERENCE_TOLERANCE
    assert chk["states"] > 256  # random states plus states along a sampled run
    # the sampled loop in C reproduces the Python loop around the same C controller
    chk = r["sim_c_loop_check"]
    assert chk["passed"] and chk["max_rel_diff_vs_python_loop"] < 1e-12
    assert chk["samples"][0] == chk["samples"][1] == 301


def test_numpy_reference_equals_generated_code():
    """Directly: the hand-written NumPy law against the generated pure-Python module, at
    random states and at states near the singular configuration q2 = 0."""
    ref, why = load_reference(SPEC)
    assert ref is not None, why
    model = build(load_spec(SPEC))
    import yaml

    spec = yaml.safe_load(SPEC.read_text())
    # the reference's own base parameters are the model's (same order)
    assert np.allclose(ref.theta(spec["robot"]["links"]), model.theta_hat0, rtol=1e-9)
    assert np.allclose(ref.theta(spec["simulation"]["plant"]), model.theta_true, rtol=1e-9)
    from regfb_codegen.run.backends import load_backend

    py = load_backend(model, "python")
    rng = np.random.default_rng(11)
    states = [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-1, 1, 2), rng.uniform(0, 60))
              for _ in range(300)]
    states += [(np.array([1.6, s]), rng.uniform(-1, 1, 2), rng.uniform(0, 60))
               for s in np.linspace(-0.3, 0.3, 41)]
    worst = 0.0
    for q, qd, t in states:
        th = np.array(model.theta_hat0) * rng.uniform(0.8, 1.2, 4)
        a = ref.controller(q, qd, t, th)
        b = py.controller(q, qd, t, th)
        for x, y in zip(a, b, strict=True):
            worst = max(worst, float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-9)))
    assert worst <= NUMPY_REFERENCE_TOLERANCE


def test_numpy_reference_rejects_other_specs(tmp_path):
    text = SPEC.read_text().replace("gravity: [0.0, 0.0]", "gravity: [0.0, -9.81]")
    path = tmp_path / "gravity.yaml"
    path.write_text(text)
    ref, why = load_reference(path)
    assert ref is None and "gravity" in why
    mod = load_py(REFERENCE_PATH, "ref_again")
    with pytest.raises(mod.UnsupportedSpec):
        mod.NumpyReference(path)


def test_scaling_table_takes_any_specs(result):
    r = result["specs"]["paper_5_1_singularity"]
    other = json.loads(json.dumps(r))
    other["name"] = "made_up_6dof"
    other["dimensions"] = {"n": 6, "nx": 3, "nr": 6, "m": 1, "p": 20}
    rows = scaling_rows([other, r])
    assert [row["spec"] for row in rows] == ["paper_5_1_singularity", "made_up_6dof"]
    md = scaling_markdown(rows)
    assert md.count("\n") == 3 and "made_up_6dof" in md
    assert re.search(r"\| paper_5_1_singularity \| 2 \| 2 \| 1 \| 4 \|", md)
    assert result["scaling"][0]["spec"] == "paper_5_1_singularity"


def test_scaling_variants_are_valid_specs(tmp_path):
    """The specs regfb bench --scaling adds: they load, and have the dimensions the table needs
    (2, 3, 6 joints with the committed specs; 1, 2 and 4 feature points with dim x <= n)."""
    from regfb_codegen.tools.bench.variants import (
        PLANAR8_POINTS,
        elbow_3dof,
        read_yaml,
        scaling_variants,
    )

    paths = scaling_variants(tmp_path)
    specs = {p.stem: load_spec(p) for p in paths}
    three = [sp for sp in specs.values() if sp.robot.n == 3]
    assert len(three) == 1 and three[0].robot.kind == "dh" and three[0].x.kind == "cartesian"
    # the 3-DOF fallback (when the committed elbow spec is absent) is a valid spec too
    import yaml

    doc = elbow_3dof(read_yaml(ROOT / "specs" / "dh_6dof_cartesian.yaml"))
    (tmp_path / "dh3.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    dh3 = load_spec(tmp_path / "dh3.yaml")
    assert dh3.robot.kind == "dh" and dh3.robot.n == 3 and dh3.x.kind == "cartesian"
    for m, links in PLANAR8_POINTS.items():
        sp = specs[f"bench_planar8_image_m{m}"]
        assert sp.robot.n == 8 and len(sp.features) == m and 2 * m <= sp.robot.n
        assert [pt.link for pt in sp.x.points] == list(links)
    # the camera maps the base to the principal point and 1 m in the plane to 500 px
    from regfb_codegen.symbolic.taskspace import camera_project

    cam = specs["bench_planar8_image_m1"].x.camera
    u = np.array(ca.DM(camera_project(cam, np.array([0.2, -0.1, 0.0])))).ravel()
    np.testing.assert_allclose(u, [320 + 100, 240 + 50], atol=1e-9)


def test_formulation_comparison_builds_the_same_robots():
    from regfb_codegen.tools.bench import formulation_comparison

    rows = formulation_comparison()
    assert [(r["n"], r["p"]) for r in rows] == [(6, 36), (6, 36), (8, 22), (8, 22)]
    for r in rows:
        assert all(_positive(r[k]) for k in ("controller_operations", "plant_operations",
                                            "regressor_operations", "build_s"))


def test_cli_bench_bad_input(capsys):
    assert main(["bench", "no/such/spec.yaml", "--quick"]) == 2


# ------------------------------------------------------------------------------------------------
# the sampled closed loop in C (simulate(backend="c", mode="sampled"), <prefix>_sim.c)


@pytest.fixture(scope="module")
def model51():
    return build(load_spec(SPEC))


@pytest.fixture(scope="module")
def c51(model51):
    from regfb_codegen.run.backends import load_backend

    return load_backend(model51, "c")


class _PythonLoop:
    """The c backend's controller without its C loop: simulate() runs its Python loop."""

    kind = "c"

    def __init__(self, backend):
        self.controller = backend.controller


def _numpy_loop(model, backend, duration, rate=1000.0, substeps=4):
    """A second implementation of the sampled loop: classical RK4 written here in NumPy on the
    plant evaluated numerically by CasADi at the true parameters (so nothing is folded into an
    expression), zero-order hold, explicit Euler on theta_hat, the C controller of the backend."""
    plant = model.functions["plant"]
    pi = np.asarray(model.pi_true, dtype=float)
    T = 1.0 / rate
    h = T / substeps
    t = np.arange(int(round(duration * rate)) + 1) / rate
    q = np.array(model.spec.simulation.q0, dtype=float)
    qd = np.array(model.spec.simulation.qd0, dtype=float)
    th = np.array(model.theta_hat0, dtype=float)

    def acc(a, b, tau):
        return np.asarray(plant(a, b, tau, pi), dtype=float).ravel()

    out = {k: [] for k in ("q", "qd", "theta_hat", "tau", "theta_hat_dot")}
    for k, tk in enumerate(t):
        tau, thd = (np.asarray(v, dtype=float).ravel() for v in backend.controller(q, qd, tk, th))
        for key, v in zip(out, (q, qd, th, tau, thd), strict=True):
            out[key].append(v.copy())
        if k + 1 == t.size:
            break
        for _ in range(substeps):
            k1v = acc(q, qd, tau)
            k2q = qd + h / 2 * k1v
            k2v = acc(q + h / 2 * qd, k2q, tau)
            k3q = qd + h / 2 * k2v
            k3v = acc(q + h / 2 * k2q, k3q, tau)
            k4q = qd + h * k3v
            k4v = acc(q + h * k3q, k4q, tau)
            q, qd = (q + h / 6 * (qd + 2 * k2q + 2 * k3q + k4q),
                     qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
        th = th + T * thd
    return {k: np.array(v) for k, v in out.items()}


def test_c_loop_is_bit_identical_to_a_numpy_loop(model51, c51):
    from regfb_codegen.run.simulation import simulate

    res = simulate(model51, backend=c51, mode="sampled", duration=0.5)
    assert res.metrics["success"] and res.metrics["steps"] == 501
    ref = _numpy_loop(model51, c51, 0.5)
    for key, want in ref.items():
        np.testing.assert_array_equal(getattr(res, key), want, err_msg=key)


def test_c_loop_equals_the_python_loop_to_rounding(model51, c51):
    """simulate(backend="c") runs the C loop; the same backend's controller in simulate()'s
    Python loop gives the same run to rounding (CasADi folds pi_true into the Python loop's
    plant step, which moves last bits), from the start next to q2 = 0 through the switch to
    x-feedback (0.69 s)."""
    from regfb_codegen.run.simulation import simulate

    a = simulate(model51, backend=c51, mode="sampled", duration=3.0)
    b = simulate(model51, backend=_PythonLoop(c51), mode="sampled", duration=3.0)
    assert a.metrics["success"] and b.metrics["success"]
    assert a.metrics["steps"] == b.metrics["steps"] == 3001
    for key in ("q", "qd", "theta_hat", "tau", "theta_hat_dot"):
        x, y = getattr(a, key), getattr(b, key)
        scale = np.abs(y).max()
        assert np.abs(x - y).max() <= 1e-12 * scale, key
    assert a.metrics["time_left_r_region"] == b.metrics["time_left_r_region"]
    # and the loop in C is at least an order of magnitude faster than the Python loop
    assert a.metrics["wall_time_s"] < b.metrics["wall_time_s"] / 10


def test_c_loop_stops_at_a_non_finite_output(model51, c51):
    loop = c51.sampled_loop
    assert loop.available and loop.real_bytes == 8
    t = np.arange(10) / 1000.0
    q0, qd0, th0 = model51.spec.simulation.q0, model51.spec.simulation.qd0, model51.theta_hat0
    pi = np.array(model51.pi_true)
    *arrays, done = loop(t, q0, qd0, th0, 1e-3, 4, pi)
    assert done == 10 and all(np.all(np.isfinite(a)) for a in arrays)
    pi[3] = np.nan  # I_O1: the plant turns the state into NaN after the first period
    q, qd, th, tau, thd, done = loop(t, q0, qd0, th0, 1e-3, 4, pi)
    assert done == 1
    assert np.all(np.isfinite(tau[0])) and not np.all(np.isfinite(q[1]))
    assert not np.all(np.isfinite(np.concatenate([tau[1], thd[1]])))
    with pytest.raises(ValueError, match="expected 2 values"):
        loop(t, [0.0], qd0, th0, 1e-3, 4, pi)
    with pytest.raises(ValueError, match="substeps"):
        loop(t, q0, qd0, th0, 1e-3, 0, pi)


def test_simulate_reports_a_failure_of_the_c_loop(model51, c51):
    from regfb_codegen.run.simulation import _run_sampled

    t = np.arange(20) / 1000.0
    q0 = np.array(model51.spec.simulation.q0)
    qd0 = np.zeros(2)
    th0 = np.full(4, 1e308)  # Y theta_hat overflows at once
    a = _run_sampled(model51, c51, "c", t, q0, qd0, th0, 1e-3, 4)
    b = _run_sampled(model51, _PythonLoop(c51), "c", t, q0, qd0, th0, 1e-3, 4)
    for x, y in zip(a[:6], b[:6], strict=True):
        np.testing.assert_array_equal(x, y)
    assert a[6:9] == b[6:9] and a[7] is False and "non-finite" in a[8]


def test_sensor_models_keep_the_python_loop(model51, c51):
    """With a sensor model the C loop is not used (the sensors are simulated in Python)."""
    from regfb_codegen.run.simulation import _run_sampled

    class Refuse:
        available = True

        def __call__(self, *args):
            raise AssertionError("the C loop must not run with a sensor model")

    class WithLoop(_PythonLoop):
        sampled_loop = Refuse()

        def controller_measured(self, q, qd, t, th, x, vis):
            return c51.controller(q, qd, t, th)

    class Sensor:
        def measure(self, q):
            return np.zeros(2), np.ones(1), None

    t = np.arange(5) / 1000.0
    out = _run_sampled(model51, WithLoop(c51), "c", t, np.array(model51.spec.simulation.q0),
                       np.zeros(2), np.array(model51.theta_hat0), 1e-3, 4, Sensor())
    assert out[7] is True and out[0].size == 5 and out[9] is not None


# ------------------------------------------------------------------------------------------------
# the smaller expressions of a DH chain (controller.py): Newton-Euler products and plant


@pytest.fixture(scope="module")
def model_dh():
    return build(load_spec(ROOT / "specs" / "dh_6dof_cartesian.yaml"))


def test_dh_controller_products_equal_the_regressor_matrix(model_dh):
    """Y_b theta_hat and Y_b' s of (54)-(55), computed without forming Y_b, against the base
    regressor matrix of the model's `regressor` function (its Jacobian form) at random states:
    tau(theta_hat) - tau(0) = Y_b theta_hat and theta_hat_dot = -L_d Y_b' s."""
    m = model_dh
    F = m.functions
    rng = np.random.default_rng(8)
    Ld = float(m.spec.adaptation.L_d[0])
    worst = 0.0
    for _ in range(40):
        q = rng.uniform(-np.pi, np.pi, 6)
        qd, t = rng.uniform(-1, 1, 6), rng.uniform(0, 40)
        th = np.array(m.theta_hat0) * rng.uniform(0.8, 1.2, m.p)
        tau, thd = (np.array(v).ravel() for v in F["controller"](q, qd, t, th))
        tau0, _ = (np.array(v).ravel() for v in F["controller"](q, qd, t, np.zeros(m.p)))
        qd_r = np.array(F["qd_ref"](q, t)).ravel()
        qdd_r = np.array(F["qdd_ref"](q, qd, t)).ravel()
        Y = np.array(F["regressor"](q, qd, qd_r, qdd_r))
        s = qd - qd_r
        for got, want in ((tau - tau0, Y @ th), (thd, -Ld * (Y.T @ s))):
            worst = max(worst, np.abs(got - want).max() / max(np.abs(want).max(), 1e-12))
    assert worst < 1e-12  # measured 1.7e-15


def test_dh_plant_solves_the_dynamics(model_dh):
    """qdd = plant(q, qd, tau, pi) with C qd + g from the Newton-Euler recursion satisfies
    M qdd + C qd + g = tau with M, C, g of the `dynamics` function (C by AD)."""
    F = model_dh.functions
    rng = np.random.default_rng(9)
    pi = np.array(model_dh.pi_true)
    for _ in range(40):
        q, qd, tau = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6), rng.uniform(-50, 50, 6)
        qdd = np.array(F["plant"](q, qd, tau, pi)).ravel()
        M, C, g = (np.array(v) for v in F["dynamics"](q, qd, pi))
        np.testing.assert_allclose(M @ qdd + C @ qd + g.ravel(), tau, rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def model_p8m2(tmp_path_factory):
    from regfb_codegen.tools.bench import scaling_variants

    paths = scaling_variants(tmp_path_factory.mktemp("variants"))
    path = next(p for p in paths if p.name == "bench_planar8_image_m2.yaml")
    return build(load_spec(path))


@pytest.mark.parametrize("which", ["model_dh", "model_p8m2"])
def test_dh_reference_velocity_is_eq_53(which, request):
    """q_r-dot of the model (Woodbury with the Sherman-Morrison blocks) against Eq. (53) written
    with NumPy: (I_n - J^+ A J)^-1 (J^+ xd_f - alpha_x J' de_x - alpha_r J_r' de_r), J^+ the
    Moore-Penrose pseudo-inverse, the n x n system solved directly; and det_B against
    det(I_n - J^+ A J). The 6-DOF spec and the 8-link arm with 2 image points (A block diagonal,
    Eq. 52)."""
    m = request.getfixturevalue(which)
    F = m.functions
    ax, ar = m.spec.controller.alpha_x, m.spec.controller.alpha_r
    rng = np.random.default_rng(10)
    q0 = np.array(m.spec.simulation.q0)
    checked = active = 0
    for _ in range(20_000):
        if active >= 25 and checked >= 50:
            break
        q = q0 + rng.normal(0, 0.8, m.n)
        t = rng.uniform(0, 30)
        x, J, r, Jr = (np.array(v) for v in F["kinematics"](q))
        x, r = x.ravel(), r.ravel()
        xd, _, A, xdf = (np.array(v) for v in F["desired"](x, t))
        if not np.abs(A).max() > 0 and checked >= 25:
            continue  # enough states outside the weight band: look for states inside it
        de_x = np.array(F["potential_x"](x, xd.ravel())[1]).ravel()
        de_r = np.array(F["potential_r"](r)[1]).ravel()
        Jp = np.linalg.pinv(J)
        if np.linalg.cond(J) > 1e6:
            continue
        Bn = np.eye(m.n) - Jp @ A @ J
        want = np.linalg.solve(Bn, Jp @ xdf.ravel() - ax * J.T @ de_x - ar * Jr.T @ de_r)
        got = np.array(F["qd_ref"](q, t)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
        diag = dict(zip(F["diagnostics"].name_out(),
                        F["diagnostics"](q, np.zeros(m.n), t, m.theta_hat0, m.theta_true),
                        strict=True))
        assert float(diag["det_B"]) == pytest.approx(np.linalg.det(Bn), rel=1e-9, abs=1e-12)
        checked += 1
        active += bool(np.abs(A).max() > 0)
    assert active >= 25  # states in the weight band (A != 0), not only w = 0 or 1
