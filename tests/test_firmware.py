"""Firmware-grade C (README, "Embedding the generated C"): the generated folder's own targets,
run on a copy of the committed generated/ folder: golden vectors (double, float), floating-point
traps, sanitizers, the strict flag set with gcc and clang, the bare-metal Cortex-M4 run, the CMake
package and the fixed-rate loop against the simulated robot."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.run.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated" / "paper_5_1_singularity"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    dst = tmp_path_factory.mktemp("fw") / "g"
    shutil.copytree(GEN, dst, ignore=shutil.ignore_patterns("build", "__pycache__"))
    return dst


def make(folder: Path, target: str) -> str:
    p = subprocess.run(["make", "-s", target], cwd=folder, capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, f"make {target} failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p.stdout + p.stderr


def _errors(out: str) -> dict[str, float]:
    return {m.group(1): float(m.group(2))
            for m in re.finditer(r"^ok\s+(\S+)\s+max error (\S+)", out, re.M)}


def test_make_test_double_is_exact(folder):
    out = make(folder, "test")
    errs = _errors(out)
    assert "PASSED" in out and len(errs) >= 20
    assert max(errs.values()) <= 1e-12
    assert {"controller.tau", "controller_measured.tau", "step.tau", "step.measured.tau",
            "step.theta_hat", "plant.qdd"} <= set(errs)
    assert "200 steps, 160 with measurements, 60 invisible feature points" in out
    assert "ok   step.flags" in out


def test_make_test_float_within_documented_bound(folder):
    out = make(folder, "test-float")
    errs = _errors(out)
    assert "float build" in out and "PASSED" in out
    assert max(errs.values()) <= 2e-3  # the documented bound; measured 4.2e-4
    assert errs["controller.tau"] > 1e-8  # it is really single precision


def test_fenv_traps_never_fire(folder):
    """Also with measurements: x(q) with every point visible, and NaN x_meas with none visible
    (see test/test_fenv.c), for each random and singular state."""
    out = make(folder, "test-fenv")
    assert "100000 random states without a trap" in out and "singular configurations" in out
    assert "x_meas[i] = (regfb_p51_real)NAN;" in (folder / "test" / "test_fenv.c").read_text()


def test_sanitizers_clean(folder):
    out = make(folder, "test-sanitize")
    assert "PASSED" in out and "runtime error" not in out and "AddressSanitizer" not in out


def test_strict_flags_gcc_and_clang_double_and_float(folder):
    make(folder, "test-strict")


def test_cortex_m4_bare_metal(folder):
    out = make(folder, "test-cortex-m4")
    assert out.count("PASSED") == 2, out[-2000:]
    assert "double build" in out and "float build" in out


def test_manifest_reports_cortex_m4_sizes_and_stack():
    m = json.loads((GEN / "manifest.json").read_text())["cortex_m4"]
    assert m["measured"]
    for prec in ("double", "float"):
        assert m[prec]["text"] > 1000 and m[prec]["data"] == 0 and m[prec]["bss"] == 0
        assert m[prec]["stack"]["regfb_p51_step"]["bytes"] > 0
    assert m["float"]["stack"]["regfb_p51_step"]["bytes"] < m["double"]["stack"]["regfb_p51_step"]["bytes"]
    # no software double routine is called from the float build
    assert not any(s.startswith("__aeabi_d") for s in
                   m["float"]["stack"]["regfb_p51_step"]["library_callees_not_counted"])


def test_example_loop_converges_and_matches_the_python_simulation(folder):
    out = make(folder, "example-loop")
    m = re.search(r"\|x - x_d\| = (\S+), max over the last period (\S+)", out)
    assert m, out
    final, last = float(m.group(1)), float(m.group(2))
    assert last <= 1e-3
    py = simulate(build(load_spec(str(ROOT / "specs" / "paper_5_1_singularity.yaml"))),
                  backend="symbolic", mode="sampled").metrics
    assert final == pytest.approx(py["tracking_error_final"], rel=1e-6)
    assert last == pytest.approx(py["tracking_error_max_last_period"], rel=1e-6)


def test_cmake_add_subdirectory(folder, tmp_path):
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(
        '#include "regfb_p51_fw.h"\n#include <stdio.h>\n'
        "int main(void) { regfb_p51_params p = REGFB_P51_PARAMS_DEFAULT; regfb_p51_state s;\n"
        "  regfb_p51_inputs in = {.q = {1.6, 0.03}}; regfb_p51_outputs out;\n"
        "  if (regfb_p51_init(&s, &p) || regfb_p51_step(&s, &in, &out)) return 1;\n"
        '  printf("%g %g\\n", out.tau[0], out.tau[1]); return 0; }\n')
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\n"
        f'add_subdirectory("{folder}" regfb)\n'
        "add_executable(app main.c)\ntarget_link_libraries(app PRIVATE regfb::regfb_p51)\n")
    b = tmp_path / "b"
    for cmd in (["cmake", "-S", str(app), "-B", str(b), "-DCMAKE_C_FLAGS=-Wall -Wextra -Werror"],
                ["cmake", "--build", str(b)]):
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stdout + p.stderr
    p = subprocess.run([str(b / "app")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and len(p.stdout.split()) == 2


def test_cmake_standalone_runs_the_golden_vectors(folder, tmp_path):
    b = tmp_path / "sb"
    for cmd in (["cmake", "-S", str(folder), "-B", str(b)], ["cmake", "--build", str(b)],
                ["ctest", "--test-dir", str(b), "--output-on-failure"]):
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stdout + p.stderr


def test_runtime_gains_and_trapezoidal_variant(tmp_path):
    """codegen.gains: runtime and codegen.integrator: trapezoidal: the params struct carries the
    gains, step uses the tunable controller, and the golden step sequence (computed in Python
    with the trapezoidal rule) is reproduced to rounding."""
    text = (ROOT / "specs" / "paper_5_1_singularity.yaml").read_text()
    text = text.replace("  prefix: regfb_p51", "  prefix: regfb_p51\n  gains: runtime\n"
                        "  integrator: trapezoidal")
    spec = tmp_path / "variant.yaml"
    spec.write_text(text)
    out = tmp_path / "g"
    p = subprocess.run(["python3", "-m", "regfb_codegen", "generate", str(spec), "-o", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    header = (out / "regfb_p51_fw.h").read_text()
    assert "gains[REGFB_P51_N_GAINS]" in header and "trapezoidal" in header
    fw_c = (out / "regfb_p51_fw.c").read_text()
    assert "regfb_p51_controller_tunable(" in fw_c
    assert "regfb_p51_controller_measured_tunable(" in fw_c  # the step with a measurement
    errs = _errors(make(out, "test"))
    # the golden values are correctly rounded (regfb_codegen.core.reference), the host C calls the
    # C library's sin/cos (within one ulp each): equal to rounding
    ulps = 1e-12
    assert errs["step.theta_hat"] <= ulps and errs["step.tau"] <= ulps
    assert errs["step.measured.tau"] <= ulps and errs["controller_measured_tunable.tau"] <= ulps
    make(out, "test-float")


def test_cmake_install_and_find_package(folder, tmp_path):
    b, prefix, app, ab = tmp_path / "b", tmp_path / "inst", tmp_path / "app", tmp_path / "ab"
    app.mkdir()
    (app / "main.c").write_text('#include "regfb_p51_fw.h"\nint main(void) { regfb_p51_params '
                                "p = REGFB_P51_PARAMS_DEFAULT; regfb_p51_state s;\n"
                                "  return regfb_p51_init(&s, &p); }\n")
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\nfind_package(regfb_p51 REQUIRED)\n"
        "add_executable(app main.c)\ntarget_link_libraries(app PRIVATE regfb::regfb_p51)\n")
    for cmd in (["cmake", "-S", str(folder), "-B", str(b), "-DBUILD_TESTING=OFF"],
                ["cmake", "--build", str(b)], ["cmake", "--install", str(b), "--prefix", str(prefix)],
                ["cmake", "-S", str(app), "-B", str(ab), f"-DCMAKE_PREFIX_PATH={prefix}"],
                ["cmake", "--build", str(ab)], [str(ab / "app")]):
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, " ".join(cmd) + "\n" + p.stdout + p.stderr


def test_generate_real_float_on_the_command_line(tmp_path):
    out = tmp_path / "f"
    p = subprocess.run(["python3", "-m", "regfb_codegen", "generate", "--real", "float",
                        str(ROOT / "specs" / "paper_5_1_singularity.yaml"), "-o", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    out_text = make(out, "test")  # no macro: the header's default is now float
    assert "float build" in out_text and "PASSED" in out_text
