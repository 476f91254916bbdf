"""Generated folders are byte-identical on every machine (regfb_codegen.core.reproducible,
regfb_codegen.core.reference, regfb_codegen.emit.provenance).

Independent sources: mpmath (a second arbitrary-precision library, not MPFR) for the correct
rounding, NumPy/LAPACK and CasADi's own evaluation for the linear algebra and the reference
evaluator (equal to rounding), exact rational sums for fsum; and the generator itself run in
subprocesses under two OpenBLAS kernels, NumPy without its AVX2/FMA loops and glibc without its
FMA variants.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import random
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import casadi as ca
import mpmath
import numpy as np
import pytest

from regfb_codegen.core import reproducible as crm
from regfb_codegen.core.reference import ReferenceFunction, evaluate
from regfb_codegen.emit.provenance import environment_record, manifests_equivalent
from regfb_codegen.load import load_spec
from regfb_codegen.model.build import build
from regfb_codegen.testing import sample_inputs

ROOT = Path(__file__).resolve().parents[1]

#: The environments whose generated folders must be byte-identical: OpenBLAS's Haswell kernel;
#: the Prescott kernel with NumPy's AVX2/FMA dispatch and glibc's AVX/AVX2/FMA libm variants off.
ENV_A = {"OPENBLAS_CORETYPE": "Haswell"}
ENV_B = {"OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
         "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"}


def _mp_round(fun, *args) -> float:
    with mpmath.workprec(300):
        return float(fun(*(mpmath.mpf(a) for a in args)))


@pytest.mark.parametrize("name,mp,lo,hi", [
    ("SIN", mpmath.sin, -20.0, 20.0), ("COS", mpmath.cos, -20.0, 20.0),
    ("EXP", mpmath.exp, -30.0, 30.0), ("LOG", mpmath.log, 1e-6, 1e6),
    ("ATAN", mpmath.atan, -50.0, 50.0), ("TANH", mpmath.tanh, -5.0, 5.0),
])
def test_correctly_rounded_unary_equals_mpmath(name, mp, lo, hi):
    rng = random.Random(7)
    xs = [rng.uniform(lo, hi) for _ in range(1500)]
    bad = [x for x in xs if crm.correctly_rounded(name, x) != _mp_round(mp, x)]
    assert not bad, f"{name}: {len(bad)} of {len(xs)} not correctly rounded, e.g. {bad[:3]}"


def test_correctly_rounded_binary_equals_mpmath():
    rng = random.Random(8)
    for _ in range(1000):
        x, y = rng.uniform(0.01, 5.0), rng.uniform(-6.0, 6.0)
        assert crm.correctly_rounded("POW", x, y) == _mp_round(mpmath.power, x, y)
        a, b = rng.uniform(-3, 3), rng.uniform(-3, 3)
        assert crm.correctly_rounded("ATAN2", a, b) == _mp_round(mpmath.atan2, a, b)


def test_correctly_rounded_special_values_are_c99():
    cr = crm.correctly_rounded
    assert cr("LOG", 0.0) == -math.inf and math.isnan(cr("LOG", -1.0))
    assert cr("POW", 0.0, -1.0) == math.inf and cr("POW", math.nan, 0.0) == 1.0
    assert math.isnan(cr("POW", -8.0, 1.0 / 3.0)) and cr("POW", -2.0, 3.0) == -8.0
    assert cr("EXP", 1000.0) == math.inf and cr("EXP", -1000.0) == 0.0
    assert math.isnan(cr("SIN", math.inf)) and math.isnan(cr("COS", math.nan))
    assert cr("EXP", -745.0) == math.exp(-745.0)  # subnormal result, rounded as IEEE does
    with pytest.raises(ValueError):
        crm.log(-1.0)
    with pytest.raises(OverflowError):
        crm.exp(1000.0)


def test_dot_is_the_correctly_rounded_exact_sum():
    rng = random.Random(3)
    for _ in range(200):
        a = [rng.uniform(-1, 1) * 10 ** rng.randint(-8, 8) for _ in range(9)]
        b = [rng.uniform(-1, 1) * 10 ** rng.randint(-8, 8) for _ in range(9)]
        exact = sum((Fraction(x) * Fraction(y) for x, y in zip(a, b, strict=True)), Fraction(0))
        # the products are rounded once each, then summed exactly: within 9 ulps of the products
        assert abs(Fraction(crm.dot(a, b)) - exact) <= sum(
            abs(Fraction(x) * Fraction(y)) for x, y in zip(a, b, strict=True)) * Fraction(2) ** -50
    assert crm.dot([1e16, 1.0, -1e16], [1.0, 1.0, 1.0]) == 1.0  # left to right gives 0.0


def test_linear_algebra_agrees_with_lapack():
    rng = np.random.default_rng(0)
    for k in (1, 2, 3, 6, 7):
        A = rng.standard_normal((k, k)) + k * np.eye(k)
        b = rng.standard_normal(k)
        B = rng.standard_normal((k, 3))
        np.testing.assert_allclose(crm.solve(A, b), np.linalg.solve(A, b), rtol=1e-12)
        np.testing.assert_allclose(crm.solve(A, B), np.linalg.solve(A, B), rtol=1e-12)
        np.testing.assert_allclose(crm.matmul(A, B), A @ B, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(crm.matvec(A, b), A @ b, rtol=1e-13, atol=1e-15)
    with pytest.raises(np.linalg.LinAlgError):
        crm.solve(np.zeros((2, 2)), np.ones(2))
    W = rng.standard_normal((60, 5))
    W = np.hstack([W[:, :2], W[:, :1] - 2 * W[:, 1:2], W[:, 2:], 0.5 * W[:, 3:4]])
    keep = crm.independent_columns(W, 1e-9 * 60)
    assert keep == [0, 1, 3, 4, 5]  # column 2 = c0 - 2 c1 and column 6 = 0.5 c4 are dependent
    coef = crm.lstsq(W[:, keep], W[:, [2, 6]])
    ref, *_ = np.linalg.lstsq(W[:, keep], W[:, [2, 6]], rcond=None)
    np.testing.assert_allclose(coef, ref, atol=1e-12)
    np.testing.assert_allclose(coef[:, 0], [1, -2, 0, 0, 0], atol=1e-12)
    x = np.linspace(-2, 2, 41)
    np.testing.assert_allclose(crm.ipow(x, 7), x ** 7, rtol=1e-15)
    assert crm.ipow(np.array([3.0, -2.0]), 7).tolist() == [2187.0, -128.0]  # exact integers
    assert np.array_equal(crm.ipow(x, 0), np.ones_like(x))
    np.testing.assert_allclose(crm.rows_times(W[:, :3], np.eye(3)[[2, 0, 1]]), W[:, [2, 0, 1]])


@pytest.fixture(scope="module")
def model51():
    return build(load_spec(ROOT / "specs" / "paper_5_1_singularity.yaml"))


def test_reference_evaluator_agrees_with_casadi(model51):
    """Every function of the 5.1 model at 150 samples: equal to CasADi's evaluation within a
    few ulps of each output's scale, NaN in the same places."""
    for name, f in model51.functions.items():
        ins = sample_inputs(model51, name, 150, 5)
        ref = ReferenceFunction(f)(*ins)
        cas = f.map(150)(*[v.T for v in ins])
        cas = cas if isinstance(cas, (list, tuple)) else [cas]
        for k, (r, c) in enumerate(zip(ref, cas, strict=True)):
            rows, cols = f.size1_out(k), f.size2_out(k)
            c = np.array(c).reshape(rows, 150, cols).transpose(1, 2, 0).reshape(150, -1)
            assert np.array_equal(np.isnan(r), np.isnan(c)), (name, k)
            scale = max(float(np.nanmax(np.abs(c))), 1e-300) if c.size else 1.0
            assert np.nanmax(np.abs(r - c), initial=0.0) <= 1e-13 * scale, (name, k)


def test_reference_evaluator_c_semantics():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("sem", [x, y], [ca.fmin(x, y), ca.fmax(x, y), ca.sign(x),
                                     ca.if_else(x, y, 0.0), ca.sqrt(x), ca.log(x), x / y,
                                     ca.fmod(x, y), x ** y, ca.atan2(x, y)])
    cases = [(math.nan, 1.0), (1.0, math.nan), (-0.0, 0.0), (0.0, -0.0), (-1.0, 0.0),
             (0.0, 0.0), (math.inf, -math.inf), (2.5, -1.5), (-8.0, 3.0), (1e300, 1e-300)]
    ref = ReferenceFunction(f)
    for a, b in cases:
        got = [float(v[0, 0]) for v in ref(np.array([[a]]), np.array([[b]]))]
        want = [float(v) for v in f(a, b)]
        for g, w in zip(got, want, strict=True):
            assert (math.isnan(g) and math.isnan(w)) or (g == w and math.copysign(1, g) ==
                                                         math.copysign(1, w)), (a, b, got, want)


def test_evaluate_returns_casadi_shapes(model51):
    q = [0.3, 1.2]
    for got, want in zip(evaluate(model51.functions["kinematics"], q),
                         model51.functions["kinematics"](q), strict=True):
        want = np.array(want)
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-16)


# ------------------------------------------------------------------------- the manifest
def _manifest(**over):
    base = {"generator": "regfb_codegen", "generator_version": "0.1.0", "files": {"a": 1},
            "environment": {"numpy": "2.4.6"}}
    base.update(over)
    return json.dumps(base, indent=2, sort_keys=True).encode()


def test_manifest_records_are_not_the_freshness_contract():
    new = _manifest()
    assert manifests_equivalent(new, new)
    assert manifests_equivalent(new, _manifest(environment={"numpy": "1.26.4", "scipy": "1"}))
    assert not manifests_equivalent(new, _manifest(files={"a": 2}))
    assert not manifests_equivalent(new, _manifest(generator_version="0.2.0"))
    assert not manifests_equivalent(new, b"{not json")


def _listing():
    return {"p.c": {"sha256": "1" * 64, "size": 3}, "p_core.h": {"sha256": "2" * 64, "size": 4},
            "cortex_m4/fil_main.c": {"sha256": "3" * 64, "size": 5},
            "Makefile": {"sha256": "4" * 64, "size": 6},
            "test/p_vectors.h": {"sha256": "5" * 64, "size": 7},
            "p.py": {"sha256": "6" * 64, "size": 8}}


def test_size_figures_are_a_record_tied_to_the_top_level_c_sources():
    """``cortex_m4`` (code size and stack, ``regfb measure-target``): its figures are never
    compared (another cross compiler gives others), but it must have measured the sources just
    rendered: the digest of the listing's top-level C sources and headers."""
    from regfb_codegen.emit.provenance import carry_records, size_sources_sha256

    files = _listing()
    digest = hashlib.sha256("".join(
        f"{p}\0{files[p]['sha256']}\n" for p in ("p.c", "p_core.h")).encode()).hexdigest()
    assert size_sources_sha256(files) == digest
    rec = {"measured": True, "compiler": "12.2.1", "sources_sha256": digest,
           "double": {"text": 100}}
    new = _manifest(files=files)
    assert manifests_equivalent(new, _manifest(files=files, cortex_m4=rec))
    # another cross compiler, other figures: not compared
    other = dict(rec, compiler="13.3.1", double={"text": 96})
    assert manifests_equivalent(new, _manifest(files=files, cortex_m4=other))
    # the firmware program, the Makefile, the vectors, the Python module: not measured by it
    for path in ("cortex_m4/fil_main.c", "Makefile", "test/p_vectors.h", "p.py"):
        moved = dict(files, **{path: {"sha256": "9" * 64, "size": 1}})
        assert manifests_equivalent(_manifest(files=moved), _manifest(files=moved, cortex_m4=rec))
    # a changed C header, a record without digest (as regfb generate wrote before): stale
    h = dict(files, **{"p_core.h": {"sha256": "8" * 64, "size": 4}})
    assert not manifests_equivalent(_manifest(files=h), _manifest(files=h, cortex_m4=rec))
    undigested = {k: v for k, v in rec.items() if k != "sources_sha256"}
    assert not manifests_equivalent(new, _manifest(files=files, cortex_m4=undigested))
    # regenerating keeps a valid record, drops a stale one, each record on its own
    target = {"measured": True, "sources_sha256": "0" * 64}
    kept = json.loads(carry_records(new, _manifest(files=files, cortex_m4=rec,
                                                   cortex_m4_instructions=target)))
    assert kept["cortex_m4"] == rec and "cortex_m4_instructions" not in kept
    assert carry_records(_manifest(files=h), _manifest(files=files, cortex_m4=rec)) == \
        _manifest(files=h)


def test_target_counts_are_a_record_tied_to_the_sources():
    """``cortex_m4_instructions``: its counts are never compared (another toolchain, another
    BLAS under the closed-loop plant), but it must have measured the sources just rendered:
    the digest of the listing's firmware files (C sources, cortex_m4/, Makefile, vectors)."""
    from regfb_codegen.emit.provenance import carry_records, target_sources_sha256

    files = {"p.c": {"sha256": "1" * 64, "size": 3}, "p_core.h": {"sha256": "2" * 64, "size": 4},
             "cortex_m4/fil_main.c": {"sha256": "3" * 64, "size": 5},
             "Makefile": {"sha256": "4" * 64, "size": 6},
             "test/p_vectors.h": {"sha256": "5" * 64, "size": 7},
             "p.py": {"sha256": "6" * 64, "size": 8}}
    digest = hashlib.sha256("".join(
        f"{p}\0{files[p]['sha256']}\n" for p in sorted(files) if p != "p.py").encode()).hexdigest()
    assert target_sources_sha256(files) == digest
    rec = {"measured": True, "sources_sha256": digest, "qemu": "QEMU 7.2",
           "double": {"golden_vectors": {"mean": 100.0, "worst": 120}}}
    new = _manifest(files=files)
    assert manifests_equivalent(new, _manifest(files=files, cortex_m4_instructions=rec))
    other = dict(rec, qemu="QEMU 9.0", double={"golden_vectors": {"mean": 90.0, "worst": 99}})
    assert manifests_equivalent(new, _manifest(files=files, cortex_m4_instructions=other))
    # a Python file is not in the firmware: the counts stay valid
    py = dict(files, **{"p.py": {"sha256": "7" * 64, "size": 8}})
    assert manifests_equivalent(_manifest(files=py),
                                _manifest(files=py, cortex_m4_instructions=rec))
    # a changed C source: the counts on disk are of code that is no longer generated
    c = dict(files, **{"p.c": {"sha256": "8" * 64, "size": 3}})
    assert not manifests_equivalent(_manifest(files=c),
                                    _manifest(files=c, cortex_m4_instructions=rec))
    # regenerating keeps a valid record, drops a stale one
    kept = json.loads(carry_records(new, _manifest(files=files, cortex_m4_instructions=rec)))
    assert kept["cortex_m4_instructions"] == rec
    assert carry_records(_manifest(files=c), _manifest(files=files,
                                                       cortex_m4_instructions=rec)) == \
        _manifest(files=c)
    assert carry_records(new, None) == new


def test_environment_record_names_the_versions():
    rec = environment_record()
    assert rec["numpy"] == np.__version__
    import scipy

    assert rec["scipy"] == scipy.__version__ and rec["mpfr"].startswith("MPFR")


def test_check_passes_with_another_environment_and_toolchain(tmp_path, model51):
    """A committed folder written on a machine with other package versions and another cross
    compiler is still fresh; a changed file is not."""
    from regfb_codegen.emit import codegen
    from regfb_codegen.emit.provenance import size_sources_sha256

    out = codegen.generate(model51, tmp_path / "g")
    man = json.loads((out / "manifest.json").read_text())
    assert man["environment"]["numpy"] == np.__version__
    man["environment"] = {"numpy": "1.24.0", "scipy": "1.10.0", "python": "3.10.0"}
    assert "cortex_m4" not in man  # regfb generate measures nothing on the target
    man["cortex_m4"] = {"measured": True, "compiler": "99.0.0", "double": {"text": 4},
                        "sources_sha256": size_sources_sha256(man["files"])}
    (out / "manifest.json").write_text(json.dumps(man, indent=2, sort_keys=True) + "\n")
    assert codegen.check(model51, out) == []
    p = out / "regfb_p51.h"
    p.write_bytes(p.read_bytes() + b"\n")
    assert codegen.check(model51, out) == ["changed: regfb_p51.h"]


def test_regeneration_keeps_valid_target_counts(tmp_path, model51):
    """``regfb generate`` over a folder keeps the instruction counts and the size figures
    ``regfb measure-target`` recorded for the same sources; ``--check`` refuses those of other
    sources."""
    from regfb_codegen.emit import codegen
    from regfb_codegen.emit.provenance import size_sources_sha256, target_sources_sha256

    out = codegen.generate(model51, tmp_path / "g")
    path = out / "manifest.json"
    man = json.loads(path.read_text())
    rec = {"measured": True, "sources_sha256": target_sources_sha256(man["files"]),
           "double": {"golden_vectors": {"mean": 1.0, "worst": 2}}}
    man["cortex_m4_instructions"] = rec
    path.write_text(json.dumps(man, indent=2, sort_keys=True) + "\n")
    assert codegen.check(model51, out) == []
    codegen.generate(model51, out)
    assert json.loads(path.read_text())["cortex_m4_instructions"] == rec
    man["cortex_m4_instructions"] = dict(rec, sources_sha256="0" * 64)
    path.write_text(json.dumps(man, indent=2, sort_keys=True) + "\n")
    assert codegen.check(model51, out) == ["changed: manifest.json"]
    codegen.generate(model51, out)  # a stale record is dropped
    assert "cortex_m4_instructions" not in json.loads(path.read_text())
    # the same for the size and stack figures
    man = json.loads(path.read_text())
    sizes = {"measured": True, "sources_sha256": size_sources_sha256(man["files"]),
             "float": {"text": 3}}
    path.write_text(json.dumps(dict(man, cortex_m4=sizes), indent=2, sort_keys=True) + "\n")
    assert codegen.check(model51, out) == []
    codegen.generate(model51, out)
    assert json.loads(path.read_text())["cortex_m4"] == sizes
    stale = dict(sizes, sources_sha256="1" * 64)
    path.write_text(json.dumps(dict(man, cortex_m4=stale), indent=2, sort_keys=True) + "\n")
    assert codegen.check(model51, out) == ["changed: manifest.json"]
    codegen.generate(model51, out)
    assert "cortex_m4" not in json.loads(path.read_text())


# ------------------------------------------------------------------------- the whole generator
def _run(env_extra: dict[str, str], code: str) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               **env_extra)
    return subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_the_two_environments_really_differ():
    """The comparison below means something: in the two environments BLAS sums in another
    order and glibc's sin rounds differently (else the environment variables had no effect)."""
    code = ("import math, numpy as np, random; rng = np.random.default_rng(0); "
            "a = rng.standard_normal(1001); b = rng.standard_normal(1001); r = random.Random(1); "
            "print(repr(float(a @ b)), hash(tuple(math.sin(r.uniform(-9, 9)) for _ in "
            "range(20000))))")
    outs = [p.communicate(timeout=120) for p in (_run(ENV_A, code), _run(ENV_B, code))]
    (a, _), (b, _) = outs
    dot_a, sin_a = a.split()
    dot_b, sin_b = b.split()
    assert dot_a != dot_b, "OPENBLAS_CORETYPE had no effect on this machine"
    if _cpu_has_fma():  # without FMA glibc runs its non-FMA variant anyway: nothing to switch
        assert sin_a != sin_b, "GLIBC_TUNABLES had no effect on glibc's sin on this machine"


def _cpu_has_fma() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any(line.startswith("flags") and " fma " in f"{line} " for line in flags.splitlines())


SPECS_FOR_KERNELS = ["specs/paper_5_1_singularity.yaml", "specs/micromanipulation.yaml",
                     "tests/lint_specs/image_fov.yaml"]


def test_generated_folders_identical_under_two_blas_kernels(tmp_path):
    """Golden vectors from inverse kinematics (5.1), camera matrices (micromanipulation) and
    matched regions fitted by Nelder-Mead (image_fov): byte-identical in both environments."""
    outs = {}
    procs = []
    for label, env in (("a", ENV_A), ("b", ENV_B)):
        out = tmp_path / label
        code = ("import sys; from regfb_codegen.cli import main; "
                f"sys.exit(main(['generate', *{SPECS_FOR_KERNELS!r}, '-o', {str(out)!r}]))")
        procs.append((label, out, _run(env, code)))
    for label, out, p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        outs[label] = out
    files_a = sorted(p.relative_to(outs["a"]) for p in outs["a"].rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(outs["b"]) for p in outs["b"].rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 30
    differ = [str(f) for f in files_a
              if (outs["a"] / f).read_bytes() != (outs["b"] / f).read_bytes()]
    assert differ == []
