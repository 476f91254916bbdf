"""The input contract of the generated code and its IEEE results at non-finite inputs.

The C functions take fixed-size arrays of doubles and the firmware step int32 flags that must
be 0 or 1 (``<prefix>_step`` returns -2 otherwise and changes nothing). Every Python layer
checks its arguments against that contract (``regfb_codegen.emit.pyemit.INPUT_CHECKS``): the three
backends of :mod:`regfb_codegen.run.backends` (symbolic CasADi, generated pure Python, C through
ctypes), the generated pure-Python module ``<prefix>.py`` and the generated ctypes binding
``<prefix>_ctypes.py``.

* The agreement table: each argument of each function of the committed 5.1 folder, given a
  table of good and bad inputs. The expected outcome is written here from the C interface (an
  argument of ``k`` doubles takes exactly ``k`` real numbers; the scalars are C ``double``), and
  for an accepted input the expected outputs are those of the C library called on raw ctypes
  buffers (``FastCall``, no checks), bit for bit. Every layer must agree: accept with those
  outputs, or raise ``InputError`` (a ValueError and a TypeError) with one message, the same in
  every layer, naming the function, the argument, the expected and the found shape.
* The flag table: ``measured`` and each ``visible`` entry of the firmware step, in every
  committed folder and in a two-feature-point spec. The expected outcome comes from the C step's
  status on the struct (``step_struct``) for values an int32 holds; values it cannot hold
  (0.5, NaN, inf, strings) are rejected by the header's contract (0 or 1 only). A rejected
  step must leave the state as the C leaves it: untouched.
* Non-finite inputs: every function of every committed folder's ``<prefix>.py`` with NaN, +inf,
  -inf (and +-1e300, which overflows ``math.exp`` and friends) in each input entry in turn, and
  everything NaN / inf at once, against the C library built from the same folder through its
  ctypes binding: no exception, the same NaN positions, every other value bit for bit.
"""

from __future__ import annotations

import array
import concurrent.futures
import ctypes
import math
import re
import struct
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from regfb_codegen import build, generate, load_spec
from regfb_codegen.run import backends
from regfb_codegen.testing import sample_inputs

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = sorted(p.stem for p in (ROOT / "specs").glob("*.yaml"))
TWO_POINTS = ROOT / "tests" / "fw_specs" / "planar4_two_points.yaml"
NAN, INF = math.nan, math.inf


def _bits(values) -> list:
    """Bit patterns of the values, NaN (any payload) as one token."""
    return ["nan" if v != v else struct.pack("<d", v) for v in values]


def _flat(result) -> list[float]:
    """The outputs of a call (tuple of floats / sequences / arrays) as one flat float list."""
    out: list[float] = []
    for r in result:
        if isinstance(r, (float, int)):
            out.append(float(r))
        else:
            out.extend(float(v) for v in np.asarray(r, dtype=float).ravel(order="F"))
    return out


def _context(spec: Path, folder: Path) -> SimpleNamespace:
    """The folder's pure module and its ctypes binding on a library built from its sources."""
    model = build(load_spec(str(spec)))
    prefix = model.spec.codegen.prefix
    names = [f"{prefix}{s}" for s in (".c", ".h", "_core.c", "_core.h", "_fw.c", "_fw.h")]
    sources = {n: (folder / n).read_bytes() for n in names}
    sources[f"{prefix}_ctypes.py"] = (folder / f"{prefix}_ctypes.py").read_bytes()
    return SimpleNamespace(model=model, folder=folder, prefix=prefix, sources=sources)


def _load(ctx: SimpleNamespace) -> SimpleNamespace:
    lib_dir = backends._compile_library(ctx.prefix, ctx.sources)  # cached by source hash
    ctx.module = backends._load_module(ctx.folder / f"{ctx.prefix}.py", f"contract_{ctx.prefix}")
    ctx.binding = backends._load_module(ctx.folder / f"{ctx.prefix}_ctypes.py",
                                        f"contract_{ctx.prefix}_ctypes")
    ctx.lib = ctx.binding.Library(lib_dir / f"lib{ctx.prefix}.so")
    return ctx


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, SimpleNamespace]:
    """Every committed folder, and the two-feature-point spec generated here."""
    ctxs = {name: _context(ROOT / "specs" / f"{name}.yaml", ROOT / "generated" / name)
            for name in COMMITTED}
    two = tmp_path_factory.mktemp("two_points") / "g"
    generate(build(load_spec(str(TWO_POINTS))), two)
    ctxs["two_points"] = _context(TWO_POINTS, two)
    with concurrent.futures.ThreadPoolExecutor(2) as pool:  # gcc runs in subprocesses
        list(pool.map(_load, ctxs.values()))
    return ctxs


def _raw_c(lib, name: str, args: list) -> list[float]:
    """The C function on raw ctypes buffers (FastCall: no argument checks)."""
    fast = lib.fast(name)
    for buf, value in zip(fast.inputs, args, strict=True):
        if isinstance(buf, ctypes.c_double):
            buf.value = value[0]
        else:
            buf[:] = value
    fast()
    return [v for out in fast.outputs for v in out]


def _base_args(model, name: str, seed: int = 3) -> list[list[float]]:
    """One regular sample of every input of ``name``, each a list of floats."""
    return [[float(v) for v in a[0]] for a in sample_inputs(model, name, 1, seed=seed)]


# --------------------------------------------------------------------------------------------
# the agreement table

# (label, make(value) -> (input, canonical floats or None for a rejection), found): for a
# vector argument of k >= 2 entries. ``found`` is what the message must say was given.
VECTOR_CASES = [
    ("list of floats", lambda v: (list(v), v), None),
    ("tuple", lambda v: (tuple(v), v), None),
    ("list of ints", lambda v: ([round(x) for x in v], [float(round(x)) for x in v]), None),
    ("list with NaN and inf", lambda v: ([NAN, INF] + v[2:], [NAN, INF] + v[2:]), None),
    ("float64 array", lambda v: (np.array(v), v), None),
    ("float32 array", lambda v: (np.array(v, np.float32), [float(np.float32(x)) for x in v]),
     None),
    ("int32 array", lambda v: (np.array([round(x) for x in v], np.int32),
                               [float(round(x)) for x in v]), None),
    ("uint8 array", lambda v: (np.array([abs(round(x)) for x in v], np.uint8),
                               [float(abs(round(x))) for x in v]), None),
    ("object array of floats", lambda v: (np.array(v, dtype=object), v), None),
    ("list of numpy scalars", lambda v: ([np.float32(x) for x in v],
                                         [float(np.float32(x)) for x in v]), None),
    ("list of Fractions", lambda v: ([Fraction(x) for x in v], v), None),
    ("ctypes array", lambda v: ((ctypes.c_double * len(v))(*v), v), None),
    ("array.array", lambda v: (array.array("d", v), v), None),
    ("one entry short", lambda v: (v[:-1], None), lambda k: f"list of shape ({k - 1},)"),
    ("one entry more", lambda v: (v + [0.0], None), lambda k: f"list of shape ({k + 1},)"),
    ("empty list", lambda v: ([], None), lambda k: "list of shape (0,)"),
    ("column array (k, 1)", lambda v: (np.array(v)[:, None], None),
     lambda k: f"ndarray of shape ({k}, 1) and dtype float64"),
    ("row array (1, k)", lambda v: (np.array(v)[None, :], None),
     lambda k: f"ndarray of shape (1, {k}) and dtype float64"),
    ("list of lists (k x 1)", lambda v: ([[x] for x in v], None),
     lambda k: f"list of shape ({k}, 1)"),
    ("list of one list (1 x k)", lambda v: ([list(v)], None), lambda k: f"list of shape (1, {k})"),
    ("scalar", lambda v: (v[0], None), lambda k: "float"),
    ("0-d array", lambda v: (np.array(v[0]), None), lambda k: "ndarray"),
    ("string of k digits", lambda v: ("1" * len(v), None), lambda k: "got str"),
    ("bytes", lambda v: (b"1" * len(v), None), lambda k: "got bytes"),
    ("None", lambda v: (None, None), lambda k: "got None"),
    ("dict", lambda v: (dict(enumerate(v)), None), lambda k: "got dict"),
    ("set", lambda v: (set(range(len(v))), None), lambda k: "got set"),
    ("generator", lambda v: ((x for x in v), None), lambda k: "got generator"),
    ("complex array", lambda v: (np.array(v, complex), None),
     lambda k: f"ndarray of shape ({k},) and dtype complex128"),
    ("bool array", lambda v: (np.ones(len(v), bool), None),
     lambda k: f"ndarray of shape ({k},) and dtype bool"),
    ("str array", lambda v: (np.array(["1"] * len(v)), None),
     lambda k: f"ndarray of shape ({k},) and dtype <U1"),
    ("a str entry", lambda v: (v[:-1] + ["1.0"], None), lambda k: f"entry {k - 1} is '1.0'"),
    ("a None entry", lambda v: ([None] + v[1:], None), lambda k: "entry 0 is None"),
    ("a bool entry", lambda v: ([True] + v[1:], None), lambda k: "entry 0 is True"),
    ("a complex entry", lambda v: ([1j] + v[1:], None), lambda k: "entry 0 is 1j"),
    ("an int beyond double range", lambda v: ([10**400] + v[1:], None), lambda k: "entry 0 is"),
]

# the same for a scalar argument (a C double)
SCALAR_CASES = [
    ("float", lambda x: (x, [x]), None),
    ("int", lambda x: (round(x), [float(round(x))]), None),
    ("NaN", lambda x: (NAN, [NAN]), None),
    ("-inf", lambda x: (-INF, [-INF]), None),
    ("numpy float32", lambda x: (np.float32(x), [float(np.float32(x))]), None),
    ("numpy int64", lambda x: (np.int64(round(x)), [float(round(x))]), None),
    ("0-d array", lambda x: (np.array(x), [x]), None),
    ("Fraction", lambda x: (Fraction(x), [x]), None),
    ("list of one", lambda x: ([x], [x]), None),
    ("tuple of one", lambda x: ((x,), [x]), None),
    ("array of shape (1,)", lambda x: (np.array([x]), [x]), None),
    ("bool", lambda x: (True, None), lambda: "got bool"),
    ("numpy bool", lambda x: (np.bool_(True), None), lambda: "dtype bool"),
    ("complex", lambda x: (complex(x, 0.0), None), lambda: "got complex"),
    ("numeric string", lambda x: (repr(x), None), lambda: "got str"),
    ("None", lambda x: (None, None), lambda: "got None"),
    ("list of two", lambda x: ([x, x], None), lambda: "list of shape (2,)"),
    ("empty list", lambda x: ([], None), lambda: "list of shape (0,)"),
    ("list of a list", lambda x: ([[x]], None), lambda: "list of shape (1, 1)"),
    ("array of shape (1, 1)", lambda x: (np.array([[x]]), None),
     lambda: "ndarray of shape (1, 1) and dtype float64"),
    ("complex array of shape (1,)", lambda x: (np.array([x], complex), None),
     lambda: "dtype complex128"),
]


def _layers(ctx) -> dict[str, object]:
    """name -> object with one method per generated function."""
    return {
        "symbolic": backends.load_backend(ctx.model, "symbolic"),
        "python": backends.load_backend(ctx.model, "python", generated_dir=ctx.folder),
        "c": backends.load_backend(ctx.model, "c", generated_dir=ctx.folder),
        "module": ctx.module,
        "binding": ctx.lib,
    }


def _outcome(call, args):
    """("ok", flat outputs) or ("error", exception)."""
    try:
        return "ok", _flat(call(*args))
    except Exception as e:  # noqa: BLE001 - the type is what is tested
        return "error", e


def test_every_layer_accepts_and_rejects_as_the_c_interface(folders):
    ctx = folders["paper_5_1_singularity"]
    layers = _layers(ctx)
    counts = {"accepted": 0, "rejected": 0}
    for name, (ins, _outs) in ctx.module.SIGNATURES.items():
        base = _base_args(ctx.model, name)
        for i, (arg, rows, cols) in enumerate(ins):
            k = rows * cols
            cases = SCALAR_CASES if k == 1 else VECTOR_CASES
            for label, make, found in cases:
                value, canonical = make(base[i][0] if k == 1 else list(base[i]))
                args = [list(b) if len(b) > 1 else b[0] for b in base]
                args[i] = value
                where = f"{name}({arg}) <- {label}"
                results = {layer: _outcome(getattr(obj, name), args)
                           for layer, obj in layers.items()}
                if canonical is not None:
                    ref_args = list(base)
                    ref_args[i] = canonical
                    want = _bits(_raw_c(ctx.lib, name, ref_args))
                    for layer, (kind, got) in results.items():
                        assert kind == "ok", f"{where}: {layer} raised {got!r}"
                        assert _bits(got) == want, f"{where}: {layer} differs from the C"
                    counts["accepted"] += 1
                    continue
                messages = set()
                for layer, (kind, err) in results.items():
                    assert kind == "error", f"{where}: {layer} accepted it"
                    assert type(err).__name__ == "InputError", (where, layer, err)
                    assert isinstance(err, ValueError) and isinstance(err, TypeError)
                    messages.add(str(err))
                assert len(messages) == 1, (where, messages)
                msg = messages.pop()
                shape = "shape () or (1,)" if k == 1 else f"expected shape ({k},) of real numbers"
                assert msg.startswith(f"{name}: {arg}: expected "), (where, msg)
                assert shape in msg, (where, msg)
                assert (found() if k == 1 else found(k)) in msg, (where, msg)
                counts["rejected"] += 1
    total = counts["accepted"] + counts["rejected"]
    print(f"agreement table: {total} input cases ({counts}) x {len(layers)} layers")
    assert counts["accepted"] > 100 and counts["rejected"] > 300


def test_matrix_inputs_take_a_flat_sequence_or_the_matrix_shape(tmp_path):
    """A matrix input (rows, cols > 1): flat column-major or a (rows, cols) array, nothing else;
    the same in the emitted Python and the backends' checks (one code)."""
    import casadi as ca

    from regfb_codegen.emit import pyemit

    A = ca.SX.sym("A", 2, 3)
    f = ca.Function("f", [A], [A[1, 0] - 2 * A[0, 2]], ["A"], ["y"])
    g = pyemit.compile_function(f)
    m = np.arange(6.0).reshape(2, 3)
    assert g(m.ravel(order="F").tolist()) == (m[1, 0] - 2 * m[0, 2],)
    assert g(m) == g(m.ravel(order="F"))
    assert backends._reals(m, 6, "f", "A", (2, 3)) == m.ravel(order="F").tolist()
    for bad, found in ((m.T, "shape (3, 2)"), (m.tolist(), "list of shape (2, 3)"),
                       (m[None], "shape (1, 2, 3)")):
        for check in (g, lambda x: backends._reals(x, 6, "f", "A", (2, 3))):
            with pytest.raises(ValueError, match=r"f: A: expected shape \(6,\) or \(2, 3\) of "
                               r"real numbers \(column-major\), got .*" + re.escape(found)):
                check(bad)


# --------------------------------------------------------------------------------------------
# the firmware flags

# (label, value)
FLAG_VALUES = [
    ("0", 0), ("1", 1), ("True", True), ("False", False), ("1.0", 1.0), ("-0.0", -0.0),
    ("numpy int32 1", np.int32(1)), ("numpy float64 0", np.float64(0.0)),
    ("numpy bool True", np.bool_(True)), ("2", 2), ("-1", -1), ("0.5", 0.5), ("NaN", NAN),
    ("inf", INF), ("-inf", -INF), ("2**32 + 1", 2**32 + 1), ("1 + 1e-16j", 1 + 1e-16j),
    ("'1'", "1"), ("None", None), ("[1, 1] for one flag", [1, 1]),
]


def _c_flag_verdict(lib, module, model, field: str, entry: int, value) -> tuple[bool, list]:
    """Whether the C step takes ``value`` in ``inputs.<field>[entry]``, and its tau if so.

    An int32 holds bools and integers in range: the C step's status decides. A real number that
    is not an integer is never 0 or 1 (the C's test ``v != 0 && v != 1``). Anything else is not
    a number and is outside the header's contract."""
    if isinstance(value, (bool, int, np.integer, np.bool_)) or (
        isinstance(value, (float, np.floating)) and float(value).is_integer()
    ):
        iv = int(value)
        if not -(2**31) <= iv < 2**31:
            return False, []
        st, inputs, out = lib.init(), module.Inputs(), module.Outputs()
        q, qd, x, r = _step_args(model)
        inputs.q[:], inputs.qd[:], inputs.measured = q, qd, 1
        inputs.x_meas[:], inputs.visible[:] = x, [1] * len(inputs.visible)
        if hasattr(inputs, "r_meas"):
            inputs.r_meas[:] = r
        if field == "measured":
            inputs.measured = iv
        else:
            inputs.visible[entry] = iv
        status = lib.step_struct(st, inputs, out)
        assert status in (0, -2), status
        if status == -2:
            assert st.steps == 0 and list(st.theta_hat) == list(module.THETA_HAT0)
        return status == 0, list(out.tau)
    return False, []


def _step_args(model):
    q = [float(v) + 0.1 for v in model.spec.simulation.q0]
    qd = [0.2] * model.n
    x = [float(v) for v in np.asarray(model.functions["kinematics"](q)[0]).ravel()]
    r = [float(v) for v in np.asarray(model.functions["kinematics"](q)[2]).ravel()]
    return q, qd, [v + 0.01 for v in x], [v - 0.01 for v in r]


@pytest.mark.parametrize("name", [*COMMITTED, "two_points"])
def test_step_flags_are_accepted_exactly_when_the_c_step_takes_them(folders, name):
    ctx = folders[name]
    lib, module, model = ctx.lib, ctx.binding, ctx.model
    q, qd, x, r = _step_args(model)
    extra = {"r_meas": r} if hasattr(module.Inputs(), "r_meas") else {}
    m = len(module.Inputs().visible)
    cases = 0
    targets = [("measured", 0)] + [("visible", e) for e in range(m)]
    for field, entry in targets:
        for label, value in FLAG_VALUES:
            # measured=None and visible=None are the binding's defaults (1 with a measurement,
            # every point visible); None in a list of flags is not a flag
            default = value is None and (field == "measured" or m == 1)
            c_value = 1 if default else value
            take, c_tau = _c_flag_verdict(lib, module, model, field, entry, c_value)
            if field == "measured":
                kwargs = {"measured": value, "visible": [1] * m}
            else:
                vis: list = [1] * m
                vis[entry] = value
                kwargs = {"visible": vis if m > 1 else value}
            st = lib.init()
            where = f"{name}: {field}[{entry}] = {label}"
            try:
                tau, _ = lib.step(st, q, qd, x_meas=x, **kwargs, **extra)
            except Exception as e:  # noqa: BLE001
                assert not take, f"{where}: the C step takes it, the binding raised {e!r}"
                assert type(e).__name__ == "InputError", (where, e)
                assert str(e).startswith(f"step: {field}: expected "), (where, e)
                assert "0 or 1" in str(e), (where, e)
                assert st.steps == 0 and list(st.theta_hat) == list(module.THETA_HAT0), where
            else:
                assert take, f"{where}: the C step rejects it, the binding accepted it"
                assert _bits(tau) == _bits(c_tau), where
            cases += 1
    print(f"{name}: {cases} flag cases")


def test_step_with_measured_zero_reads_no_measurement(folders):
    ctx = folders["two_points"]
    lib, model = ctx.lib, ctx.model
    q, qd, _, _ = _step_args(model)
    want = lib.step(lib.init(), q, qd)
    for measured in (0, False, 0.0):
        got = lib.step(lib.init(), q, qd, x_meas="not read", visible=[7, 7], r_meas=None,
                       measured=measured)
        assert _bits(got[0] + got[1]) == _bits(want[0] + want[1])


@pytest.mark.parametrize("arg, value, found", [
    ("q", [0.1], "list of shape (1,)"), ("q", None, "got None"),
    ("qd", np.zeros((4, 1)), "ndarray of shape (4, 1)"), ("x_meas", "ab", "got str"),
    ("x_meas", [[0.1, 0.2, 0.3, 0.4]], "list of shape (1, 4)"),
    ("r_meas", None, "got None"), ("r_meas", [0.1, 1j], "entry 1 is 1j"),
])
def test_step_rejects_bad_vectors_before_touching_the_state(folders, arg, value, found):
    ctx = folders["two_points"]
    lib, module = ctx.lib, ctx.binding
    q, qd, x, r = _step_args(ctx.model)
    args = {"q": q, "qd": qd, "x_meas": x, "r_meas": r, arg: value}
    st = lib.init()
    with pytest.raises(module.InputError) as info:
        lib.step(st, args.pop("q"), args.pop("qd"), **args)
    assert str(info.value).startswith(f"step: {arg}: expected shape (")
    assert found in str(info.value)
    assert st.steps == 0 and list(st.theta_hat) == list(module.THETA_HAT0)


# --------------------------------------------------------------------------------------------
# non-finite inputs: generated Python vs the C library


def test_ieee_body_takes_only_the_entries_the_function_reads():
    """An input entry the algorithm never reads is unpacked to ``_``; the IEEE body, run when
    the fast body raises, must not take it (it was passed by name: NameError at inf)."""
    import casadi as ca

    from regfb_codegen.emit import pyemit

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 3)
    f = ca.Function("f", [x, p], [ca.sin(x[1]) * p[2] + ca.sqrt(p[1])], ["x", "p"], ["y"])
    g = pyemit.compile_function(f)
    src = pyemit.emit_function(f)
    assert "_, a0_1 = _reals(x, 2" in src and "def _f_ieee(a0_1, a1_1, a1_2):" in src
    cases = [
        (([0.0, INF], [1.0, 4.0, 2.0]), NAN),  # sin(inf) raises ValueError in Python
        (([0.0, 0.5], [1.0, -1.0, 2.0]), NAN),  # so does sqrt(-1)
        (([0.0, 0.5], [1.0, 4.0, 0.0]), 2.0),  # the fast body
    ]
    for args, want in cases:
        got = g(*args)[0]
        ref = float(f(*args))
        assert _bits([got]) == _bits([ref]) and _bits([got]) == _bits([want]), (args, got, ref)


SPECIAL = [NAN, INF, -INF, 1e300, -1e300]


@pytest.mark.parametrize("name", COMMITTED)
def test_generated_python_gives_the_c_ieee_results_at_non_finite_inputs(folders, name):
    ctx = folders[name]
    module, lib = ctx.module, ctx.lib
    fallbacks: dict[str, int] = {}
    originals = {fn: getattr(module, f"_{fn}_ieee") for fn in module.SIGNATURES}
    for fn, ieee in originals.items():  # count the calls of each IEEE body

        def counting(*a, _f=ieee, _n=fn):
            fallbacks[_n] = fallbacks.get(_n, 0) + 1
            return _f(*a)

        setattr(module, f"_{fn}_ieee", counting)
    cases = {"nonfinite": 0, "huge": 0}
    try:
        for fn, (ins, _outs) in module.SIGNATURES.items():
            base = _base_args(ctx.model, fn, seed=5)
            variants = []
            for i, (_arg, rows, cols) in enumerate(ins):
                for e in range(rows * cols):
                    for v in SPECIAL:
                        a = [list(b) for b in base]
                        a[i][e] = v
                        variants.append((f"{fn}: input {i} entry {e} = {v}", a, v))
            for v in (NAN, INF, -INF):
                variants.append((f"{fn}: every entry {v}", [[v] * len(b) for b in base], v))
            for where, a, v in variants:
                args = [b if len(b) > 1 else b[0] for b in a]
                got = _flat(getattr(module, fn)(*args))
                want = _flat(getattr(lib, fn)(*args))
                assert _bits(got) == _bits(want), (where, got, want)
                cases["huge" if math.isfinite(v) else "nonfinite"] += 1
    finally:
        for fn, ieee in originals.items():
            setattr(module, f"_{fn}_ieee", ieee)
    print(f"{name}: {cases} cases vs the C; IEEE fallback calls {fallbacks}")
    # the fallback bodies ran (inf in sin/cos raises in Python), for every function
    assert set(fallbacks) == set(module.SIGNATURES)
