"""Tests of the spec loader (regfb_codegen.load.loader) and the safe expressions (regfb_codegen.core.expr).

The paper spec must load with the numbers of Sec. 5.1; every file of the malformed corpus in
``tests/malformed/`` must give exactly one :class:`SpecError` with the key path, line and message
listed in ``tests/malformed/expected.yaml``; no injection may execute anything.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
import re
import zlib
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
import sympy as sp
import yaml

from regfb_codegen.core.expr import (
    FUNCTIONS,
    MAX_LENGTH,
    Expression,
    constant_value,
    parse_expression,
)
from regfb_codegen.errors import ExpressionError, SpecError
from regfb_codegen.load import load_spec
from regfb_codegen.spec import (
    BoxRegion,
    ExpressionRegion,
    JointRegion,
    Spec,
    SuperellipseRegion,
)

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_5_1_singularity.yaml"
MALFORMED = Path(__file__).resolve().parent / "malformed"
EXPECTED: dict[str, dict[str, Any]] = yaml.safe_load(
    (MALFORMED / "expected.yaml").read_text(encoding="utf-8")
)


# ----------------------------------------------------------------------------- helpers
def _line_matching(path: Path, pattern: str, occurrence: int = 1) -> int:
    """1-based line of the ``occurrence``-th line of ``path`` matching the regex ``pattern``."""
    hits = [
        i + 1
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines())
        if re.search(pattern, line)
    ]
    assert len(hits) >= occurrence, f"{pattern!r} not found {occurrence} times in {path}"
    return hits[occurrence - 1]


def _paper_data() -> dict[str, Any]:
    return yaml.safe_load(PAPER.read_text(encoding="utf-8"))


def _write(tmp_path: Path, data: dict[str, Any], name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _load_error(path: Path) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(str(path))
    return info.value


# ----------------------------------------------------------------------------- the paper spec
@pytest.fixture(scope="module")
def paper() -> Spec:
    return load_spec(str(PAPER))


def test_paper_spec_numbers(paper: Spec) -> None:
    assert paper.name == "paper_5_1_singularity"
    assert paper.robot.kind == "planar" and paper.robot.n == 2
    assert paper.r.kind == "joint" and paper.x.kind == "cartesian"
    assert paper.x.tool == (0.0, 0.0)
    assert paper.N == 4
    ext, internal = paper.reaching
    assert isinstance(ext, JointRegion) and isinstance(internal, JointRegion)
    assert (ext.side, ext.joint, ext.center) == ("external", 2, 0.0)
    assert ext.half_width == pytest.approx(math.pi / 15, rel=0, abs=1e-15)
    assert (internal.side, internal.joint) == ("internal", 2)
    assert internal.center == pytest.approx(math.pi, rel=0, abs=1e-15)
    assert internal.half_width == pytest.approx(math.pi / 10, rel=0, abs=1e-15)
    (feature,) = paper.features
    e = feature.external
    assert e.center == (0.0, 0.0) and e.semi_axes == (0.718, 0.718)
    assert e.order == 2 and e.kappa == 0.65
    assert 0 < e.weight.kappa < 1
    (i,) = feature.internal
    assert i.center == (0.0, 0.0) and i.semi_axes == (0.112, 0.112)
    assert i.order == 2 and i.kappa == 1.5
    assert feature.task.lower == (-0.51, -0.51) and feature.task.upper == (0.51, 0.51)
    tr = feature.trajectory
    assert tr.constant == (-0.35, 0.13)
    assert tr.varying == ("0.1*cos(0.4*t - pi/2)", "0.1*sin(0.4*t - pi/2)")
    assert tr.period == pytest.approx(2 * math.pi / 0.4, rel=0, abs=1e-14)
    assert len(paper.controller.K_s) == 2
    assert paper.adaptation.theta0 is None
    assert len(paper.simulation.q0) == 2 and len(paper.simulation.plant) == 2
    assert paper.codegen.real == "double"
    assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", paper.codegen.prefix)


def test_paper_spec_file_and_hash(paper: Spec) -> None:
    assert paper.file == str(PAPER)
    assert paper.sha256 == hashlib.sha256(PAPER.read_bytes()).hexdigest()
    rel = os.path.relpath(PAPER)
    assert load_spec(rel).file == rel


def test_paper_spec_lines(paper: Spec) -> None:
    expect = {
        "name": _line_matching(PAPER, r"^name:"),
        "potential.order": _line_matching(PAPER, r"^\s+order: 4\b"),
        "regions.reaching.external[0]": _line_matching(PAPER, r"^\s+- kind: joint", 1),
        "regions.reaching.external[0].half_width": _line_matching(PAPER, r"half_width: pi/15"),
        "regions.reaching.internal[0].half_width": _line_matching(PAPER, r"half_width: pi/10"),
        "regions.desired.external[0].kappa": _line_matching(PAPER, r"^\s+kappa: 0\.65\b"),
        "regions.desired.internal[0].kappa": _line_matching(PAPER, r"^\s+kappa: 1\.5\b"),
        "regions.desired.task.lower": _line_matching(PAPER, r"^\s+lower:"),
        "robot.links[1]": _line_matching(PAPER, r"^\s+- \{length:", 2),
        "robot.links[1].mass": _line_matching(PAPER, r"^\s+- \{length:", 2),
        "trajectory.period": _line_matching(PAPER, r"^\s+period:"),
        "trajectory.varying[1]": _line_matching(PAPER, r"^\s+varying:"),
        "codegen.prefix": _line_matching(PAPER, r"^\s+prefix:"),
    }
    for key, line in expect.items():
        assert paper.lines[key] == line, key
        assert paper.line_of(key) == line
    # a key below a recorded one falls back to its nearest parent
    assert (
        paper.line_of("regions.desired.external[0].kappa.x")
        == expect["regions.desired.external[0].kappa"]
    )
    err = paper.error("trajectory.period", "test")
    assert err.line == expect["trajectory.period"] and err.file == str(PAPER)


def test_defaults(tmp_path: Path) -> None:
    data = _paper_data()
    data["name"] = "my-robot.v2"
    for key in ("description", "codegen"):
        data.pop(key, None)
    for key in ("plant", "qd0", "rtol", "atol", "mode", "backend"):
        data["simulation"].pop(key, None)
    data["adaptation"].pop("theta0", None)
    del data["regions"]["reaching"]["internal"]
    del data["regions"]["desired"]["internal"]
    spec = load_spec(str(_write(tmp_path, data)))
    assert spec.description == ""
    assert spec.codegen.prefix == "regfb_my_robot_v2" and spec.codegen.real == "double"
    sim = spec.simulation
    assert sim.qd0 == (0.0, 0.0)
    assert (sim.rtol, sim.atol, sim.mode, sim.backend) == (1e-9, 1e-11, "sampled", "c")
    assert [(p.mass, p.com, p.inertia) for p in sim.plant] == [
        (k.mass, k.com, k.inertia) for k in spec.robot.links
    ]
    assert spec.adaptation.theta0 is None
    assert [r.side for r in spec.reaching] == ["external"]
    assert spec.features[0].internal == ()


def test_theta0_list_and_constant_expressions(tmp_path: Path) -> None:
    data = _paper_data()
    data["adaptation"]["theta0"] = [0.1, "pi/10", 3, 0.0]
    data["controller"]["k_p"] = "2*e"
    spec = load_spec(str(_write(tmp_path, data)))
    assert spec.adaptation.theta0 == pytest.approx((0.1, math.pi / 10, 3.0, 0.0))
    assert spec.controller.k_p == pytest.approx(2 * math.e)


def test_other_region_kinds(tmp_path: Path) -> None:
    """r = p (Cartesian) with a box (Eq. 15), a superellipse and an expression region."""
    data = _paper_data()
    data["task"]["r"] = {"kind": "cartesian", "tool": [0.0, 0.0]}
    data["regions"]["reaching"] = {
        "external": [
            {
                "kind": "box",
                "center": [-0.42, 0.13],
                "lower": [-0.48, 0.06],
                "upper": [-0.36, 0.19],
                "k_r": 3e-7,
            },
            {
                "kind": "superellipse",
                "center": [0, 0],
                "semi_axes": [0.5, 0.4],
                "order": 4,
                "k_r": 1,
            },
        ],
        "internal": [{"kind": "expression", "expression": "0.01 - r1**2 - r2**2", "k_r": 2}],
    }
    spec = load_spec(str(_write(tmp_path, data)))
    box, sup, expr = spec.reaching
    assert isinstance(box, BoxRegion) and box.lower == (-0.48, 0.06) and box.side == "external"
    assert isinstance(sup, SuperellipseRegion) and sup.order == 4 and sup.semi_axes == (0.5, 0.4)
    assert isinstance(expr, ExpressionRegion) and expr.side == "internal"
    assert expr.expression == "0.01 - r1**2 - r2**2"
    # q symbols are only allowed when r = q
    data["regions"]["reaching"]["internal"][0]["expression"] = "q1 - 1"
    err = _load_error(_write(tmp_path, data))
    assert isinstance(err, ExpressionError)
    assert err.key == "regions.reaching.internal[0].expression"
    assert "unknown name 'q1' (allowed: r1, r2, pi" in err.message
    # a joint region needs r = q
    data["regions"]["reaching"]["internal"] = [
        {"kind": "joint", "joint": 2, "center": "pi", "half_width": "pi/10", "k_r": 1}
    ]
    err = _load_error(_write(tmp_path, data))
    assert err.key == "regions.reaching.internal[0].kind" and "task.r.kind 'joint'" in err.message


def test_expression_region_with_q_symbols(tmp_path: Path) -> None:
    data = _paper_data()
    data["regions"]["reaching"]["internal"].append(
        {"kind": "expression", "expression": "(0.36*cos(q2) + r1 - q1)**2 - 0.01", "k_r": 1}
    )
    spec = load_spec(str(_write(tmp_path, data)))
    assert isinstance(spec.reaching[-1], ExpressionRegion)


def test_dimension_consistency(tmp_path: Path) -> None:
    data = _paper_data()
    data["robot"]["links"].append({"length": 0.2, "mass": 0.5, "com": [0.1, 0], "inertia": 0.01})
    err = _load_error(_write(tmp_path, data))  # K_s, q0, plant have 2 entries for 3 joints now
    assert err.key == "controller.K_s" and "3 joints" in err.message


# ----------------------------------------------------------------------------- errors
def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    err = _load_error(path)
    assert err.file == str(path) and "cannot read" in err.message


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("", 1, "empty document"),
        ("# only a comment\n", 1, "empty document"),
        ("42\n", 1, "found the number 42"),
        ("a: 1\n---\nb: 2\n", 2, "invalid YAML"),
        ("name: x\n1: 2\n", 2, "expected a string key, found the number 1"),
        ("name: &a x\n<<: {b: 1}\n", 2, "merge keys"),
        ("name: !custom x\n", 1, "could not determine a constructor"),
        ("name: 'ok'\nrobot: !!set {a, b}\n", 2, "unsupported YAML tag"),
    ],
)
def test_document_level_errors(tmp_path: Path, text: str, line: int, fragment: str) -> None:
    path = tmp_path / "doc.yaml"
    path.write_text(text, encoding="utf-8")
    err = _load_error(path)
    assert fragment in err.message and err.line == line and err.file == str(path)


def test_non_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"name: x\ndescription: caf\xe9\n")
    err = _load_error(path)
    assert err.line == 2 and "UTF-8" in err.message


def test_alias_bomb_is_bounded(tmp_path: Path) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    err = _load_error(path)
    assert "too large" in err.message


def test_corpus_index_is_complete() -> None:
    files = sorted(p.name for p in MALFORMED.glob("*.yaml") if p.name != "expected.yaml")
    assert files == sorted(EXPECTED)
    assert len(files) >= 25


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_corpus(name: str) -> None:
    want = EXPECTED[name]
    path = MALFORMED / name
    err = _load_error(path)
    assert type(err) in (SpecError, ExpressionError)
    assert err.__cause__ is None  # one error, not a chain
    assert err.file == str(path)
    assert err.key == want["key"], err.one_line()
    assert err.line == want["line"], err.one_line()
    assert want["message"] in err.message, err.one_line()
    # the one-line form is file:line: key: message
    key = f"{want['key']}: " if want["key"] else ""
    assert err.one_line() == f"{path}:{want['line']}: {key}{err.message}"
    assert str(err) == err.one_line()
    assert "\n" not in err.one_line()


@pytest.mark.parametrize("name", sorted(n for n, e in EXPECTED.items() if "marker" in e))
def test_injections_execute_nothing(name: str) -> None:
    marker = Path(EXPECTED[name]["marker"])
    if marker.exists():
        try:
            marker.unlink()
        except OSError:
            pytest.skip(f"cannot remove a stale {marker}")
    with pytest.raises(SpecError):
        load_spec(str(MALFORMED / name))
    assert not marker.exists()


# ----------------------------------------------------------------------------- expressions
@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1", 1.0),
        ("pi/15", math.pi / 15),
        ("2*pi/0.4", 2 * math.pi / 0.4),
        ("-e**2", -(math.e**2)),
        ("+3 - -2", 5.0),
        ("2**-1", 0.5),
        ("(1 + 2) * 3", 9.0),
        ("sqrt(16) + abs(-2) + floor(2.5) + ceil(2.5)", 4 + 2 + 2 + 3),
        ("atan2(1, 1)", math.pi / 4),
        ("min(3, 1, 2) + max(3, 1, 2)", 4.0),
        ("sign(-2) + sign(0) + sign(5)", 0.0),
        ("log(exp(1.5))", 1.5),
        ("1e-3", 1e-3),
    ],
)
def test_constant_value(text: str, value: float) -> None:
    assert constant_value(text) == pytest.approx(value, rel=1e-15, abs=1e-15)


def test_constant_value_numbers() -> None:
    assert constant_value(3) == 3.0 and constant_value(0.25) == 0.25
    for bad in (math.nan, math.inf, -math.inf, True, None, [1]):
        with pytest.raises(ExpressionError):
            constant_value(bad)  # type: ignore[arg-type]
    for bad in ("t", "1e308*10", "exp(1000)", "log(0)", "sqrt(-1)", "1/0", "10**10**10"):
        with pytest.raises(ExpressionError):
            constant_value(bad)


@pytest.mark.parametrize(
    ("text", "token"),
    [
        ("__import__('os').system('touch /tmp/regfb_pwned_unit')", "unknown name '__import__'"),
        ("().__class__.__bases__", "tuple '()'"),
        ("t.real", "attribute access '.real'"),
        ("sin.__call__(t)", "function 'sin' must be called"),
        ("x[0]", "unknown name 'x'"),
        ("t[0]", "subscript 't[0]'"),
        ("lambda: 1", "lambda 'lambda: 1'"),
        ("(lambda: 1)()", "lambda 'lambda: 1'"),
        ("[t for t in (1, 2)]", "list comprehension"),
        ("'os'", "string ''os''"),
        ("b'x'", "bytes"),
        ("True", "boolean 'True'"),
        ("1j", "complex number '1j'"),
        ("foo(t)", "unknown name 'foo'"),
        ("sin(t, t)", "function 'sin' takes 1 argument, found 2"),
        ("atan2(t)", "function 'atan2' takes 2 arguments, found 1"),
        ("min(t)", "function 'min' takes at least 2 arguments, found 1"),
        ("sin(x=t)", "keyword argument 'x=t'"),
        ("sin(*t)", "starred argument '*t'"),
        ("t(1)", "'t' is not a function"),
        ("pi(1)", "'pi' is not a function"),
        ("t ^ 2", "operator '^'"),
        ("t // 2", "operator '//'"),
        ("t % 2", "operator '%'"),
        ("not t", "operator 'not'"),
        ("~t", "operator '~'"),
        ("t < 1", "comparison 't < 1'"),
        ("t and 1", "boolean operator"),
        ("1 if t else 2", "conditional expression"),
        ("(t := 1)", "assignment expression"),
        ("f'{t}'", "f-string"),
        ("{1: 2}", "dict"),
        ("t; 1", "syntax error"),
        ("import os", "syntax error"),
        ("", "empty"),
        ("   ", "empty"),
        ("__builtins__", "unknown name '__builtins__'"),
        ("globals()", "unknown name 'globals'"),
        ("getattr(t, 'real')", "unknown name 'getattr'"),
        ("sin", "function 'sin' must be called"),
    ],
)
def test_rejections_name_the_token(text: str, token: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression(text, ["t"])
    assert token in info.value.message
    assert not Path("/tmp/regfb_pwned_unit").exists()


def test_unknown_name_lists_allowed() -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression("__import__", ["t"])
    assert "unknown name '__import__' (allowed: t, pi, e, sin, cos," in info.value.message
    assert all(f in info.value.message for f in FUNCTIONS)


def test_guards() -> None:
    with pytest.raises(ExpressionError, match="too long"):
        parse_expression("t" + "+t" * MAX_LENGTH, ["t"])
    with pytest.raises(ExpressionError, match="nested too deeply"):
        parse_expression("-(" * 150 + "t" + ")" * 150, ["t"])
    with pytest.raises(ExpressionError, match="nested too deeply"):
        parse_expression("+".join(["t"] * 500), ["t"])
    with pytest.raises(ExpressionError):
        parse_expression("(" * 500 + "t" + ")" * 500, ["t"])
    with pytest.raises(ExpressionError):
        parse_expression(5, ["t"])  # type: ignore[arg-type]
    with pytest.raises(ExpressionError):
        parse_expression("1\x00", [])
    with pytest.raises(ValueError):
        parse_expression("t", ["pi"])
    with pytest.raises(ValueError):
        parse_expression("t", ["sin"])
    with pytest.raises(ValueError):
        parse_expression("t", ["not-an-identifier"])


def test_expression_object() -> None:
    expr = parse_expression(" 0.1*cos(0.4*t - pi/2) ", ["x", "t", "y"])
    assert isinstance(expr, Expression)
    assert expr.text == "0.1*cos(0.4*t - pi/2)" and expr.symbols == ("t",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        expr.text = "1"  # type: ignore[misc]
    assert parse_expression("r2 + r1*r2", ["r1", "r2", "q1"]).symbols == ("r1", "r2")
    assert parse_expression("pi", ["t"]).symbols == ()
    with pytest.raises(ExpressionError, match="no value given for symbol 't'"):
        expr.evaluate({})
    with pytest.raises(ExpressionError, match="math domain error"):
        parse_expression("log(t)", ["t"]).evaluate({"t": -1.0})
    # a folded YAML string may contain line breaks
    assert parse_expression("1 +\n 2", []).evaluate() == 3.0
    assert issubclass(ExpressionError, SpecError)


AGREE = [
    "0.1*cos(0.4*x - pi/2) + 0.1*sin(0.4*y - pi/2)",
    "x**2 - 2*x*y + y**3 / 7",
    "exp(-x**2) * tanh(y) + sinh(x/3) - cosh(y/4)",
    "atan2(y, x) + atan(x) - tan(x/5)",
    "asin(x/3) + acos(y/3)",
    "log(1 + x**2) + sqrt(2 + y)",
    "abs(x - y) + min(x, y, 0.5) - max(x, -y)",
    "sign(x)*floor(3*y) + ceil(x - y)",
    "-x**-2 + (x*y)**2",
    "e**x - 2**y + x**4",
]


@pytest.mark.parametrize("text", AGREE)
def test_backends_agree(text: str) -> None:
    rng = np.random.default_rng(zlib.crc32(text.encode()))
    expr = parse_expression(text, ["x", "y"])
    xs, ys = ca.SX.sym("x"), ca.SX.sym("y")
    fun = ca.Function("f", [xs, ys], [expr.casadi({"x": xs, "y": ys})])
    sx, sy = sp.symbols("x y", real=True)
    sym = expr.sympy({"x": sx, "y": sy})
    for _ in range(25):
        x, y = (float(v) for v in rng.uniform(-1.9, 1.9, 2))
        if min(abs(x), abs(y)) < 1e-3 or abs(x - y) < 1e-3:
            continue
        m = expr.evaluate({"x": x, "y": y})
        c = float(fun(x, y))
        s = float(sym.subs({sx: x, sy: y}).evalf(30))
        assert c == pytest.approx(m, rel=1e-12, abs=1e-12)
        assert s == pytest.approx(m, rel=1e-12, abs=1e-12)


def test_backend_function_mapping() -> None:
    expr = parse_expression("abs(x) + min(x, y) + max(x, y) + sign(x)", ["x", "y"])
    cas = str(expr.casadi({"x": ca.SX.sym("x"), "y": ca.SX.sym("y")}))
    for name in ("fabs", "fmin", "fmax", "sign"):
        assert name in cas
    x, y = sp.symbols("x y")
    sym = expr.sympy({"x": x, "y": y})
    for cls in (sp.Abs, sp.Min, sp.Max, sp.sign):
        assert sym.has(cls)
    # exact constants in SymPy
    assert parse_expression("pi/15 + e + 1/2", []).sympy({}) == sp.pi / 15 + sp.E + sp.Rational(
        1, 2
    )


def test_casadi_types() -> None:
    expr = parse_expression("2*pi + t", ["t"])
    mx = ca.MX.sym("t")
    assert isinstance(expr.casadi({"t": mx}), ca.MX)
    assert isinstance(expr.casadi({"t": ca.SX.sym("t")}), ca.SX)
    const = parse_expression("2*pi", []).casadi({})
    assert isinstance(const, ca.SX) and float(ca.DM(const)) == pytest.approx(2 * math.pi)
    # the time derivative through CasADi AD
    ts = ca.SX.sym("t")
    d = ca.Function(
        "d", [ts], [ca.jacobian(parse_expression("0.1*sin(0.4*t)", ["t"]).casadi({"t": ts}), ts)]
    )
    assert float(d(0.0)) == pytest.approx(0.04)


def test_no_eval_in_expr_module() -> None:
    source = (ROOT / "regfb_codegen" / "core" / "expr.py").read_text(encoding="utf-8")
    assert not re.search(r"\b(eval|exec|compile)\s*\(", source)


def test_flow_style_lines(tmp_path: Path) -> None:
    """A spec written in flow style on one line has every key path on line 1."""
    data = copy.deepcopy(_paper_data())
    data.pop("description", None)
    path = tmp_path / "flow.yaml"
    path.write_text(yaml.safe_dump(data, default_flow_style=True, width=10**6), encoding="utf-8")
    spec = load_spec(str(path))
    assert set(spec.lines.values()) == {1}
    assert spec.features[0].external.kappa == 0.65


def _leaf_paths(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _leaf_paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _leaf_paths(v, (*path, i))
    return out


def test_random_mutations_give_only_spec_errors(tmp_path: Path) -> None:
    """Replacing any node of the paper spec by junk loads or raises SpecError, nothing else."""
    data = _paper_data()
    junk: list[Any] = [
        None,
        True,
        "x",
        [],
        {},
        -1,
        0,
        math.nan,
        "pi",
        [1, 2, 3],
        {"a": 1},
        "__import__('os')",
        1e300,
        2**70,
        "1e-9",
    ]
    rng = np.random.default_rng(20240601)
    paths = _leaf_paths(data)
    path_file = tmp_path / "mutant.yaml"
    for _ in range(60):
        where = paths[int(rng.integers(len(paths)))]
        value = copy.deepcopy(junk[int(rng.integers(len(junk)))])
        mutant: Any = copy.deepcopy(data)
        if not where:
            mutant = value
        else:
            cur = mutant
            for k in where[:-1]:
                cur = cur[k]
            cur[where[-1]] = value
        path_file.write_text(yaml.safe_dump(mutant), encoding="utf-8")
        try:
            load_spec(str(path_file))
        except SpecError as err:
            assert err.file == str(path_file) and err.line is not None


@pytest.mark.parametrize(
    ("name", "fragment"),
    [
        ("abc\n", "folder name"),
        (".hidden", "folder name"),
        ("a/b", "folder name"),
        ("x" * 40, "set codegen.prefix"),
    ],
)
def test_bad_names(tmp_path: Path, name: str, fragment: str) -> None:
    data = _paper_data()
    data["name"] = name
    data.pop("codegen", None)
    err = _load_error(_write(tmp_path, data))
    assert err.key == "name" and fragment in err.message


@pytest.mark.parametrize("bad", ["[1]", "{a: 1}", "3"])
def test_camera_model_of_the_wrong_type_is_a_located_error(tmp_path, bad):
    # a camera model that is not a name (a list or a mapping cannot even be looked up as a key)
    src = (ROOT / "specs" / "paper_5_2_field_of_view.yaml").read_text(encoding="utf-8")
    lines = src.splitlines(keepends=True)
    assert lines[45].strip() == "model: affine"
    lines[45] = lines[45].replace("model: affine", f"model: {bad}")
    path = tmp_path / "bad_camera.yaml"
    path.write_text("".join(lines), encoding="utf-8")
    with pytest.raises(SpecError) as e:
        load_spec(str(path))
    assert e.value.key == "task.x.camera.model" and e.value.line == 46
    assert "affine" in str(e.value) and "pinhole" in str(e.value)
