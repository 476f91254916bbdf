"""Hostile input to the command line: every failure is one line on stderr and a true exit status.

The contract (``regfb_codegen/cli.py``, ``docs/spec.md`` "Limits"): exit 2 for bad input (the spec,
an argument, a tool the environment names), 1 for a failed check (a diverged run among them), 3
for an internal error (asking for a report), 130 for Ctrl-C; never a traceback unless
``REGFB_DEBUG=1``. Most cases fail while the spec is loaded and run ``main()`` in-process; a few
run ``python -m regfb_codegen`` to prove that nothing else reaches stderr.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import cli
from regfb_codegen.core import limits
from regfb_codegen.errors import CheckFailed, GenerationError, OutputError, SpecError, ToolError

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"
SPEC52 = ROOT / "specs" / "paper_5_2_field_of_view.yaml"
BASE = SPEC.read_text(encoding="utf-8")


def _line_of(text: str, needle: str) -> int:
    """1-based line of the first line of ``text`` containing ``needle`` (found independently of
    the loader's own line bookkeeping)."""
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def _mutated(old: str, new: str, base: str = BASE) -> str:
    assert base.count(old) == 1, old
    return base.replace(old, new)


def run_main(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line(err: str) -> str:
    assert "Traceback" not in err
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --------------------------------------------------------------------------------------------
# hostile specs: each writes a file into tmp_path and names the command line to run on it.
# A case is (id, file text or bytes or a maker, command, exit status, substrings of the line,
# the line the message must name or None).
_NEST = "a: " + "[" * 10_000 + "]" * 10_000 + "\n"
_NEST_MAP = "a: " + "{a: " * 10_000 + "1" + "}" * 10_000 + "\n"
_BOMB = "a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 10))
_D300 = "9" * 300
_LINK = "    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}\n"
_PLANT = "    - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}\n"


def _links(n: int) -> str:
    text = _mutated(_LINK, _LINK * (n - 1))
    text = _mutated(_PLANT, _PLANT * (n - 1), text)
    return text


def _planar_arm(n: int) -> str:
    """The 5.1 spec with n links (a valid spec of the symbolic-Lagrangian kind)."""
    text = _links(n)
    for old, new in (("q0: [1.6266085, 0.0270418]", f"q0: [1.6, {', '.join(['0.2'] * (n - 1))}]"),
                     ("qd0: [0.0, 0.0]", f"qd0: [{', '.join(['0.0'] * n)}]"),
                     ("K_s: [0.01, 0.01]", f"K_s: [{', '.join(['0.01'] * n)}]")):
        text = _mutated(old, new, text)
    return text


def _reaching(n: int) -> str:
    one = ("      - kind: joint\n        joint: 1\n        center: 0\n        half_width: 0.1\n"
           "        k_r: 1\n")
    return _mutated("    internal:\n      # Eq. (8)", "    internal:\n" + one * n + "      # Eq. (8)")


def _points(n: int) -> str:
    """x = n Cartesian feature points (the cap counts them before anything else of them)."""
    pts = ", ".join(["{link: 2}"] * n)
    return _mutated("  x: {kind: cartesian}", f"  x: {{kind: cartesian, points: [{pts}]}}")


SPEC_CASES: list[tuple[str, Callable[[], str | bytes], list[str], int, tuple[str, ...],
                       str | None]] = [
    ("yaml_nested_lists_10000", lambda: _NEST, ["generate"], 2,
     ("nested too deeply", f"at most {limits.MAX_YAML_NESTING} levels"), None),
    ("yaml_nested_mappings_10000", lambda: _NEST_MAP, ["lint"], 2, ("nested too deeply",), None),
    ("yaml_alias_bomb", lambda: _BOMB, ["generate"], 2,
     ("too large", f"{limits.MAX_YAML_NODES} nodes"), None),
    ("yaml_top_level_list", lambda: "- a\n- b\n", ["generate"], 2,
     ("expected a mapping of the spec sections", "found a list of 2 entries"), None),
    ("yaml_empty_file", lambda: "", ["simulate"], 2, ("found an empty document",), None),
    ("yaml_binary_garbage", lambda: bytes(range(256)) * 8, ["verify"], 2,
     ("expected UTF-8 text, found the byte 0x80",), None),
    ("yaml_syntax_error", lambda: "name: [unclosed\n", ["analyze"], 2, ("invalid YAML",), None),
    ("int300_number_field", lambda: _mutated("k_p: 0.1", f"k_p: {_D300}"), ["generate"], 2,
     ("controller.k_p:", "at most 1e+15 in magnitude", "an integer of 300 digits"), f"k_p: {_D300}"),
    ("int300_integer_field_order", lambda: _mutated("order: 4 ", f"order: {'8' * 300} "),
     ["generate"], 2, ("potential.order:", f"at most {limits.MAX_ORDER}",
                       "an integer of 300 digits"), "order: 888"),
    ("int300_odd_order", lambda: _mutated("order: 4 ", f"order: {_D300} "),
     ["generate"], 2, ("potential.order:", "expected an even integer",
                       "an integer of 300 digits"), "order: 999"),
    ("int300_integer_field_joint", lambda: _mutated("joint: 2\n        center: 0\n",
                                                    f"joint: {_D300}\n        center: 0\n"),
     ["generate"], 2, ("regions.reaching.external[0].joint:", "1 <= joint <= 2",
                       "an integer of 300 digits"), "joint: 999"),
    ("int300_vector_entry", lambda: _mutated("K_s: [0.01, 0.01]", f"K_s: [0.01, {_D300}]"),
     ["generate"], 2, ("controller.K_s[1]:", "at most 1e+15 in magnitude"), "K_s: [0.01, 999"),
    ("int300_constant_expression", lambda: _mutated("half_width: pi/15", f"half_width: '{_D300}/15'"),
     ["generate"], 2, ("regions.reaching.external[0].half_width:", "at most 1e+15 in magnitude"),
     "half_width: '999"),
    ("int300_integer_field_link", lambda: _mutated("  x: {kind: cartesian}",
                                                       f"  x: {{kind: cartesian, link: {_D300}}}"),
     ["generate"], 2, ("task.x.link:", "1 <= link <= 2", "an integer of 300 digits"), "link: 999"),
    ("int300_seed", lambda: _mutated("      seed: 1\n", f"      seed: {_D300}\n",
                                     SPEC52.read_text(encoding="utf-8")),
     ["generate"], 2, ("simulation.sensors.x.seed:", f"at most {limits.MAX_SEED}"), "seed: 999"),
    ("int5000_beyond_python_int_parsing", lambda: _mutated("k_p: 0.1", "k_p: " + "7" * 5000),
     ["generate"], 2, ("controller.k_p:", "an integer of 5000 digits"), "k_p: 777"),
    ("float_1e309", lambda: _mutated("k_p: 0.1", "k_p: 1.0e+309"), ["generate"], 2,
     ("controller.k_p:", "expected a finite number with k_p > 0, found inf"), "k_p: 1.0e+309"),
    ("expression_1e309", lambda: _mutated("k_p: 0.1", "k_p: 1e309"), ["generate"], 2,
     ("controller.k_p:", "not finite"), "k_p: 1e309"),
    ("links_20", lambda: _links(20), ["generate"], 2,
     ("robot.links:", f"at most {limits.MAX_LINKS} links, found 20"), "  links:"),
    ("operations_planar_10_links", lambda: _planar_arm(10), ["generate"], 2,
     ("the generated function 'controller' would have", f"at most {limits.MAX_OPERATIONS:,} "
      "are allowed"), None),
    ("feature_points_many", lambda: _points(limits.MAX_FEATURE_POINTS + 1), ["generate"], 2,
     ("task.x.points:", f"at most {limits.MAX_FEATURE_POINTS} feature points"), "points:"),
    ("reaching_regions_many", lambda: _reaching(limits.MAX_REGIONS), ["generate"], 2,
     ("regions.reaching.internal:", f"at most {limits.MAX_REGIONS} r-regions"), "    internal:"),
    ("region_order_1e9", lambda: _mutated("order: 2               # n_E1", "order: 1000000000"),
     ["generate"], 2, ("regions.desired.external[0].order:", f"at most {limits.MAX_ORDER}",
                       "found 1,000,000,000"), "order: 1000000000"),
    ("region_order_float_1e9", lambda: _mutated("order: 2               # n_I11", "order: 1.0e+9"),
     ["generate"], 2, ("regions.desired.internal[0].order:", "found 1,000,000,000"),
     "order: 1.0e+9"),
    # a trajectory that repeats with the huge period (else the periodicity check answers first)
    ("period_1e12", lambda: _mutated(
        'varying: ["0.1*cos(0.4*t - pi/2)", "0.1*sin(0.4*t - pi/2)"]\n  period: 2*pi/0.4',
        'varying: ["0.1*cos(2*pi*t/1e12 - pi/2)", "0.1*sin(2*pi*t/1e12 - pi/2)"]\n'
        '  period: 1.0e+12'), ["generate"], 2,
     ("trajectory.period:", "control steps per trajectory period"), "period: 1.0e+12"),
    ("duration_minus_1", lambda: _mutated("duration: 60", "duration: -1"), ["simulate"], 2,
     ("simulation.duration:", "duration > 0", "found -1"), "duration: -1"),
    ("duration_0", lambda: _mutated("duration: 60", "duration: 0"), ["simulate"], 2,
     ("simulation.duration:", "found 0"), "duration: 0"),
    ("duration_nan", lambda: _mutated("duration: 60", "duration: .nan"), ["simulate"], 2,
     ("simulation.duration:", "finite", "nan"), "duration: .nan"),
    ("duration_inf", lambda: _mutated("duration: 60", "duration: .inf"), ["simulate"], 2,
     ("simulation.duration:", "finite", "inf"), "duration: .inf"),
    ("duration_1e12", lambda: _mutated("duration: 60", "duration: 1.0e12"), ["simulate"], 2,
     ("simulation.duration:", f"at most {limits.MAX_STEPS:,} control steps"), "duration: 1.0e12"),
    ("duration_below_one_step", lambda: _mutated("duration: 60", "duration: 1.0e-6"),
     ["simulate"], 2, ("simulation.duration:", "at least one control step"), "duration: 1.0e-6"),
    ("rate_1e-300", lambda: _mutated("rate_hz: 1000", "rate_hz: 1.0e-300"), ["analyze"], 2,
     ("simulation.rate_hz:", "found 1e-300"), "rate_hz: 1.0e-300"),
    ("rate_1e12", lambda: _mutated("rate_hz: 1000", "rate_hz: 1.0e12"), ["simulate"], 2,
     ("simulation.rate_hz:", "found 1e+12"), "rate_hz: 1.0e12"),
]


@pytest.mark.parametrize("make,command,status,needles,line_of",
                         [pytest.param(*c[1:], id=c[0]) for c in SPEC_CASES])
def test_hostile_spec(tmp_path, capsys, make, command, status, needles, line_of):
    content = make()
    path = tmp_path / "hostile.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    argv = [command[0], str(path), *command[1:]]
    if command[0] == "generate":
        argv += ["-o", str(tmp_path / "out")]
    if command[0] == "simulate":
        argv += ["--out", str(tmp_path / "runs")]
    code, out, err = run_main(capsys, argv)
    line = assert_one_line(err)
    assert code == status, line
    assert line.startswith(f"regfb: error: {path}:"), line
    for needle in needles:
        assert needle in line, (needle, line)
    if line_of is not None:
        assert line.startswith(f"regfb: error: {path}:{_line_of(content, line_of)}: "), line
    assert not (tmp_path / "out").exists() and not (tmp_path / "runs").exists()


# --------------------------------------------------------------------------------------------
# hostile arguments (the spec is the committed one; the arguments are checked before any work)
ARG_CASES: list[tuple[str, list[str], tuple[str, ...]]] = [
    ("verify_samples_0", ["verify", str(SPEC), "--samples", "0"], ("--samples must be >= 1",)),
    ("verify_samples_minus_5", ["verify", str(SPEC), "--samples", "-5"], ("found -5",)),
    ("verify_samples_1e12", ["verify", str(SPEC), "--samples", str(10**12)],
     (f"at most {limits.MAX_VERIFY_SAMPLES:,}", "found 1,000,000,000,000")),
    ("verify_samples_not_int", ["verify", str(SPEC), "--samples", "10**12"],
     ("regfb verify: error: argument --samples: invalid int value",)),
    ("lint_samples_huge", ["lint", str(SPEC), "--samples", str(10**9)],
     (f"at most {limits.MAX_LINT_SAMPLES:,}",)),
    ("lint_samples_5", ["lint", str(SPEC), "--samples", "5"], ("--samples must be >= 10",)),
    ("analyze_rate_1e-300", ["analyze", str(SPEC), "--rate", "1e-300"],
     ("--rate:", f"{limits.MIN_RATE_HZ:g} <= rate", "found 1e-300")),
    ("analyze_rate_0", ["analyze", str(SPEC), "--rate", "0"], ("--rate must be a positive",)),
    ("analyze_rate_nan", ["analyze", str(SPEC), "--rate", "nan"], ("found nan",)),
    ("analyze_rate_inf", ["analyze", str(SPEC), "--rate", "inf"], ("found inf",)),
    ("analyze_rate_1e12", ["analyze", str(SPEC), "--rate", "1e12"], ("found 1e+12",)),
    ("analyze_t0_inf", ["analyze", str(SPEC), "--t0", "inf"], ("--t0 must be a finite time",)),
    ("simulate_duration_minus_1", ["simulate", str(SPEC), "--duration=-1"],
     ("--duration must be a positive number", "found -1")),
    ("simulate_duration_0", ["simulate", str(SPEC), "--duration", "0"], ("found 0",)),
    ("simulate_duration_nan", ["simulate", str(SPEC), "--duration", "nan"], ("found nan",)),
    ("simulate_duration_inf", ["simulate", str(SPEC), "--duration", "inf"], ("found inf",)),
    ("simulate_duration_1e12", ["simulate", str(SPEC), "--duration", "1e12"],
     (f"at most {limits.MAX_STEPS:,} control steps", "found 1e+15", "1000 Hz")),
    ("simulate_duration_1e-9", ["simulate", str(SPEC), "--duration", "1e-9"],
     ("at least one control step",)),
    ("simulate_duration_garbage", ["simulate", str(SPEC), "--duration", "soon"],
     ("argument --duration: invalid float value: 'soon'",)),
    ("simulate_q0_garbage", ["simulate", str(SPEC), "--q0", "garbage"],
     ("--q0 expects 2 comma-separated joint angles", "found 1")),
    ("simulate_q0_symbol", ["simulate", str(SPEC), "--q0", "__import__('os'),0"],
     ("--q0: joint 1:",)),
    ("simulate_q0_huge", ["simulate", str(SPEC), "--q0", f"{_D300},0"],
     ("--q0: joint 1: at most 1e+15 in magnitude",)),
    ("simulate_backend_unknown", ["simulate", str(SPEC), "--backend", "fortran"],
     ("invalid choice: 'fortran'",)),
    ("unknown_command", ["frobnicate"], ("invalid choice: 'frobnicate'",)),
    ("no_command", [], ("the following arguments are required: command",)),
]


@pytest.mark.parametrize("argv,needles", [pytest.param(*c[1:], id=c[0]) for c in ARG_CASES])
def test_hostile_arguments(tmp_path, capsys, monkeypatch, argv, needles):
    monkeypatch.chdir(tmp_path)  # nothing may be written (runs/, generated/)
    code, out, err = run_main(capsys, argv)
    line = assert_one_line(err)
    assert code == 2, line
    for needle in needles:
        assert needle in line, (needle, line)
    assert list(tmp_path.iterdir()) == []


def test_unknown_spec_path(tmp_path, capsys):
    code, _, err = run_main(capsys, ["generate", str(tmp_path / "nope.yaml")])
    line = assert_one_line(err)
    assert code == 2 and "nope.yaml: cannot read the spec file: No such file" in line


def test_spec_is_a_folder(tmp_path, capsys):
    code, _, err = run_main(capsys, ["lint", str(tmp_path)])
    line = assert_one_line(err)
    assert code == 2 and f"{tmp_path}: cannot read the spec file: Is a directory" in line


def test_spec_too_large(tmp_path, capsys):
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * limits.MAX_FILE_BYTES + "\n")
    code, _, err = run_main(capsys, ["generate", str(path)])
    assert code == 2 and f"larger than {limits.MAX_FILE_BYTES} bytes" in assert_one_line(err)


# --------------------------------------------------------------------------------------------
# the exit status of each error class, and internal errors
@pytest.mark.parametrize("exc,status,needles", [
    pytest.param(ZeroDivisionError("division by zero"), 3,
                 ("regfb: internal error: ZeroDivisionError: division by zero",
                  "please report it with the spec", "REGFB_DEBUG=1"), id="bug"),
    pytest.param(RecursionError("maximum recursion depth exceeded"), 3,
                 ("internal error: RecursionError",), id="recursion"),
    pytest.param(MemoryError(), 3, ("internal error: out of memory",), id="memory"),
    pytest.param(GenerationError("emitter choked\nsecond line\nthird"), 3,
                 ("internal error: GenerationError: emitter choked",), id="generation_error"),
    pytest.param(KeyError("theta"), 3, ("internal error: KeyError: 'theta'",), id="key_error"),
    pytest.param(ToolError("C compiler 'nocc' not found (install gcc or set CC)"), 2,
                 ("regfb: error: C compiler 'nocc' not found",), id="tool_error"),
    pytest.param(OutputError("cannot write /x: disk full"), 2,
                 ("regfb: error: cannot write /x: disk full",), id="output_error"),
    pytest.param(CheckFailed("3 differences"), 1, ("regfb: check failed: 3 differences",),
                 id="check_failed"),
    pytest.param(SpecError("bad", file="s.yaml", line=3, key="a.b"), 2,
                 ("regfb: error: s.yaml:3: a.b: bad",), id="spec_error"),
    pytest.param(PermissionError(13, "Permission denied", "runs"), 2,
                 ("regfb: error: [Errno 13] Permission denied: 'runs'",), id="os_error"),
    pytest.param(KeyboardInterrupt(), 130, ("regfb: interrupted",), id="ctrl_c"),
])
def test_error_class_exit_status(capsys, monkeypatch, exc, status, needles):
    def boom(*_a, **_k):
        raise exc

    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    monkeypatch.setattr("regfb_codegen.load.load_spec", boom)
    code, out, err = run_main(capsys, ["lint", str(SPEC)])
    line = assert_one_line(err)
    assert code == status, line
    for needle in needles:
        assert needle in line, (needle, line)
    assert out == ""


def test_multi_line_message_is_one_line(capsys, monkeypatch):
    msg = ("compile failed (gcc -c x.c):\nx.c: In function 'f':\nx.c:3:5: error: 'y' undeclared\n"
           "x.c:4:1: note: each undeclared identifier")

    def boom(*_a, **_k):
        raise ToolError(msg)

    monkeypatch.setattr("regfb_codegen.load.load_spec", boom)
    code, _, err = run_main(capsys, ["lint", str(SPEC)])
    line = assert_one_line(err)
    assert code == 2
    assert line.startswith("regfb: error: compile failed (gcc -c x.c): | x.c:3:5: error: 'y'")
    assert "(2 more lines; REGFB_DEBUG=1 shows them)" in line


def test_debug_env_prints_the_traceback(capsys, monkeypatch):
    def boom(*_a, **_k):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    monkeypatch.setattr("regfb_codegen.load.load_spec", boom)
    code, _, err = run_main(capsys, ["lint", str(SPEC)])
    assert code == 3
    assert "Traceback (most recent call last)" in err and "in boom" in err
    assert err.strip().splitlines()[-1].startswith("regfb: internal error: ZeroDivisionError")


# --------------------------------------------------------------------------------------------
# subprocesses: nothing but the one line reaches stderr
def _regfb(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None,
           code: str | None = None) -> subprocess.CompletedProcess[str]:
    full = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    full.pop(cli.DEBUG_ENV, None)
    full.update(env or {})
    cmd = [sys.executable, "-c", code, *args] if code else [sys.executable, "-m", "regfb_codegen",
                                                          *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd or ROOT, env=full,
                          timeout=600)


def test_subprocess_nested_yaml(tmp_path):
    path = tmp_path / "nest.yaml"
    path.write_text(_NEST)
    p = _regfb("generate", str(path), "-o", str(tmp_path / "out"))
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr == f"regfb: error: {path}:1: the document is nested too deeply (at most " \
                       f"{limits.MAX_YAML_NESTING} levels of mappings and lists)\n"


def test_subprocess_bad_argument():
    p = _regfb("verify", str(SPEC), "--samples", "lots")
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr == ("regfb verify: error: argument --samples: invalid int value: 'lots' "
                        "(see 'regfb verify --help')\n")


def test_subprocess_internal_error():
    code = ("import sys, regfb_codegen.load as s\n"
            "def boom(*a, **k):\n    return [][1]\n"
            "s.load_spec = boom\n"
            "from regfb_codegen.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    p = _regfb("lint", str(SPEC), code=code)
    assert p.returncode == 3 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert p.stderr.startswith("regfb: internal error: IndexError: list index out of range; this "
                               "is a bug of regfb, please report it with the spec")


def test_subprocess_missing_c_compiler(tmp_path):
    """``CC`` naming no compiler: the C backend cannot be built, bad input (the environment)."""
    p = _regfb("simulate", str(SPEC), "--backend", "c", "--generated", str(tmp_path / "none"),
               "--out", str(tmp_path / "runs"),
               env={"CC": "regfb-no-such-cc", "REGFB_CACHE_DIR": str(tmp_path / "cache")})
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "C compiler 'regfb-no-such-cc' not found (install gcc or set CC)" in p.stderr
    assert not (tmp_path / "runs").exists()


def test_subprocess_cross_compiler_not_for_cortex_m4(tmp_path):
    """``CROSS=`` makes ``gcc`` (the host compiler) the Cortex-M4 compiler of the size and
    stack measurement of ``regfb measure-target``: refused with the tool named, exit 2, and the
    manifest left as it was. ``regfb generate`` runs no cross compiler, so it does not care."""
    out = tmp_path / "gen"
    p = _regfb("generate", str(SPEC), "-o", str(out), env={"CROSS": ""})
    assert p.returncode == 0, p.stderr
    before = (out / "manifest.json").read_bytes()
    p = _regfb("measure-target", "--sizes-only", str(SPEC), "-o", str(out), env={"CROSS": ""})
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "gcc (CROSS='') is not a working Cortex-M4 cross compiler" in p.stderr
    assert "unrecognized command-line option" in p.stderr and "set CROSS" in p.stderr
    assert (out / "manifest.json").read_bytes() == before


def test_missing_cross_compiler_is_a_tool_error(monkeypatch, tmp_path):
    """A cross compiler that is not installed (``CROSS`` naming nothing, or a PATH without it)
    is a tool error of the size measurement (``regfb measure-target`` exits 2 naming the
    packages to install)."""
    from regfb_codegen.emit import firmware_report as fw

    monkeypatch.setenv("CROSS", "regfb-nonexistent-")
    with pytest.raises(fw.FirmwareToolError, match="missing Cortex-M4 tools: regfb-nonexistent-gcc"):
        fw.measure_controller({}, "p")
    monkeypatch.delenv("CROSS")
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no tool at all
    with pytest.raises(fw.FirmwareToolError, match="apt-get install -y gcc-arm-none-eabi"):
        fw.measure_controller({}, "p")
    with pytest.raises(fw.FirmwareToolError, match="missing Cortex-M4 tools: arm-none-eabi-gcc"):
        fw.require_tools()
    assert issubclass(fw.FirmwareToolError, ToolError)  # regfb exits 2 on it


# --------------------------------------------------------------------------------------------
# a diverged run: exit 1 without simulation.checks, and a figure that says so
def _diverging_spec(tmp_path: Path) -> Path:
    text = _mutated("k_p: 0.1", "k_p: 1000")  # far too stiff: blows up within 50 ms
    text = _mutated("duration: 60", "duration: 0.3", text)
    start = text.index("  checks:")
    end = text.index("  rate_hz:")
    text = text[:start] + text[end:]
    assert "checks" not in text
    path = tmp_path / "diverging.yaml"
    path.write_text(text)
    return path


def test_diverged_run_exits_1_without_checks(tmp_path, capsys):
    path = _diverging_spec(tmp_path)
    runs = tmp_path / "runs"
    code, out, err = run_main(capsys, ["simulate", str(path), "--backend", "symbolic", "--out",
                                       str(runs), "--json"])
    line = assert_one_line(err)
    assert code == 1
    assert line.startswith("regfb: check failed: the run diverged: non-finite controller output "
                           "at t = ")
    import json

    metrics = json.loads(out)
    assert metrics["diverged"] is True and metrics["success"] is False
    assert metrics["duration"] < 0.3 and metrics["checks_failed"] == [line[len("regfb: check failed: "):]]
    png = runs / "paper_5_1_singularity_symbolic_sampled.png"
    assert png.is_file() and png.stat().st_size > 10_000


def test_divergence_names_the_first_non_finite_sample():
    from regfb_codegen.run.simulation import divergence

    t = np.arange(5) * 0.1
    q = np.zeros((5, 2))
    tau = np.zeros((5, 2))
    assert divergence(t, {"q": q, "tau": tau}) is None
    tau[3, 1] = np.nan
    q[4, 0] = np.inf
    assert divergence(t, {"q": q, "tau": tau}) == "non-finite tau at t = 0.3 s"
    q[2, 0] = -np.inf
    assert divergence(t, {"q": q, "tau": tau}) == "non-finite q at t = 0.2 s"


@pytest.fixture(scope="module")
def p51_model():
    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build

    return build(load_spec(SPEC))


def _result(model, n: int = 200):
    from regfb_codegen.run.simulation import SimulationResult

    t = np.arange(n) * 1e-3
    q = np.column_stack([np.linspace(1.6, 1.2, n), np.linspace(0.03, 0.5, n)])
    th = np.tile(np.asarray(model.theta_hat0, dtype=float), (n, 1))
    x = np.column_stack([0.72 * np.cos(q[:, 0]), 0.72 * np.sin(q[:, 0])])
    diag = {"x": x, "x_d": x + 0.01, "x_d_nominal": x + 0.01, "V": np.linspace(10, 1, n),
            "Vdot": -np.ones(n), "r_active": np.ones(n), "x_active": np.zeros(n),
            "w": np.ones(n)}
    return SimulationResult(t=t, q=q, qd=np.zeros_like(q), theta_hat=th, tau=np.zeros_like(q),
                            theta_hat_dot=np.zeros_like(th), diagnostics=diag,
                            metrics={"success": True, "diverged": False}, backend="symbolic",
                            mode="sampled", spec_name="paper_5_1_singularity")


def test_plot_of_a_run_on_its_way_to_overflow(tmp_path, p51_model, monkeypatch):
    """Matplotlib's limit arithmetic overflows on a span of +-1e308 and refuses inf (without the
    masking plot_result raised OverflowError / ValueError "Axis limits cannot be NaN or Inf"):
    such values are left out of every panel, the figure is still written, and its title says
    that the run diverged and that values were left out."""
    from matplotlib.figure import Figure

    from regfb_codegen.tools.plotting import plot_result

    titles: list[tuple[str, str]] = []
    orig = Figure.suptitle

    def spy(self, text, **kw):
        titles.append((text, kw.get("color", "")))
        return orig(self, text, **kw)

    monkeypatch.setattr(Figure, "suptitle", spy)
    res = _result(p51_model)
    hidden = 0
    for arr, value in ((res.q, 1e308), (res.tau, np.inf), (res.diagnostics["x"], np.nan),
                       (res.diagnostics["V"], 1e308), (res.diagnostics["w"], np.inf)):
        rows = arr.reshape(arr.shape[0], -1)
        rows[-2], rows[-1] = value, -value
        hidden += 2 * rows.shape[1]
    res.metrics.update(success=False, diverged=True,
                       message="non-finite controller output at t = 0.199 s")
    png = plot_result(res, p51_model, str(tmp_path / "run.png"), dpi=40)
    assert Path(png).stat().st_size > 5_000
    text, color = titles[-1]
    assert "DIVERGED: non-finite controller output at t = 0.199 s" in text and color == "red"
    # x is NaN: x and the error |x - x_d| (and r(q) where q is hidden) are left out too
    assert "value(s) not finite or beyond 1e+100 in magnitude are not drawn" in text
    assert int(text.rsplit("\n", 1)[1].split()[0]) >= hidden


def test_plot_title_of_a_good_run(tmp_path, p51_model, monkeypatch):
    from matplotlib.figure import Figure

    from regfb_codegen.tools.plotting import plot_result

    titles: list[tuple[str, str]] = []
    orig = Figure.suptitle
    monkeypatch.setattr(Figure, "suptitle",
                        lambda self, text, **kw: titles.append((text, kw.get("color")))
                        or orig(self, text, **kw))
    plot_result(_result(p51_model), p51_model, str(tmp_path / "ok.png"), dpi=40)
    assert "DIVERGED" not in titles[-1][0] and "not drawn" not in titles[-1][0]
    assert titles[-1][1] == "black"


# --------------------------------------------------------------------------------------------
# the operation cap after building, and the firmware test vectors
def test_operation_cap(p51_model, monkeypatch):
    count = int(p51_model.functions["controller"].n_instructions())
    monkeypatch.setattr(limits, "MAX_OPERATIONS", count - 1)
    with pytest.raises(SpecError) as exc:
        limits.check_model_size(p51_model)
    assert exc.value.file == str(SPEC)
    assert f"would have {count:,} operations, at most {count - 1:,}" in exc.value.message
    monkeypatch.setattr(limits, "MAX_OPERATIONS", count + 10**6)
    limits.check_model_size(p51_model)


# --------------------------------------------------------------------------------------------
# bench finds its NumPy reference after a non-editable install
def test_numpy_reference_is_a_package_module():
    import regfb_codegen
    from regfb_codegen.tools.bench import REFERENCE_PATH, load_reference

    assert REFERENCE_PATH == Path(regfb_codegen.__file__).parent / "checks" / "numpy_reference.py"
    ref, why = load_reference(SPEC)
    assert ref is not None, why


def test_numpy_reference_missing_fails_the_bench_check(tmp_path, monkeypatch):
    from regfb_codegen.tools.bench import reference

    monkeypatch.setattr(reference, "REFERENCE_PATH", tmp_path / "gone.py")
    ref, why = reference.load_reference(SPEC)
    assert ref is None and why.startswith(reference.REFERENCE_MISSING)


def test_wheel_install_finds_the_numpy_reference(tmp_path):
    """``pip install .`` (a real, non-editable install into a target folder, dependencies from
    this environment): the installed package has the reference and loads it for the 5.1 spec
    from a working directory outside the repository."""
    target = tmp_path / "site"
    p = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                        str(target), str(ROOT)], capture_output=True, text=True, timeout=600,
                       cwd=tmp_path)
    if p.returncode != 0 and "setuptools" in p.stderr and (
            "Could not find a version" in p.stderr or "network" in p.stderr.lower()):
        pytest.skip("the build backend (setuptools>=77) cannot be fetched: no index reachable")
    assert p.returncode == 0, p.stderr
    assert (target / "regfb_codegen" / "checks" / "numpy_reference.py").is_file()
    code = ("import sys, regfb_codegen\n"
            "from regfb_codegen.tools.bench import REFERENCE_PATH, load_reference\n"
            "assert regfb_codegen.__file__.startswith(sys.argv[1]), regfb_codegen.__file__\n"
            "ref, why = load_reference(sys.argv[2])\n"
            "assert ref is not None, why\n"
            "print(REFERENCE_PATH)\n")
    env = dict(os.environ, PYTHONPATH=str(target))
    p = subprocess.run([sys.executable, "-c", code, str(target), str(SPEC)], capture_output=True,
                       text=True, cwd=tmp_path, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(target / "regfb_codegen" / "checks" / "numpy_reference.py")
