"""``regfb bench --quick`` on the 5.1 spec: every key, sane numbers, the NumPy reference.

Nothing here is a pass/fail on time: the timings are only checked to be positive and finite.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.bench import (
    NUMPY_REFERENCE_TOLERANCE,
    REFERENCE_PATH,
    _load_py,
    _load_reference,
    scaling_markdown,
    scaling_rows,
)
from regfb_codegen.cli import main

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"

TIMES = ("c_step_ns", "c_python_binding_step_ns", "python_generated_step_ns",
         "casadi_function_step_ns", "casadi_buffer_step_ns", "numpy_reference_step_ns",
         "generate_and_compile_s", "c_closed_loop_sim_throughput")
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
    assert set(r["sim_throughput"]) == {"symbolic", "python", "c"}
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


def test_implementations_agree(result):
    r = result["specs"]["paper_5_1_singularity"]
    assert r["c_harness_check"]["passed"] and r["c_harness_check"]["max_rel_diff_vs_casadi"] == 0
    assert r["c_python_binding_check_max_rel_diff"] == 0
    chk = r["numpy_reference_check"]
    assert chk["passed"] and chk["tolerance"] == NUMPY_REFERENCE_TOLERANCE
    assert chk["max_rel_diff"] <= NUMPY_REFERENCE_TOLERANCE
    assert chk["states"] > 256  # random states plus states along a sampled run
    # the closed loop written in C in the harness reproduces simulate(backend="c")
    assert r["c_closed_loop_final_state_max_abs_diff_vs_simulate"] < 1e-9


def test_numpy_reference_equals_generated_code():
    """Directly: the hand-written NumPy law against the generated pure-Python module, at
    random states and at states near the singular configuration q2 = 0."""
    ref, why = _load_reference(SPEC)
    assert ref is not None, why
    model = build(load_spec(SPEC))
    import yaml

    spec = yaml.safe_load(SPEC.read_text())
    # the reference's own base parameters are the model's (same order)
    assert np.allclose(ref.theta(spec["robot"]["links"]), model.theta_hat0, rtol=1e-9)
    assert np.allclose(ref.theta(spec["simulation"]["plant"]), model.theta_true, rtol=1e-9)
    from regfb_codegen.backends import load_backend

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
    ref, why = _load_reference(path)
    assert ref is None and "gravity" in why
    mod = _load_py(REFERENCE_PATH, "ref_again")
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


def test_cli_bench_bad_input(capsys):
    assert main(["bench", "no/such/spec.yaml", "--quick"]) == 2
