"""Tests of regfb_codegen.emit.cemit: the C core printed from CasADi instruction lists.

Compiled once per module (in parallel): the core of the real 5.1 model
(``build(load_spec("specs/paper_5_1_singularity.yaml"))``: controller, diagnostics, plant) and
a stand-in covering every operation cemit supports, each with gcc and clang, in double and
float, with ``FLAGS`` (``-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow
-Wdouble-promotion -Werror``), plus gcc ``-fsanitize=address,undefined`` builds. A small
driver (printed here) reads samples as doubles on stdin, converts them to ``<prefix>_real``,
calls the core functions and writes the outputs back as doubles.

* double builds vs CasADi's own evaluation (``f.map(n)``, its SX virtual machine):
  **bit-identical** (same bits; NaN where NaN) on 10,000 states of the 5.1 model and on the
  stand-in at 10,000 random points and at special values (0, -0, +-inf, NaN, huge, tiny);
* float builds vs CasADi in double: relative error ``|a-b| / max(|b|, 1e-6 max|b|)``
  (:func:`regfb_codegen.testing.relative_error`, ``max|b|`` over the samples of one output
  entry) over the 10,000 states of :func:`regfb_codegen.testing.sample_inputs`, measured per
  output entry and checked against :data:`FLOAT_BOUNDS` (the measurement, with margin);
* the float objects reference only the ``f`` functions of libm (``nm``) and, on x86-64,
  contain no double-precision instruction (``objdump``).

Measured float errors (gcc 12 and clang 14 -O2, x86-64, glibc 2.36; both compilers give the
same values): :data:`FLOAT_MEASURED`, e.g. tau[0] 1.8e-3, tau[1] 6.0e-3, theta_hat_dot <=
1.7e-3 (median over the states 1.6e-7 / 3.7e-7, 99.9 % below 5e-4). The inputs are rounded to
float first and that alone, evaluated in double, already gives 9.8e-4 / 8.3e-4 for tau: the
maxima sit where the potentials' high powers (up to N^2 = 16) and the near-singular inverse of
(53) amplify any rounding (|tau| up to 9e4 there, so the floor 1e-6 max|tau| is 0.09 N m). The
weight factor w shows 0.22 only because it is ~2.6e-7 at the band edge, below the floor 1e-6:
its absolute error is 2.2e-7, two float ulps of 1.
"""

from __future__ import annotations

import concurrent.futures
import os
import platform
import re
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from regfb_codegen import build, load_spec, testing
from regfb_codegen.emit import cemit, codegen, pyemit
from regfb_codegen.emit.codegen import prepare_function
from regfb_codegen.errors import GenerationError
from regfb_codegen.model import GENERATED_FUNCTIONS

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SPEC = REPO / "specs" / "paper_5_1_singularity.yaml"
N_SAMPLES = 10_000
FLAGS = (
    "-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion -Werror -O2".split()
)
SANITIZE = "-std=c99 -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined".split() + [
    "-fno-sanitize-recover=all"
]
COMPILERS = ("gcc", "clang")
PRECISIONS = ("double", "float")

#: Max float-vs-double relative error per output entry of the 5.1 functions over the 10,000
#: states of ``testing.sample_inputs(model, name, 10_000, seed=7)`` (metric in the module
#: docstring), measured with gcc 12 and clang 14 -O2 on x86-64 with glibc 2.36.
FLOAT_MEASURED: dict[str, float] = {
    "controller.tau[0]": 0.0018,
    "controller.tau[1]": 0.00597,
    "controller.theta_hat_dot[0]": 0.000407,
    "controller.theta_hat_dot[1]": 0.000669,
    "controller.theta_hat_dot[2]": 0.000677,
    "controller.theta_hat_dot[3]": 0.00173,
    "diagnostics.x[0]": 0.00181,
    "diagnostics.x[1]": 0.000301,
    "diagnostics.x_d[0]": 1.25e-06,
    "diagnostics.x_d[1]": 4.5e-06,
    "diagnostics.x_d_nominal[0]": 3.99e-07,
    "diagnostics.x_d_nominal[1]": 1.69e-06,
    "diagnostics.w[0]": 0.218,
    "diagnostics.de_x[0]": 0.00421,
    "diagnostics.de_x[1]": 0.00201,
    "diagnostics.de_r[0]": 0.0,
    "diagnostics.de_r[1]": 0.00265,
    "diagnostics.s[0]": 0.00123,
    "diagnostics.s[1]": 0.00222,
    "diagnostics.qd_r[0]": 0.00086,
    "diagnostics.qd_r[1]": 0.00265,
    "diagnostics.V[0]": 0.000265,
    "diagnostics.Vdot[0]": 0.000295,
    "diagnostics.r_active[0]": 0.0,
    "diagnostics.x_active[0]": 0.0,
    "diagnostics.det_B[0]": 0.000133,
    "plant.qdd[0]": 0.000566,
    "plant.qdd[1]": 0.000396,
}

#: Bounds the float builds must meet: twice the measurement plus 1e-6 (another libm or
#: compiler rounds differently; a regression check of these states, not a proof). The 0/1
#: flags and the structurally zero de_r[0] must match exactly (bound 1e-6 < any flip).
FLOAT_BOUND: dict[str, float] = {k: 2.0 * v + 1e-6 for k, v in FLOAT_MEASURED.items()}


# --------------------------------------------------------------------------------------------
# the stand-in covering every operation


def all_ops_function(name: str = "ops") -> ca.Function:
    """x[2], y[2] -> z[K]: one or more entries per supported operation (and edge constants)."""
    x = ca.SX.sym("x", 2)
    y = ca.SX.sym("y", 2)
    a, b = x[0], x[1]
    c, d = y[0], y[1]
    terms = [
        a + b, a - b, a * b, a / (b * b + 0.5), a / b, -a, a**2, a + a, 1 / (c + 3.5), 1 / a,
        ca.sqrt(ca.fabs(a)), ca.sqrt(a), ca.exp(a), ca.expm1(c), ca.log(b * b + 0.1), ca.log(a),
        ca.log1p(ca.fabs(d)), ca.power(ca.fabs(a) + 0.1, b), ca.power(a, b),
        ca.constpow(ca.fabs(a), 2.5), ca.constpow(b, 3), ca.constpow(a, 16), ca.sin(a),
        ca.cos(b), ca.tan(a / 2), ca.asin(ca.tanh(a)), ca.acos(ca.tanh(b)), ca.atan(a),
        ca.atan2(a, b), ca.sinh(a), ca.cosh(b), ca.tanh(c), ca.asinh(d), ca.acosh(1 + a * a),
        ca.atanh(0.9 * ca.tanh(b)), ca.fabs(c), ca.floor(a), ca.ceil(b), ca.fmod(a, b),
        ca.remainder(c, d), ca.copysign(a, b), ca.hypot(a, b), ca.erf(c), ca.sign(a),
        ca.fmin(a, b), ca.fmax(c, d), ca.fmin(a, ca.inf), ca.fmax(b, -ca.inf),
        ca.if_else(a < b, c, d), a <= b, ca.floor(a) == ca.floor(b),
        ca.floor(c) != ca.floor(d), ca.logic_not(a < 0), ca.logic_not(c),
        ca.logic_and(a > 0, b > 0), ca.logic_and(c, d), ca.logic_or(c > 0, d > 0),
        ca.logic_or(a, b), ca.if_else(c, a, 0),
        # constants: exact double, rounding to float, overflow/underflow of float, +-inf, -0
        a * 0.1, a + 1e300, b * -1e300, a * 1e-300, b - 1e-45, c * 3.4028235677973366e38 * (1 - 2**-40),
        c + ca.inf, d - ca.inf, a * -0.0, 16777217.0 - a,
    ]  # fmt: skip
    return ca.Function(name, [x, y], [ca.vertcat(*terms)], ["x", "y"], ["z"])


def assign_function() -> cemit.CFunction:
    """``z = [sin(x1), sin(x1), 0]`` with an OP_ASSIGN (no SX construction emits it reliably):
    a decoded function whose instruction list is replaced by a hand-made one."""
    x = ca.SX.sym("x", 2)
    fn = cemit.decode(ca.Function("f", [x], [ca.vertcat(x[1], x[1], 0)], ["x"], ["z"]), "asg")
    fn.instructions = [
        ("INPUT", (0, 1), (0,), 0.0),
        ("SIN", (0,), (1,), 0.0),
        ("ASSIGN", (1,), (2,), 0.0),
        ("OUTPUT", (2,), (0, 0), 0.0),
        ("OUTPUT", (1,), (0, 1), 0.0),
    ]  # z[2] has no OUTPUT instruction: written as 0
    fn.sz_w = 3
    return fn


# --------------------------------------------------------------------------------------------
# building


def driver_source(prefix: str, fns: list[cemit.CFunction], header: str) -> str:
    """``driver K < in.bin > out.bin``: function K on rows of doubles (inputs, then outputs)."""
    R = f"{prefix}_real"
    lines = [
        "#include <stdio.h>",
        "#include <stdlib.h>",
        "#include <string.h>",
        f'#include "{header}"',
        "",
    ]
    for k, fn in enumerate(fns):
        lines.append(f"static void run_{k}(const double* in, double* out) {{")
        decl = [f"  {R} a{i}[{max(n, 1)}];" for i, n in enumerate(fn.in_numel)]
        decl += [f"  {R} r{i}[{max(n, 1)}];" for i, n in enumerate(fn.out_numel)]
        lines += decl + ["  int32_t k;"]
        off = 0
        for i, n in enumerate(fn.in_numel):
            lines.append(f"  for (k = 0; k < {n}; ++k) a{i}[k] = ({R})in[{off} + k];")
            off += n
        args = [f"a{i}" for i in range(len(fn.in_numel))]
        args += [f"r{i}" for i in range(len(fn.out_numel))]
        lines.append(f"  if ({fn.name}({', '.join(args)}) != 0) exit(3);")
        off = 0
        for i, n in enumerate(fn.out_numel):
            lines.append(f"  for (k = 0; k < {n}; ++k) out[{off} + k] = (double)r{i}[k];")
            off += n
        lines.append("}")
    n_in = [sum(fn.in_numel) for fn in fns]
    n_out = [sum(fn.out_numel) for fn in fns]
    lines += [
        "",
        "int main(int argc, char** argv) {",
        f"  static const int32_t n_in[{len(fns)}] = {{{', '.join(map(str, n_in))}}};",
        f"  static const int32_t n_out[{len(fns)}] = {{{', '.join(map(str, n_out))}}};",
        f"  double in[{max(n_in)}];",
        f"  double out[{max(n_out)}];",
        "  int32_t which;",
        "  if (argc != 2) return 2;",
        "  which = (int32_t)atoi(argv[1]);",
        f"  if (which < 0 || which >= {len(fns)}) return 2;",
        "  while (fread(in, sizeof(double), (size_t)n_in[which], stdin) == (size_t)n_in[which]) {",
        "    memset(out, 0, sizeof out);",
        "    switch (which) {",
    ]
    lines += [f"      case {k}: run_{k}(in, out); break;" for k in range(len(fns))]
    lines += [
        "      default: return 2;",
        "    }",
        "    if (fwrite(out, sizeof(double), (size_t)n_out[which], stdout)",
        "        != (size_t)n_out[which]) return 4;",
        "  }",
        "  return 0;",
        "}",
    ]
    return "\n".join(lines) + "\n"


class Build:
    """One compiled configuration: the core object and the driver executable."""

    def __init__(self, folder: Path, cc: str, precision: str, flags: list[str], prefix: str):
        self.folder, self.cc, self.precision, self.flags = folder, cc, precision, flags
        self.macro = [
            f"-D{prefix.upper()}_{'SINGLE' if precision == 'float' else 'DOUBLE'}_PRECISION"
        ]
        tag = f"{cc}-{precision}" + ("-san" if "-fsanitize=address,undefined" in flags else "")
        self.obj = folder / f"core-{tag}.o"
        self.exe = folder / f"driver-{tag}"
        self.log = ""
        self.ok = False

    def commands(self, core_c: str, extra_c: list[str]) -> list[list[str]]:
        base = [self.cc, *self.flags, *self.macro]
        cmds = [[*base, "-c", core_c, "-o", str(self.obj)]]
        objs = [str(self.obj)]
        for src in extra_c:
            obj = str(self.obj).replace("core-", Path(src).stem + "-")
            cmds.append([*base, "-c", src, "-o", obj])
            objs.append(obj)
        cmds.append([*base, *objs, "-o", str(self.exe), "-lm"])
        return cmds

    def run(self, which: int, rows: np.ndarray, n_out: int) -> np.ndarray:
        data = np.ascontiguousarray(rows, dtype="<f8").tobytes()
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=0", UBSAN_OPTIONS="print_stacktrace=1")
        proc = subprocess.run(
            [str(self.exe), str(which)], input=data, capture_output=True, env=env, timeout=120
        )
        assert proc.returncode == 0, proc.stderr.decode(errors="replace")[-3000:]
        assert proc.stderr == b"", proc.stderr.decode(errors="replace")[-3000:]
        return np.frombuffer(proc.stdout, dtype="<f8").reshape(rows.shape[0], n_out)


def _run_all(jobs: list[tuple[Build, list[list[str]]]], cwd: Path) -> None:
    def one(job):
        b, cmds = job
        out = []
        for cmd in cmds:
            proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
            out.append(proc.stdout + proc.stderr)
            if proc.returncode != 0:
                b.log = "\n".join([" ".join(cmd), *out])
                return
        b.log = "".join(out)
        b.ok = True

    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 4) as pool:
        list(pool.map(one, jobs))


class Suite:
    """A core (.c/.h) with its driver, built in every configuration."""

    def __init__(self, folder: Path, prefix: str, fns: list[cemit.CFunction], functions: dict):
        self.folder, self.prefix, self.fns, self.functions = folder, prefix, fns, functions
        folder.mkdir(parents=True, exist_ok=True)
        self.source, self.header = cemit.emit(fns, prefix=prefix)
        (folder / f"{prefix}_core.c").write_text(self.source)
        (folder / f"{prefix}_core.h").write_text(self.header)
        (folder / "driver.c").write_text(driver_source(prefix, fns, f"{prefix}_core.h"))
        self.builds: dict[tuple[str, str], Build] = {}
        for cc in COMPILERS:
            for p in PRECISIONS:
                self.builds[(cc, p)] = Build(folder, cc, p, FLAGS, prefix)
        for p in PRECISIONS:
            self.builds[("gcc-san", p)] = Build(folder, "gcc", p, SANITIZE, prefix)

    def jobs(self) -> list:
        core = f"{self.prefix}_core.c"
        return [(b, b.commands(core, ["driver.c"])) for b in self.builds.values()]

    def get(self, key: tuple[str, str]) -> Build:
        b = self.builds[key]
        assert b.ok, b.log
        return b

    def evaluate(self, key: tuple[str, str], k: int, inputs: list[np.ndarray]) -> np.ndarray:
        fn = self.fns[k]
        rows = np.hstack([np.reshape(v, (v.shape[0], -1)) for v in inputs])
        return self.get(key).run(k, rows, sum(fn.out_numel))


def reference(f: ca.Function, inputs: list[np.ndarray]) -> np.ndarray:
    """CasADi's own evaluation (its SX virtual machine), rows of dense outputs."""
    n = inputs[0].shape[0]
    out = f.map(n).call([ca.DM(np.ascontiguousarray(v.T)) for v in inputs])
    return np.hstack([np.asarray(ca.densify(o)).T.reshape(n, -1) for o in out])


def assert_same_bits(got: np.ndarray, ref: np.ndarray, what: str) -> None:
    got = np.ascontiguousarray(got, dtype=np.float64)
    ref = np.ascontiguousarray(ref, dtype=np.float64)
    nan = np.isnan(ref)
    assert np.array_equal(np.isnan(got), nan), f"{what}: NaN pattern differs"
    bad = (got.view(np.uint64) != ref.view(np.uint64)) & ~nan
    if bad.any():
        i, j = np.argwhere(bad)[0]
        pytest.fail(
            f"{what}: {bad.sum()} values differ, first [{i}, {j}]: {got[i, j]!r} vs {ref[i, j]!r}"
        )


@pytest.fixture(scope="module")
def p51_model():
    return build(load_spec(SPEC))


@pytest.fixture(scope="module")
def suites(tmp_path_factory, p51_model):
    """Both suites and the generated public wrapper, every configuration compiled in parallel."""
    root = tmp_path_factory.mktemp("cemit")
    p51 = {
        n: prepare_function(p51_model.functions[n], f"p51_core_{n}") for n in GENERATED_FUNCTIONS
    }
    p51_fns = [cemit.decode(f, f.name()) for f in p51.values()]
    ops = {"ops": all_ops_function()}
    ops_fns = [cemit.decode(ops["ops"], "ops_core"), assign_function()]
    s51 = Suite(root / "p51", "p51", p51_fns, p51)
    sops = Suite(root / "ops", "ops", ops_fns, ops)
    # the generated folder of the real spec: public wrapper + core, compile only
    gen = root / "generated"
    gen.mkdir()
    files = codegen.render(p51_model)
    prefix = p51_model.spec.codegen.prefix
    for name in (f"{prefix}.c", f"{prefix}.h", f"{prefix}_core.c", f"{prefix}_core.h",
                 "example_main.c"):  # fmt: skip
        (gen / name).write_bytes(files[name])
    wrapper = {}
    for cc in COMPILERS:
        for p in PRECISIONS:
            b = Build(gen, cc, p, FLAGS, prefix)
            b.exe = gen / f"lib-{cc}-{p}.so"
            base = [cc, *FLAGS, *b.macro, "-fPIC"]
            wrapper[(cc, p)] = (
                b,
                [
                    [*base, "-c", f"{prefix}_core.c", "-o", str(b.obj)],
                    [*base, "-c", f"{prefix}.c", "-o", str(gen / f"api-{cc}-{p}.o")],
                    [*base, "-c", "example_main.c", "-o", str(gen / f"example-{cc}-{p}.o")],
                    [
                        *base,
                        "-shared",
                        str(b.obj),
                        str(gen / f"api-{cc}-{p}.o"),
                        "-o",
                        str(b.exe),
                        "-lm",
                    ],
                ],
            )
    for cc in COMPILERS:
        assert shutil.which(cc), f"{cc} not installed (.ci/run installs it)"
    _run_all(s51.jobs(), s51.folder)
    _run_all(sops.jobs(), sops.folder)
    _run_all(list(wrapper.values()), gen)
    return {"p51": s51, "ops": sops, "wrapper": {k: b for k, (b, _) in wrapper.items()}}


@pytest.fixture(scope="module")
def p51_samples(p51_model):
    return {
        name: testing.sample_inputs(p51_model, name, N_SAMPLES, seed=7)
        for name in GENERATED_FUNCTIONS
    }


# --------------------------------------------------------------------------------------------
# literals and emitted text


def test_double_literals_are_exact():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, 200),
                             [0.1, 1 / 3, 5e-324, 1.7976931348623157e308, 2.0, -0.0]])  # fmt: skip
    for v in values:
        text = cemit.double_literal(v)
        assert float(text) == v and re.fullmatch(r"-?[0-9.]+(e[+-]\d+)?", text)
    assert cemit.double_literal(np.inf) == "HUGE_VAL"
    assert cemit.double_literal(-np.inf) == "-HUGE_VAL"
    assert cemit.double_literal(np.nan) == "(double)NAN"


def test_float_literals_round_trip_as_float():
    rng = np.random.default_rng(1)
    values = rng.normal(size=2000) * 10.0 ** rng.integers(-44, 38, 2000)
    for v in values:
        text = cemit.float_literal(v)
        assert text.endswith("f") and re.fullmatch(r"-?[0-9.]+(e[+-]\d+)?f", text), text
        assert np.float32(float(text[:-1])) == np.float32(v), (v, text)
        assert len(text) <= len(f"{np.float32(v)!s}") + 3  # shortest (numpy's) or close
    cases = {
        0.1: "0.1f", 2.0: "2.0f", -2.5: "-2.5f", 16777217.0: "16777216.0f", 1e-300: "0.0f",
        -1e-300: "-0.0f", 1e-45: "1e-45f", 3.4028234663852886e38: "3.4028235e+38f",  # FLT_MAX
        3.4028235677973366e38 * (1 - 2**-40): "3.4028235e+38f",  # rounds down to FLT_MAX
        3.4028235677973366e38: "HUGE_VALF",  # FLT_MAX + half an ulp: ties to even, inf
        1e39: "HUGE_VALF", -1e300: "-HUGE_VALF", np.inf: "HUGE_VALF", -np.inf: "-HUGE_VALF",
        np.nan: "NAN", -0.0: "-0.0f",
    }  # fmt: skip
    for v, text in cases.items():
        assert cemit.float_literal(v) == text, (v, cemit.float_literal(v))
    assert cemit.real_literal(0.1, "ab") == "AB_REAL_C(0.1, 0.1f)"


def test_every_supported_op_is_covered():
    f = all_ops_function()
    ops = {f.instruction_id(k) for k in range(f.n_instructions())}
    ops |= {ca.OP_ASSIGN}  # covered by assign_function
    missing = cemit.SUPPORTED_OPS - ops
    assert not missing, sorted(pyemit.op_name(op) for op in missing)
    assert cemit.SUPPORTED_OPS == pyemit.SUPPORTED_OPS


def test_emitted_text(suites):
    s = suites["p51"]
    src, hdr = s.source, s.header
    assert (src, hdr) == cemit.emit(s.fns, prefix="p51")  # deterministic
    assert "int32_t p51_core_controller(\n    const p51_real q[2]," in hdr
    sz_w = s.functions["controller"].sz_w()  # the work size CasADi allocates
    assert f"#define P51_CORE_CONTROLLER_SZ_W {sz_w}" in hdr
    assert re.search(r"^  p51_real w_\[P51_CORE_CONTROLLER_SZ_W\];$", src, re.M)
    assert not re.search(
        r"\b(malloc|calloc|realloc|free|static|long)\b", src.split("#endif", 2)[-1]
    )
    body = "\n".join(line for line in src.splitlines() if line.startswith("  w_["))
    # every literal is a REAL_C pair; no bare floating constant anywhere in the bodies
    bare = re.sub(r"P51_REAL_C\([^()]*\)", "", body)
    assert not re.search(r"(?<![\w\[])\d+\.\d*|\d+e[+-]?\d+", bare), bare[:400]
    assert not re.search(r"\bcasadi_\w+", src + hdr)  # no CasADi runtime, types or helpers


def test_preprocessed_float_source_has_no_double_literal(suites):
    s = suites["ops"]
    proc = subprocess.run(
        ["gcc", "-std=c99", "-E", "-P", "-DOPS_SINGLE_PRECISION", "ops_core.c"],
        cwd=s.folder, capture_output=True, text=True, check=True,
    )  # fmt: skip
    code = proc.stdout[proc.stdout.index("int32_t ops_core(") :]
    literals = re.findall(r"(?<![\w.])(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?[fF]?(?![\w.])", code)
    floats = [x for x in literals if re.search(r"[.eE]", x)]
    assert floats and all(x.endswith(("f", "F")) for x in floats), [
        x for x in floats if x[-1] != "f"
    ]
    assert "sinf (" in code or "sinf(" in code


# --------------------------------------------------------------------------------------------
# compilation


@pytest.mark.parametrize("suite", ["p51", "ops", "wrapper"])
def test_compiles_warning_free(suites, suite):
    builds = suites[suite].builds.values() if suite != "wrapper" else suites["wrapper"].values()
    for b in builds:
        assert b.ok, b.log
        assert "warning" not in b.log.lower(), b.log
        assert b.exe.is_file()


_DOUBLE_NAMES = {d for _, d, _, _ in cemit.MATH_FUNCTIONS.values()} | {"sincos", "fmin", "fmax"}
_FLOAT_NAMES = {fl for _, _, fl, _ in cemit.MATH_FUNCTIONS.values()} | {"sincosf"}


def _undefined(obj: Path) -> set[str]:
    out = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True)
    return {line.split()[-1].split("@")[0] for line in out.stdout.splitlines() if line.strip()}


@pytest.mark.parametrize("cc", COMPILERS)
def test_float_objects_are_single_precision(suites, cc):
    ops = suites["ops"]
    dbl = _undefined(ops.get((cc, "double")).obj)
    assert {"sin", "pow", "atan2", "erf"} <= dbl  # the check sees double math when it is there
    for suite in ("ops", "p51"):
        syms = _undefined(suites[suite].get((cc, "float")).obj)
        libm = syms - {"__stack_chk_fail"}
        assert not libm & _DOUBLE_NAMES, sorted(libm & _DOUBLE_NAMES)
        assert libm <= _FLOAT_NAMES, sorted(libm - _FLOAT_NAMES)
    assert {"sinf", "powf", "atan2f", "erff"} <= _undefined(ops.get((cc, "float")).obj)
    if platform.machine() in ("x86_64", "AMD64") and shutil.which("objdump"):
        for suite in ("ops", "p51"):
            for precision, expect in (("float", False), ("double", True)):
                obj = suites[suite].get((cc, precision)).obj
                dis = subprocess.run(
                    ["objdump", "-d", "--no-show-raw-insn", str(obj)],
                    capture_output=True, text=True, check=True,
                ).stdout  # fmt: skip
                mnemonics = {
                    p[1].split()[0]
                    for line in dis.splitlines()
                    if len(p := line.split("\t")) >= 2 and p[1].split()
                }
                # double arithmetic and conversions (movsd/movapd only move bits: clang moves
                # pairs of floats with movsd)
                double_ops = {
                    m
                    for m in mnemonics
                    if re.search(r"(sd|pd)$|2sd|2pd|sd2|pd2", m) and not m.startswith("mov")
                }
                if expect:
                    assert double_ops
                else:
                    assert not double_ops, (suite, sorted(double_ops))


# --------------------------------------------------------------------------------------------
# numerics: double bit-identical to CasADi


@pytest.mark.parametrize("cc", COMPILERS)
def test_p51_double_bit_identical_to_casadi(suites, p51_model, p51_samples, cc):
    s = suites["p51"]
    for k, name in enumerate(GENERATED_FUNCTIONS):
        inputs = p51_samples[name]
        ref = reference(p51_model.functions[name], inputs)
        assert np.isfinite(ref).all()
        got = s.evaluate((cc, "double"), k, inputs)
        assert_same_bits(got, ref, f"{cc} {name}")


def _ops_inputs(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.uniform(-3.0, 3.0, (n, 2))
        mask = rng.random(v.shape) < 0.05
        v[mask] = np.round(v[mask])  # exact integers and zeros: ties of floor, eq, fmin, sign
        out.append(v)
    return out


SPECIAL = [0.0, -0.0, 1.0, -1.0, 2.0, -3.0, 0.5, np.inf, -np.inf, np.nan, 1e308, -1e308, 5e-324]


def _special_inputs() -> list[np.ndarray]:
    grid = np.array(np.meshgrid(SPECIAL, SPECIAL, [0.0, -np.inf, np.nan, -0.0], [-0.0, 2.0]))
    grid = grid.reshape(4, -1).T
    return [np.ascontiguousarray(grid[:, :2]), np.ascontiguousarray(grid[:, 2:])]


@pytest.mark.parametrize("cc", COMPILERS)
def test_ops_double_bit_identical_to_casadi(suites, cc):
    s = suites["ops"]
    f = s.functions["ops"]
    for what, inputs in (("random", _ops_inputs(N_SAMPLES, 3)), ("special", _special_inputs())):
        ref = reference(f, inputs)
        got = s.evaluate((cc, "double"), 0, inputs)
        if what == "random":
            assert np.isnan(ref).any() and np.isinf(ref).any()  # the IEEE cases are exercised
        assert_same_bits(got, ref, f"{cc} ops {what}")


def test_assign_and_unwritten_outputs(suites):
    for key in (("gcc", "double"), ("clang", "float"), ("gcc-san", "double")):
        got = suites["ops"].evaluate(key, 1, [np.array([[0.5, 0.25], [1.0, -2.0]])])
        expect = np.array([[np.sin(0.25)] * 2 + [0.0], [np.sin(-2.0)] * 2 + [0.0]])
        np.testing.assert_allclose(got, expect, rtol=1e-7 if key[1] == "float" else 0)


def test_float_constants_overflow_to_huge_valf(suites):
    """In float, 1e300 is HUGE_VALF (inf), 1e-300 is 0, 3.4028235677973366e38 is FLT_MAX."""
    s = suites["ops"]
    f = s.functions["ops"]
    x = [np.array([[1.0, 2.0]]), np.array([[1.0, 0.5]])]
    got = s.evaluate(("gcc", "float"), 0, x)[0]
    ref = reference(f, x)[0]
    tail = slice(len(ref) - 10, len(ref))
    g, r = got[tail], ref[tail]
    assert r[1] == 1e300 and g[1] == np.inf  # a + 1e300
    assert g[2] == -np.inf  # b * -1e300
    assert g[3] == 0.0 and r[3] > 0  # a * 1e-300
    assert g[4] == np.float32(2.0 - np.float32(1e-45))
    assert g[5] == float(np.finfo(np.float32).max)
    assert g[6] == np.inf and g[7] == -np.inf
    assert g[8] == 0.0  # a * -0.0 (CasADi folds it to the constant 0)
    assert g[9] == np.float32(16777216.0) - 1.0


# --------------------------------------------------------------------------------------------
# numerics: float within the measured bound


def _float_errors(suites, p51_model, p51_samples, cc: str) -> dict[str, list[float]]:
    s = suites["p51"]
    result = {}
    for k, name in enumerate(GENERATED_FUNCTIONS):
        f = p51_model.functions[name]
        inputs = p51_samples[name]
        ref = reference(f, inputs)
        got = s.evaluate((cc, "float"), k, inputs)
        assert np.isfinite(got).all()
        col = 0
        for o in range(f.n_out()):
            for e in range(f.numel_out(o)):
                err = testing.relative_error(got[:, col], ref[:, col])
                result[f"{name}.{f.name_out(o)}[{e}]"] = float(err.max())
                col += 1
    return result


@pytest.mark.parametrize("cc", COMPILERS)
def test_p51_float_within_measured_bound(suites, p51_model, p51_samples, cc):
    errors = _float_errors(suites, p51_model, p51_samples, cc)
    print(f"\nfloat build ({cc}) vs CasADi double, max relative error per output entry:")
    for key, value in errors.items():
        print(f"  {key:28s} {value:.3g}")
    for key, value in errors.items():
        assert value <= FLOAT_BOUND[key], (key, value, FLOAT_BOUND[key])
    assert set(errors) == set(FLOAT_BOUND)


# --------------------------------------------------------------------------------------------
# sanitizers


@pytest.mark.parametrize("precision", PRECISIONS)
def test_p51_sanitizers_clean(suites, p51_model, p51_samples, precision):
    s = suites["p51"]
    syms = subprocess.run(
        ["nm", str(s.get(("gcc-san", precision)).exe)], capture_output=True, text=True, check=True
    ).stdout
    assert "__asan_init" in syms and "__ubsan_handle" in syms  # really instrumented
    for k, name in enumerate(GENERATED_FUNCTIONS):
        got = s.evaluate(("gcc-san", precision), k, p51_samples[name])  # asserts empty stderr
        if precision == "double":
            assert_same_bits(got, reference(p51_model.functions[name], p51_samples[name]), name)
    got = suites["ops"].evaluate(("gcc-san", precision), 0, _ops_inputs(2000, 5))
    assert got.shape == (2000, suites["ops"].fns[0].out_numel[0])


# --------------------------------------------------------------------------------------------
# errors


def test_rejects_what_it_cannot_print():
    x = ca.SX.sym("x")
    with pytest.raises(GenerationError, match="OP_ERFINV"):
        cemit.emit([ca.Function("f", [x], [ca.erfinv(x)])], prefix="p")
    mx = ca.MX.sym("x")
    with pytest.raises(GenerationError, match="SX function"):
        cemit.emit([ca.Function("f", [mx], [mx * 2])], prefix="p")
    for bad in ("sin", "int", "int32_t", "y0", "NAN", "w_", "w3"):
        with pytest.raises(GenerationError):
            cemit.emit([ca.Function("f", [x], [x * 2], [bad], ["y"])], prefix="p")
    with pytest.raises(GenerationError, match="twice"):
        cemit.emit([ca.Function("f", [x, ca.SX.sym("X")], [x], ["v", "V"], ["y"])], prefix="p")
    with pytest.raises(GenerationError, match="real"):
        cemit.emit([ca.Function("f", [x], [x])], prefix="p", real="half")
    with pytest.raises(GenerationError, match="prefix"):
        cemit.emit([ca.Function("f", [x], [x])], prefix="1p")
    src, hdr = cemit.emit([ca.Function("f", [x], [x])], prefix="p", real="float")
    assert "#define P_SINGLE_PRECISION" in hdr


def test_unused_inputs_and_constant_outputs_compile(tmp_path):
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    f = ca.Function("g", [x, y], [ca.vertcat(3.0, x[0]), ca.SX(2, 1)], ["x", "y"], ["a", "b"])
    src, hdr = cemit.emit({"g": f}, prefix="q")
    assert "(void)y;" in src
    (tmp_path / "q_core.c").write_text(src)
    (tmp_path / "q_core.h").write_text(hdr)
    for cc in COMPILERS:
        for macro in ("-DQ_SINGLE_PRECISION", "-DQ_DOUBLE_PRECISION"):
            proc = subprocess.run(
                [cc, *FLAGS, macro, "-c", "q_core.c", "-o", os.devnull],
                cwd=tmp_path, capture_output=True, text=True,
            )  # fmt: skip
            assert proc.returncode == 0 and not proc.stderr, proc.stderr
    proc = subprocess.run(
        ["gcc", *FLAGS, "-DQ_SINGLE_PRECISION", "-DQ_DOUBLE_PRECISION", "-c", "q_core.c"],
        cwd=tmp_path, capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode != 0 and "at most one" in proc.stderr
