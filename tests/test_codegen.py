"""Tests of code generation (regfb_codegen.emit.pyemit, .codegen, .backends) on stand-in models.

The stand-in models hold CasADi SX functions with the names and shapes of the model contract
(``regfb_codegen.model``): ``controller(q[2], qd[2], t, theta_hat[4]) -> (tau[2],
theta_hat_dot[4])`` etc. A second model, :func:`make_ops_model`, replaces the controller's
``tau`` by a vector of one entry per CasADi operation pyemit supports, to test the numerics of
every operation in the generated Python and C.

Error metric (``_max_error``): ``|generated - casadi| / max(|casadi|, 1)`` over finite reference
values (a relative error with an absolute floor of 1 for values near zero); non-finite reference
values must be reproduced exactly (same inf, NaN where NaN).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from regfb_codegen.emit import codegen, output, pyemit, text
from regfb_codegen.errors import GenerationError
from regfb_codegen.model import GENERATED_FUNCTIONS, Model
from regfb_codegen.run import backends

N_SAMPLES = 10_000
TOL = 1e-12
HERE = Path(__file__).resolve().parent
REPO = HERE.parent


# --------------------------------------------------------------------------------------------
# stand-in models


def _spec(name: str, prefix: str) -> types.SimpleNamespace:
    return types.SimpleNamespace(
        name=name,
        sha256=hashlib.sha256(name.encode()).hexdigest(),
        codegen=types.SimpleNamespace(prefix=prefix),
        simulation=types.SimpleNamespace(q0=(-0.05, 0.3), qd0=(0.0, 0.1)),
    )


def make_model(name: str = "fake_spec", prefix: str = "fakefb", gain: float = 2.0) -> Model:
    """A small model with the contract's functions, names and shapes and nontrivial math."""
    q = ca.SX.sym("q", 2)
    qd = ca.SX.sym("qd", 2)
    t = ca.SX.sym("t")
    th = ca.SX.sym("theta_hat", 4)
    theta = ca.SX.sym("theta", 4)
    tau_in = ca.SX.sym("tau", 2)
    pi = ca.SX.sym("pi", 8)
    l1 = l2 = 0.3609
    x = ca.vertcat(
        l1 * ca.cos(q[0]) + l2 * ca.cos(q[0] + q[1]), l1 * ca.sin(q[0]) + l2 * ca.sin(q[0] + q[1])
    )
    xd_nom = ca.vertcat(0.1 * ca.cos(t), 0.5 + 0.1 * ca.sin(t))
    w = 1 / (1 + ca.exp(-10 * (ca.sumsqr(x) - 0.25)))
    xd = xd_nom * w + (1 - w) * x
    dex = ca.tanh(x - xd)
    der = ca.if_else(ca.fabs(q[1]) < 0.3, ca.sign(q[1]) * (0.3 - ca.fabs(q[1])) ** 3, 0)
    der = ca.vertcat(0, der)
    det_b = ca.cos(q[1]) ** 2 + 1e-3
    qdr = -ca.vertcat(dex[0] * ca.sin(q[0]) - der[0], dex[1] / ca.sqrt(det_b) + der[1])
    s = qd - qdr
    Y = ca.horzcat(ca.cos(q[1]) * qd, ca.sin(q[1]) * qd, ca.fmax(q, qd), ca.atan2(q, 1 + qd**2))
    tau = -ca.diag(ca.vertcat(gain, 3.0)) @ s + Y @ th
    thd = -0.5 * (Y.T @ s)
    V = 0.5 * ca.sumsqr(s) + 0.25 * ca.sumsqr(th - theta) + ca.log(1 + ca.sumsqr(dex))
    Vdot = -ca.sumsqr(s) - ca.norm_2(dex)
    controller = ca.Function(
        "controller", [q, qd, t, th], [tau, thd], ["q", "qd", "t", "theta_hat"],
        ["tau", "theta_hat_dot"],
    )  # fmt: skip
    diagnostics = ca.Function(
        "diagnostics",
        [q, qd, t, th, theta],
        [x, xd, xd_nom, w, dex, der, s, qdr, V, Vdot, ca.fabs(ca.sign(der[1])),
         ca.if_else(w > 0.5, 1, 0), det_b],
        ["q", "qd", "t", "theta_hat", "theta"],
        ["x", "x_d", "x_d_nominal", "w", "de_x", "de_r", "s", "qd_r", "V", "Vdot", "r_active",
         "x_active", "det_B"],
    )  # fmt: skip
    M = ca.vertcat(
        ca.horzcat(pi[0] + pi[1] * ca.cos(q[1]) + 2, pi[2]), ca.horzcat(pi[2], pi[3] + 1.5)
    )
    h = ca.vertcat(pi[4] * ca.sin(q[1]) * qd[1] ** 2, pi[5] * qd[0] * qd[1]) + pi[6:8] * q
    plant = ca.Function(
        "plant", [q, qd, tau_in, pi], [ca.solve(M, tau_in - h)], ["q", "qd", "tau", "pi"], ["qdd"]
    )
    return Model(
        spec=_spec(name, prefix),
        n=2,
        nx=2,
        nr=2,
        m=1,
        theta_names=("m2 l1 lc2", "I1 + I2", "m2 lc2", "b1"),
        pi_names=tuple(f"pi{i}" for i in range(8)),
        base_matrix=(),
        theta_hat0=(0.1, 0.2, 0.3, 0.4),
        pi_true=tuple(0.1 * i for i in range(8)),
        theta_true=(),
        functions={"controller": controller, "diagnostics": diagnostics, "plant": plant},
    )


def all_ops_function(name: str = "controller") -> ca.Function:
    """q[2], qd[2], t, theta_hat[4] -> tau[K] (one entry per operation), theta_hat_dot[4]."""
    q = ca.SX.sym("q", 2)
    qd = ca.SX.sym("qd", 2)
    t = ca.SX.sym("t")
    th = ca.SX.sym("theta_hat", 4)
    a, b = q[0], q[1]
    c, d = qd[0], qd[1]
    terms = [
        a + b, a - b, a * b, a / (b * b + 0.5), -a, a**2, a + a, 1 / (c + 3.5),
        ca.sqrt(ca.fabs(a)), ca.sqrt(a), ca.exp(a), ca.log(b * b + 0.1), ca.log(a),
        ca.power(ca.fabs(a) + 0.1, b), ca.constpow(ca.fabs(a), 2.5), ca.constpow(b, 3),
        ca.sin(a), ca.cos(b), ca.tan(a / 2), ca.asin(ca.tanh(a)), ca.acos(ca.tanh(b)),
        ca.atan(a), ca.atan2(a, b), ca.sinh(a), ca.cosh(b), ca.tanh(c), ca.asinh(d),
        ca.acosh(1 + a * a), ca.atanh(0.9 * ca.tanh(b)), ca.fabs(c), ca.fmin(a, b),
        ca.fmax(c, d), ca.sign(a), ca.if_else(a < b, c, d), a <= b,
        ca.floor(a) == ca.floor(b), ca.floor(c) != ca.floor(d), ca.logic_not(a < 0),
        ca.logic_and(a > 0, b > 0), ca.logic_or(c > 0, d > 0), ca.floor(a), ca.ceil(b),
        ca.fmod(a, b), ca.remainder(c, d), ca.copysign(a, b), ca.hypot(a, b), ca.erf(c),
        ca.log1p(ca.fabs(d)), ca.expm1(c), 1 / a, a / b, ca.power(a, b), t * a - 0.1,
        a * 1e-300 * 1e300, ca.fmin(a, ca.inf), ca.fmax(b, -ca.inf) + 0.0 * c,
    ]  # fmt: skip
    tau = ca.vertcat(*terms)
    return ca.Function(
        name, [q, qd, t, th], [tau, th * t], ["q", "qd", "t", "theta_hat"], ["tau", "theta_hat_dot"]
    )


def make_ops_model() -> Model:
    base = make_model("ops_spec", "opsfb")
    functions = dict(base.functions, controller=all_ops_function())
    return Model(**{**base.__dict__, "functions": functions})


def random_args(f: ca.Function, n: int, seed: int = 0) -> list[np.ndarray]:
    """n random samples of every input (numel x n), with some exact integers and zeros."""
    rng = np.random.default_rng(seed)
    args = []
    for i in range(f.n_in()):
        a = rng.uniform(-3.0, 3.0, (f.numel_in(i), n))
        mask = rng.random(a.shape) < 0.05
        a[mask] = np.round(a[mask])
        args.append(a)
    return args


def casadi_reference(f: ca.Function, args: list[np.ndarray]) -> list[np.ndarray]:
    n = args[0].shape[1]
    out = f.map(n).call([ca.DM(a) for a in args])
    return [np.asarray(o) for o in out]  # numel x n each


def _max_error(value: np.ndarray, ref: np.ndarray) -> float:
    value = np.asarray(value, dtype=float)
    ref = np.asarray(ref, dtype=float)
    finite = np.isfinite(ref)
    assert np.array_equal(np.isnan(value), np.isnan(ref)), "NaN pattern differs"
    assert np.array_equal(value[np.isinf(ref)], ref[np.isinf(ref)]), "inf differs"
    if not finite.any():
        return 0.0
    err = np.abs(value[finite] - ref[finite]) / np.maximum(np.abs(ref[finite]), 1.0)
    return float(err.max())


def _call_columns(call, f: ca.Function, args: list[np.ndarray], k: int) -> list:
    return call(*[a[0, k] if f.numel_in(i) == 1 else a[:, k] for i, a in enumerate(args)])


# --------------------------------------------------------------------------------------------
# fixtures


@pytest.fixture(scope="session", autouse=True)
def _cache_dir(tmp_path_factory):
    old = os.environ.get("REGFB_CACHE_DIR")
    os.environ["REGFB_CACHE_DIR"] = str(tmp_path_factory.mktemp("regfb-cache"))
    yield
    if old is None:
        os.environ.pop("REGFB_CACHE_DIR", None)
    else:
        os.environ["REGFB_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def model() -> Model:
    return make_model()


@pytest.fixture(scope="session")
def ops_model() -> Model:
    return make_ops_model()


@pytest.fixture(scope="session")
def generated(tmp_path_factory, model) -> Path:
    """The generated folder of the stand-in model, built once with `make` (strict flags)."""
    out = codegen.generate(model, tmp_path_factory.mktemp("gen") / model.spec.name)
    proc = subprocess.run(["make"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()
    return out


@pytest.fixture(scope="session")
def c_ops_backend(ops_model):
    return backends.load_backend(ops_model, "c", generated_dir="/nonexistent")


# --------------------------------------------------------------------------------------------
# pyemit


def _ops_in(f: ca.Function) -> set[int]:
    return {f.instruction_id(k) for k in range(f.n_instructions())}


def test_all_ops_function_covers_supported_ops():
    missing = pyemit.SUPPORTED_OPS - _ops_in(all_ops_function()) - {ca.OP_ASSIGN}
    assert not missing, [pyemit.op_name(op) for op in missing]


def test_pyemit_matches_casadi_on_random_inputs():
    f = all_ops_function()
    g = pyemit.compile_function(f)
    args = random_args(f, N_SAMPLES)
    ref = casadi_reference(f, args)
    got = [np.empty_like(r) for r in ref]
    for k in range(N_SAMPLES):
        res = _call_columns(g, f, args, k)
        for o, value in enumerate(res):
            got[o][:, k] = value
    errors = [_max_error(g_, r) for g_, r in zip(got, ref, strict=True)]
    print(f"pyemit vs casadi, {N_SAMPLES} samples: max error {max(errors):.3g}")
    assert max(errors) <= TOL
    # some samples went through the IEEE fallback (sqrt/log of negatives)
    assert np.isnan(ref[0]).any()


SPECIAL = [0.0, -0.0, 1.0, -1.0, 2.0, -3.0, 0.5, np.inf, -np.inf, np.nan, 1e308, -1e308, 5e-324]


def test_pyemit_ieee_special_values():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    exprs = [
        x / y, 1 / x, ca.sqrt(x), ca.log(x), ca.exp(x), ca.power(x, y), ca.constpow(x, -1.5),
        ca.constpow(x, 3), ca.sin(x), ca.cos(x), ca.tan(x), ca.asin(x), ca.acos(x), ca.atan(x),
        ca.atan2(x, y), ca.sinh(x), ca.cosh(x), ca.tanh(x), ca.asinh(x), ca.acosh(x),
        ca.atanh(x), ca.fabs(x), ca.floor(x), ca.ceil(x), ca.fmod(x, y), ca.remainder(x, y),
        ca.copysign(x, y), ca.hypot(x, y), ca.erf(x), ca.log1p(x), ca.expm1(x), ca.sign(x),
        ca.fmin(x, y), ca.fmax(x, y), ca.if_else(x, y, 0), x < y, x <= y, x == y, x != y,
        ca.logic_not(x), ca.logic_and(x, y), ca.logic_or(x, y), x * y, x - y, x + x, x * x,
    ]  # fmt: skip
    f = ca.Function("special", [x, y], [ca.vertcat(*exprs)], ["x", "y"], ["z"])
    g = pyemit.compile_function(f)
    xs, ys = np.meshgrid(SPECIAL, SPECIAL)
    xs, ys = xs.ravel(), ys.ravel()
    ref = np.asarray(f.map(xs.size)(xs[None, :], ys[None, :]))
    got = np.array([g(float(a), float(b))[0] for a, b in zip(xs, ys, strict=True)]).T
    for i in range(len(exprs)):
        both_nan = np.isnan(ref[i]) & np.isnan(got[i])
        bad = ~both_nan & (got[i] != ref[i])
        assert not bad.any(), (exprs[i], xs[bad], ys[bad], got[i][bad], ref[i][bad])


def test_pyemit_sign_of_zero_and_types():
    x = ca.SX.sym("x")
    f = ca.Function(
        "f", [x], [ca.sign(x), ca.floor(x), ca.ceil(x), x < 1], ["x"], ["a", "b", "c", "d"]
    )
    g = pyemit.compile_function(f)
    res = g(-0.0)
    assert all(type(v) is float for v in res)
    assert [np.copysign(1.0, v) for v in res[:3]] == [-1.0, -1.0, -1.0]
    assert np.copysign(1.0, g(-0.5)[2]) == -1.0  # ceil(-0.5) = -0.0 in C
    assert g(0)[3] == 1.0 and type(g(0)[3]) is float  # int input converted


def test_pyemit_sparse_inputs_and_outputs_are_dense_column_major():
    A = ca.SX.sym("A", ca.Sparsity.lower(3))  # 6 nonzeros of 9
    out = ca.SX(ca.Sparsity.diag(3))
    out[0, 0], out[1, 1], out[2, 2] = A[0, 0] * 2, A[2, 1] + A[1, 0], ca.sin(A[2, 0])
    f = ca.Function("f", [A], [out, A.T], ["A"], ["D", "At"])
    g = pyemit.compile_function(f)
    dense = np.arange(1.0, 10.0).reshape(3, 3)
    res = g(dense.ravel(order="F"))  # upper part is ignored
    ref = [np.asarray(ca.densify(o)).ravel(order="F") for o in f.call([ca.DM(np.tril(dense))])]
    assert res[0] == pytest.approx(ref[0], abs=0, rel=0)
    assert res[1] == pytest.approx(ref[1], abs=0, rel=0)
    assert len(res[0]) == 9
    with pytest.raises(ValueError):
        g([1.0, 2.0])


def test_pyemit_assign_and_constant_propagation():
    x = ca.SX.sym("x", 2)
    outs = [x[1], -2.5 * x[0], ca.vertcat(x[0], np.inf)]
    f = ca.Function("f", [x], outs, ["x"], ["a", "b", "c"])
    src = pyemit.emit_function(f)
    assert "(-2.5)" in src and "_INF" in src
    res = pyemit.compile_function(f)([3.0, 4.0])
    assert res == (4.0, -7.5, [3.0, np.inf])
    # ASSIGN (no SX construction emits it reliably): decode a hand-made instruction list
    alg = pyemit._Algorithm(f)
    alg.instructions = [("INPUT", (0, 1), (0,), 0.0), ("SIN", (0,), (1,), 0.0),
                        ("ASSIGN", (1,), (2,), 0.0), ("OUTPUT", (2,), (0, 0), 0.0)]  # fmt: skip
    lines, outputs = alg.body(pyemit._FAST_TEMPLATES, "")
    assert lines == ["w1 = _sin(a0_1)", "w2 = w1", "r0_0 = w2"] and outputs[(0, 0)] == "r0_0"


def test_pyemit_rejects_what_it_cannot_translate():
    x = ca.SX.sym("x")
    with pytest.raises(GenerationError, match="OP_ERFINV"):
        pyemit.emit_function(ca.Function("f", [x], [ca.erfinv(x)]))
    mx = ca.MX.sym("x")
    with pytest.raises(GenerationError, match="SX function"):
        pyemit.emit_function(ca.Function("f", [mx], [mx * 2]))
    with pytest.raises(GenerationError, match="cannot be used"):
        pyemit.emit_function(ca.Function("f", [x], [x * 2], ["lambda"], ["y"]))
    with pytest.raises(GenerationError, match="cannot be used"):
        pyemit.emit_function(ca.Function("f", [x], [x * 2], ["x"], ["w3"]))
    assert pyemit.op_name(ca.OP_ADD) == "OP_ADD"


# --------------------------------------------------------------------------------------------
# generated C and backends


def test_c_matches_casadi_on_random_inputs(c_ops_backend, ops_model):
    f = ops_model.functions["controller"]
    args = random_args(f, N_SAMPLES, seed=1)
    ref = casadi_reference(f, args)
    got = [np.empty_like(r) for r in ref]
    call = c_ops_backend.controller
    for k in range(N_SAMPLES):
        res = _call_columns(call, f, args, k)
        for o, value in enumerate(res):
            got[o][:, k] = value
    errors = [_max_error(g_, r) for g_, r in zip(got, ref, strict=True)]
    print(f"C vs casadi, {N_SAMPLES} samples: max error {max(errors):.3g}")
    assert max(errors) <= TOL


@pytest.mark.parametrize("kind", ["python", "c"])
def test_generated_code_ieee_special_values(ops_model, c_ops_backend, kind):
    """Every operation at 0, -0, +-inf, NaN, huge and tiny arguments: same inf/NaN as CasADi."""
    f = ops_model.functions["controller"]
    gen = c_ops_backend if kind == "c" else backends.load_backend(ops_model, "python")
    grid = np.array(np.meshgrid(SPECIAL, SPECIAL, [0.0, -np.inf, np.nan], [-0.0, 2.0])).reshape(
        4, -1
    )
    n = grid.shape[1]
    args = [grid[:2], grid[2:], np.full((1, n), 0.5), np.ones((4, n))]
    ref = casadi_reference(f, args)
    got = np.array([_call_columns(gen.controller, f, args, k).tau for k in range(n)]).T
    assert _max_error(got, ref[0]) <= TOL


@pytest.mark.parametrize("kind", ["python", "c"])
def test_backends_match_symbolic(model, kind, tmp_path):
    sym = backends.load_backend(model, "symbolic")
    gen = backends.load_backend(model, kind, generated_dir=tmp_path / "none")
    assert gen.kind == kind and sym.kind == "symbolic"
    assert set(GENERATED_FUNCTIONS) <= set(gen.functions)
    worst = 0.0
    for name in GENERATED_FUNCTIONS:
        f = model.functions[name]
        args = random_args(f, 300, seed=2)
        for k in range(300):
            a = [x[0, k] if f.numel_in(i) == 1 else x[:, k] for i, x in enumerate(args)]
            r_sym = getattr(sym, name)(*a)
            r_gen = getattr(gen, name)(*a)
            assert r_gen._fields == tuple(f.name_out())
            for o, (u, v) in enumerate(zip(r_gen, r_sym, strict=True)):
                assert isinstance(u, np.ndarray) and u.shape == v.shape == (f.numel_out(o),)
                worst = max(worst, _max_error(u, v))
    assert worst <= TOL
    # scalars as 1-element arrays and lists as inputs
    out = gen.controller([0.1, 0.2], np.array([0.0, 0.1]), np.array([0.5]), [1, 2, 3, 4])
    ref = sym.controller([0.1, 0.2], [0.0, 0.1], 0.5, [1, 2, 3, 4])
    assert np.array_equal(out.tau, ref.tau)
    # results are fresh arrays, not views of buffers
    first = gen.controller([0.1, 0.2], [0.0, 0.1], 0.5, [1, 2, 3, 4]).tau
    gen.controller([0.3, 0.2], [0.0, 0.1], 0.5, [1, 2, 3, 4])
    assert np.array_equal(first, out.tau)


def test_python_backend_uses_generated_dir_when_fresh(model, generated, tmp_path):
    b = backends.load_backend(model, "python", generated_dir=generated)
    assert b.stale is False and b.location == generated / "fakefb.py"
    stale_dir = tmp_path / "stale"
    shutil.copytree(generated, stale_dir)
    (stale_dir / "fakefb.py").write_text("raise RuntimeError('stale module imported')\n")
    b = backends.load_backend(model, "python", generated_dir=stale_dir)
    assert b.stale is True and b.location.parent != stale_dir
    assert np.isfinite(b.controller([0.1, 0.2], [0.0, 0.1], 0.5, [1, 2, 3, 4]).tau).all()
    assert not (generated / "__pycache__").exists()


def test_c_backend_reuses_cache(model):
    b1 = backends.load_backend(model, "c")
    b2 = backends.load_backend(model, "c")
    assert b1.location == b2.location and b1.location.is_file()
    assert b1.location.is_relative_to(backends.cache_dir())


def test_load_backend_rejects_unknown_kind(model):
    with pytest.raises(ValueError, match="unknown backend"):
        backends.load_backend(model, "fortran")


# --------------------------------------------------------------------------------------------
# the generated folder


def test_render_is_deterministic(model, tmp_path):
    first = codegen.render(model)
    assert first == codegen.render(model)
    assert first == codegen.render(make_model())  # a rebuilt model gives the same bytes
    digest = hashlib.sha256(b"".join(k.encode() + v for k, v in first.items())).hexdigest()
    script = textwrap.dedent(
        f"""
        import hashlib, sys
        sys.path[:0] = [{str(REPO)!r}, {str(HERE)!r}]
        from test_codegen import make_model
        from regfb_codegen.emit import codegen
        files = codegen.render(make_model())
        print(hashlib.sha256(b"".join(k.encode() + v for k, v in files.items())).hexdigest())
        """
    )
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == digest


def test_files_headers_and_manifest(model):
    files = codegen.render(model)
    version = codegen.generator_version()
    expected = {
        ".gitignore", "Makefile", "example_main.c", "fakefb.c", "fakefb.h", "fakefb_core.c",
        "fakefb_core.h", "fakefb.py", "fakefb_ctypes.py", "manifest.json",
    }  # fmt: skip
    assert set(files) == expected
    for path, data in files.items():
        text = data.decode()
        assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text), path  # no timestamps
        if path == "manifest.json":
            continue
        head = "\n".join(text.splitlines()[:5])
        assert text.startswith(("/*", "#")), path
        assert model.spec.name in head and model.spec.sha256 in head and version in head, path
    manifest = json.loads(files["manifest.json"])
    assert manifest["spec_name"] == model.spec.name
    assert manifest["spec_sha256"] == model.spec.sha256
    assert manifest["generator_version"] == version
    assert manifest["casadi_version"] == ca.__version__
    assert set(manifest["files"]) == expected - {"manifest.json"}
    for path, entry in manifest["files"].items():
        assert entry == {
            "sha256": hashlib.sha256(files[path]).hexdigest(),
            "size": len(files[path]),
        }
    assert files["manifest.json"].decode() == json.dumps(manifest, indent=2, sort_keys=True) + "\n"


def test_c_api_signatures(model):
    header = codegen.render(model)["fakefb.h"].decode()
    flat = re.sub(r"\s+", " ", header)
    assert (
        "int32_t fakefb_controller( const fakefb_real q[2], const fakefb_real qd[2], "
        "fakefb_real t, const fakefb_real theta_hat[4], fakefb_real tau[2], "
        "fakefb_real theta_hat_dot[4]);" in flat
    )
    assert "casadi" not in header.lower()
    assert '#include "fakefb_core.h"' in header  # fakefb_real: double unless -D..._SINGLE_...
    assert "typedef double fakefb_real;" in codegen.render(model)["fakefb_core.h"].decode()
    for name in ("q[2]", "theta_hat[4]", "tau[2]", "theta_hat_dot[4]", "m2 l1 lc2"):
        assert name in header
    source = (
        codegen.render(model)["fakefb.c"].decode() + codegen.render(model)["fakefb_core.c"].decode()
    )
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", source)


def test_generate_is_atomic(model, tmp_path, monkeypatch):
    out = tmp_path / "gen" / "fake_spec"
    codegen.generate(model, out)
    assert codegen.check(model, out) == []
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    changed = make_model(gain=5.0)
    assert codegen.check(changed, out)  # the changed model differs from the folder
    calls = {"n": 0}
    real_write = output._write_file

    def failing_write(path, data):
        calls["n"] += 1
        if calls["n"] == 2:  # changed files only are written: fakefb.py, fakefb_core.c, manifest
            raise OSError("disk full (simulated)")
        real_write(path, data)

    monkeypatch.setattr(output, "_write_file", failing_write)
    with pytest.raises(GenerationError, match="disk full"):
        codegen.generate(changed, out)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["fake_spec"]  # no leftovers
    monkeypatch.setattr(output, "_write_file", real_write)
    codegen.generate(changed, out)
    assert codegen.check(changed, out) == []
    assert sorted(p.name for p in out.parent.iterdir()) == ["fake_spec"]


def test_check_reports_differences(model, tmp_path):
    out = codegen.generate(model, tmp_path / "fake_spec")
    (out / "fakefb.c").write_bytes((out / "fakefb.c").read_bytes() + b"\n")
    (out / "Makefile").unlink()
    (out / "notes.txt").write_text("extra")
    (out / "build").mkdir()
    (out / "build" / "libfakefb.a").write_bytes(b"ignored")
    assert codegen.check(model, out) == [
        "missing: Makefile",
        "changed: fakefb.c",
        "extra: notes.txt",
    ]
    assert codegen.check(model, tmp_path / "absent")[0].startswith("missing: ")


def test_make_builds_warning_free_and_example_runs(generated, model):
    for lib in ("libfakefb.a", "libfakefb.so", "example"):
        assert (generated / "build" / lib).is_file()
    proc = subprocess.run([str(generated / "build" / "example")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    values = dict(re.findall(r"^(\w+\[\d+\]) = (\S+)$", proc.stdout, re.M))
    sim = model.spec.simulation
    ref = model.functions["controller"](sim.q0, sim.qd0, 0.0, model.theta_hat0)
    tau = np.asarray(ref[0]).ravel()
    got = np.array([float(values[f"tau[{k}]"]) for k in range(2)])
    assert _max_error(got, tau) <= TOL


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_c_compiles_with_extra_warnings(generated, cc, tmp_path):
    assert shutil.which(cc) is not None, f"{cc} not installed (.ci/run installs it)"
    flags = "-std=c99 -Wall -Wextra -Werror -pedantic -O2 -Wconversion -Wshadow -Wstrict-prototypes"
    proc = subprocess.run(
        ["make", f"CC={cc}", f"CFLAGS={flags}", f"BUILD={tmp_path / 'build'}"],
        cwd=generated, capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()


_BLOCKER = """
import sys
class _Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("casadi", "numpy"):
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, _Block())
"""


def test_generated_python_runs_without_casadi_and_numpy(generated, model):
    script = _BLOCKER + textwrap.dedent(
        f"""
        import json
        sys.path.insert(0, {str(generated)!r})
        import fakefb, fakefb_ctypes
        try:
            import casadi
        except ImportError:
            pass
        else:
            raise SystemExit("casadi importable")
        args = ([0.3, -0.2], [0.1, 0.0], 0.25, [1.0, 2.0, 3.0, 4.0])
        lib = fakefb_ctypes.load()
        fast = lib.fast("controller")
        for buf, value in zip(fast.inputs, args):
            if isinstance(value, float):
                buf.value = value
            else:
                buf[:] = value
        fast()
        print(json.dumps({{
            "py": fakefb.controller(*args),
            "ct": fakefb_ctypes.controller(*args),
            "fast": [fast.outputs[0][:], fast.outputs[1][:]],
            "diag": fakefb.diagnostics(*args, [1.0, 1.0, 1.0, 1.0]),
            "modules": sorted(m for m in sys.modules if m.startswith(("casadi", "numpy"))),
        }}))
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd="/")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["modules"] == []
    ref = [np.asarray(o).ravel() for o in model.functions["controller"].call(
        [[0.3, -0.2], [0.1, 0.0], 0.25, [1.0, 2.0, 3.0, 4.0]])]  # fmt: skip
    for key in ("py", "ct", "fast"):
        for got, r in zip(result[key], ref, strict=True):
            assert _max_error(np.asarray(got), r) <= TOL
    assert isinstance(result["diag"][8], float)  # scalar output V is a float


def test_ctypes_checks_lengths(generated):
    sys.path.insert(0, str(generated))
    try:
        mod = backends._load_module(generated / "fakefb_ctypes.py", "fakefb_ctypes_test")
    finally:
        sys.path.remove(str(generated))
    lib = mod.load()
    with pytest.raises(ValueError, match="controller: q"):
        lib.controller([0.1], [0.0, 0.1], 0.5, [1, 2, 3, 4])


def test_template_env_and_version():
    env = codegen.template_env()
    assert env.get_template("c_header.h.j2") is not None
    root = text.templates_root()
    assert root.joinpath("python_module.py.j2").is_file()
    assert isinstance(codegen.generator_version(), str) and codegen.generator_version()


def test_generate_rejects_bad_models(model):
    bad = Model(**{**model.__dict__, "functions": {"controller": model.functions["controller"]}})
    with pytest.raises(GenerationError, match="diagnostics"):
        codegen.render(bad)
    spec = types.SimpleNamespace(
        **{**model.spec.__dict__, "codegen": types.SimpleNamespace(prefix="1x")}
    )
    with pytest.raises(GenerationError, match="prefix"):
        codegen.render(Model(**{**model.__dict__, "spec": spec}))


def test_pyemit_fmin_fmax_signed_zero_ties_match_casadi():
    """On a +-0 tie CasADi returns the first operand; so must the generated Python."""
    import math

    import casadi as ca

    from regfb_codegen.emit.pyemit import compile_function

    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [ca.fmin(x, y), ca.fmax(x, y)], ["x", "y"], ["lo", "hi"])
    g = compile_function(f)
    for a, b in [(-0.0, 0.0), (0.0, -0.0)]:
        ref = [float(v) for v in f(a, b)]
        got = g(a, b)
        for u, v in zip(got, ref, strict=True):
            assert math.copysign(1.0, u) == math.copysign(1.0, v)
