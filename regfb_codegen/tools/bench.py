"""``regfb bench``: the controller's cost, measured side by side in one run per spec.

:func:`bench` measures, for every spec given, in one process and one run:

``c_step_ns``
    The generated C controller (``<prefix>_controller`` of ``<prefix>.h``) called in a C loop: a
    harness written at bench time (:func:`harness_source`) is compiled with the generated
    sources (``gcc -std=c99 -O2``, the flags of the generated Makefile, no ``-march``), cycles
    through 256 recorded states (random q, q-dot, t, theta_hat) and times ``count`` calls with
    ``clock_gettime(CLOCK_MONOTONIC)``; ns per call, median of ``repeats`` repeats (the spread
    is in ``c_step_ns_samples``). The loop overhead (state index, one add) is included.
    ``c_step_ns_by_flags`` times the same harness built with other flags (no SLP
    vectorization, AVX2 encoding, the native ISA, FMA contraction), each with its callgrind
    count (not for ``-march=native``: valgrind does not decode AVX-512) and its difference from
    CasADi.
``c_python_binding_step_ns``
    The generated ctypes binding's fast path (``Library.fast("controller")``: preallocated
    buffers): write the inputs from Python lists, call, read the outputs as lists. The other
    binding paths are in ``c_python_binding_variants_ns``: ``fast_call`` (the same),
    ``library_call`` (``Library.controller(q, qd, t, theta_hat)``, lists in and out) and
    ``backend_numpy`` (``load_backend(model, "c").controller`` with NumPy arrays in and out).
``python_generated_step_ns``
    The generated pure-Python module, ``<prefix>.controller(q, qd, t, theta_hat)`` with lists.
``casadi_function_step_ns``, ``casadi_buffer_step_ns``
    ``model.functions["controller"]`` called from Python: the natural way,
    ``f(q, qd, t, theta_hat)`` with NumPy arrays (it returns ``DM``; no conversion counted),
    and its fastest path, ``Function.buffer()`` (inputs copied into bound NumPy arrays, the
    trigger called, the outputs copied).
``numpy_reference_step_ns``, ``numpy_reference_check``
    :mod:`regfb_codegen.checks.numpy_reference`, a hand-written NumPy implementation of the Sec. 5.1
    law that shares no code with the rest of regfb (shipped in the package, so an installed
    wheel has it), timed the same way and checked against the generated C at the recorded
    states plus states along a sampled run (``None`` with the reason, ``{"skipped": ...}``, for
    specs it does not cover or when it cannot be loaded; a reference that is missing makes
    ``passed`` false: ``regfb bench`` then exits 1).
``callgrind_instructions_per_step``
    ``valgrind --tool=callgrind`` on the harness run with two call counts; the difference of
    the total instruction counts divided by the difference of the counts (startup, state
    tables and process exit cancel). The two counts are multiples of the 256 states, so the
    result is the exact mean over those states.
``casadi_operation_count``
    ``model.functions["controller"].n_instructions()``.
``experiments``
    The same law with fewer CasADi operations (``casadi_cse``: CasADi's ``cse()`` on the
    controller), emitted by :mod:`regfb_codegen.emit.cemit` and timed and counted the same way.
``generate_and_compile_s``
    Wall time of spec file -> :func:`~regfb_codegen.load_spec` -> :func:`~regfb_codegen.build`
    -> :func:`~regfb_codegen.emit.codegen.render` (every generated file, as ``regfb generate``) ->
    ``gcc -std=c99 -O2 -c <prefix>_core.c`` (the parts in ``generate_and_compile_breakdown_s``).
    ``render_cm4_measurement`` is the part of the render spent in
    :func:`regfb_codegen.emit.firmware_report.measure_controller` (Cortex-M4 cross compiles for the
    size and stack figures of ``manifest.json``; its cache is off during the bench's render, so
    the generation is a cold one); ``generate_and_compile_without_cm4_s`` is the total without
    it (about what a regeneration of unchanged sources costs, the figures then come from the
    cache).
``generated_code_bytes``
    ``core_c``: size of ``<prefix>_core.c``; ``core_object_text``: ``.text`` of its object
    (``size -A``); ``controller_text``: the symbol ``<prefix>_core_controller`` (``nm -S``).
``sim_throughput``
    Simulated seconds per wall second of :func:`regfb_codegen.run.simulation.simulate` in sampled
    mode at 1 kHz, per backend (``wall_time_s`` of the run: the loop, not the diagnostics
    afterwards): ``symbolic``, ``python``, ``c`` (the whole loop in C, ``<prefix>_sim.c``) and
    ``c_python_loop`` (the C controller inside simulate's Python loop). ``sim_c_loop_check``
    compares the last two runs sample by sample.

With ``scaling`` (``regfb bench --scaling``) the specs of :func:`scaling_variants` (a 3-DOF
arm, a planar 8-link arm with 1, 2 and 4 feature points) not benchmarked already are measured
too, with
``scaling_only`` (generation, code size, C step and callgrind), for the scaling table
(:func:`scaling_rows`).

Ratios are computed from the numbers of the same run (``ratios``). ``--quick`` shortens
everything (fewer calls and repeats, 0.3 s simulated) for the tests. Nothing here is a
pass/fail on time; the only checks (exit 1 of ``regfb bench``) are correctness ones: the NumPy
reference, the harness and the binding agree with the generated code, and the sampled loop in C
with the Python loop.
"""

from __future__ import annotations

import contextlib
import copy
import gc
import importlib.util
import itertools
import math
import os
import platform
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import types
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.core.limits import check_model_size
from regfb_codegen.emit.cemit import emit
from regfb_codegen.errors import GenerationError, ToolError

__all__ = [
    "bench",
    "bench_spec",
    "machine_info",
    "harness_source",
    "scaling_rows",
    "scaling_markdown",
    "TARGETS",
    "NUMPY_REFERENCE_TOLERANCE",
    "REFERENCE_PATH",
]

#: Where the hand-written NumPy reference lives (a module of the package, shipped in the wheel;
#: it imports nothing from regfb_codegen).
REFERENCE_PATH = Path(__file__).resolve().parents[1] / "checks" / "numpy_reference.py"

#: Max normwise relative difference allowed between the NumPy reference and the generated code.
#: The reference differentiates q_r-dot by a complex step (exact to rounding), so only rounding
#: differences remain: measured 1.5e-12 at 20,000 random states of the 5.1 spec.
NUMPY_REFERENCE_TOLERANCE = 1e-9

#: Number of recorded states the timing loops cycle through (a power of two).
STATES = 256

#: The benchmark targets (BENCHMARKS.md) by spec name: (key, limit, "max" or "min", text).
TARGETS: dict[str, list[tuple[str, float, str, str]]] = {
    "paper_5_1_singularity": [
        ("c_step_ns", 200.0, "max", "C step <= 200 ns"),
        ("speedup_vs_casadi_function", 150.0, "min", ">= 150x faster than the CasADi Function call"),
        ("speedup_vs_numpy", 1000.0, "min", ">= 1000x faster than the NumPy reference"),
        ("binding_overhead_ns", 3000.0, "max", "Python binding adds <= 3 us per call"),
        ("generate_and_compile_s", 3.0, "max", "regeneration <= 3 s"),
        ("c_backend_30s_sampled_wall_s", 1.0, "max",
         "30 s sampled simulation at 1 kHz, C backend, <= 1 s"),
    ],
    "dh_6dof_cartesian": [
        ("generate_and_compile_s", 30.0, "max", "generate and compile <= 30 s"),
        ("c_step_ns", 2000.0, "max", "C step <= 2 us"),
        ("c_backend_30s_sampled_wall_s", 1.0, "max",
         "30 s sampled simulation at 1 kHz, C backend, <= 1 s"),
    ],
}
_DEFAULT_TARGETS = [("c_backend_30s_sampled_wall_s", 1.0, "max",
                     "30 s sampled simulation at 1 kHz, C backend, <= 1 s")]

_C_FLAGS = ("-std=c99", "-O2")
#: Other compiler flags the C step is timed with (``c_step_ns_by_flags``; not the headline):
#: -O2 without gcc's straight-line (SLP) vectorizer, which gcc 12 turns on at -O2 and which
#: packs scalar operations of the generated code into SSE2 pairs with extra shuffles (still
#: portable and bit-identical); VEX-encoded AVX2 code without contraction (``-std=c99`` keeps
#: ``-ffp-contract=off``); the native ISA at -O3; and the native ISA with FMA contraction (no
#: longer bit-identical). The AVX2 variant is skipped when /proc/cpuinfo does not list avx2 and
#: fma.
_FLAG_VARIANTS = (("-std=c99", "-O2", "-fno-tree-slp-vectorize"),
                  ("-std=c99", "-O2", "-mavx2", "-mfma"),
                  ("-std=c99", "-O3", "-march=native"),
                  ("-std=c99", "-O2", "-march=native", "-ffp-contract=fast"))


def _cpu_flags() -> set[str]:
    try:
        m = re.search(r"^flags\s*:\s*(.+)$", Path("/proc/cpuinfo").read_text(), re.M)
    except OSError:
        return set()
    return set(m.group(1).split()) if m else set()


_SIM_RATE_HZ = 1000.0


# ------------------------------------------------------------------------------------------------
# machine


def _first_line(cmd: Sequence[str]) -> str | None:
    try:
        out = subprocess.run(list(cmd), capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    text = (out.stdout or out.stderr).strip()
    return text.splitlines()[0] if text else None


def machine_info() -> dict[str, Any]:
    """CPU model, core counts, OS, load and the versions of the tools that were measured."""
    import casadi

    info: dict[str, Any] = {"cpu_model": None, "cpu_mhz": None, "physical_cores": None}
    try:
        text = Path("/proc/cpuinfo").read_text()
        m = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
        info["cpu_model"] = m.group(1).strip() if m else None
        m = re.search(r"^cpu MHz\s*:\s*(.+)$", text, re.M)
        info["cpu_mhz"] = float(m.group(1)) if m else None
        cores = {(p, c) for p, c in re.findall(
            r"^physical id\s*:\s*(\d+).*?^core id\s*:\s*(\d+)", text, re.M | re.S)}
        info["physical_cores"] = len(cores) or None
    except OSError:
        pass
    info["isa"] = sorted(_cpu_flags() & {"sse4_2", "avx", "avx2", "fma", "avx512f"})
    info["logical_cpus"] = os.cpu_count()
    try:
        info["cpus_available"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        info["cpus_available"] = None
    info["platform"] = platform.platform()
    try:
        info["loadavg"] = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        info["loadavg"] = None
    info["python"] = platform.python_version()
    info["casadi"] = casadi.__version__
    info["numpy"] = np.__version__
    cc = os.environ.get("CC", "") or "gcc"
    info["cc"] = _first_line([*shlex.split(cc), "--version"])
    info["valgrind"] = _first_line(["valgrind", "--version"])
    info["c_flags"] = " ".join(_C_FLAGS)
    return info


# ------------------------------------------------------------------------------------------------
# helpers


def _cc() -> list[str]:
    cc = shlex.split(os.environ.get("CC", "") or "gcc")
    if not cc or shutil.which(cc[0]) is None:
        raise ToolError(f"C compiler {cc[0] if cc else ''!r} not found (install gcc or set CC)")
    return cc


def _run(cmd: Sequence[str], cwd: Path, what: str) -> str:
    proc = subprocess.run(list(cmd), cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise GenerationError(f"{what} failed ({shlex.join(cmd)}):\n{proc.stderr}{proc.stdout}")
    return proc.stdout


def _signature(f: Any) -> tuple[list[tuple[str, int]], list[tuple[str, int]]]:
    ins = [(f.name_in(i), f.nnz_in(i)) for i in range(f.n_in())]
    outs = [(f.name_out(i), f.nnz_out(i)) for i in range(f.n_out())]
    return ins, outs


def _states(model: Any, count: int, seed: int) -> list[list[np.ndarray]]:
    """``count`` random controller inputs: q ~ U(-pi, pi), q-dot ~ U(-1, 1) rad/s,
    t ~ U(0, duration), theta_hat = theta_hat(0) * U(0.8, 1.2) (per input of ``controller``)."""
    f = model.functions["controller"]
    ins, _ = _signature(f)
    rng = np.random.default_rng(seed)
    th0 = np.asarray(model.theta_hat0, dtype=float)
    dur = float(model.spec.simulation.duration)
    out = []
    for _ in range(count):
        vals = []
        for name, k in ins:
            if name == "q":
                vals.append(rng.uniform(-np.pi, np.pi, k))
            elif name == "qd":
                vals.append(rng.uniform(-1.0, 1.0, k))
            elif name == "t":
                vals.append(rng.uniform(0.0, dur, k))
            elif name == "theta_hat" and k == th0.size:
                vals.append(th0 * rng.uniform(0.8, 1.2, k))
            else:  # pragma: no cover - the controller has exactly the inputs above
                vals.append(rng.uniform(-1.0, 1.0, k))
        out.append(vals)
    return out


def _c_number(v: float) -> str:
    if not math.isfinite(v):  # pragma: no cover - the states are finite
        raise ValueError(v)
    return repr(float(v))


def _time_python(fn: Callable[..., Any], args: Sequence[tuple], seconds: float,
                 repeats: int) -> tuple[float, list[float]]:
    """Median ns per call of ``fn(*a)`` cycling through ``args`` (loop overhead included)."""
    gc_was = gc.isenabled()
    gc.disable()
    try:
        n = 1
        while True:  # calibrate: enough calls for ``seconds`` per repeat
            t0 = time.perf_counter_ns()
            for a in itertools.islice(itertools.cycle(args), n):
                fn(*a)
            dt = time.perf_counter_ns() - t0
            if dt >= 0.02e9 * max(seconds, 0.01) or n >= 1 << 22:
                break
            n *= 2
        count = max(len(args), int(n * seconds * 1e9 / max(dt, 1)))
        samples = []
        for _ in range(repeats):
            t0 = time.perf_counter_ns()
            for a in itertools.islice(itertools.cycle(args), count):
                fn(*a)
            samples.append((time.perf_counter_ns() - t0) / count)
    finally:
        if gc_was:
            gc.enable()
    return statistics.median(samples), samples


def _load_py(path: Path, name: str) -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover
        raise GenerationError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _max_rel(a: Sequence[Any], b: Sequence[Any]) -> float:
    """max over outputs of ||a - b||_inf / max(||b||_inf, 1e-9)."""
    worst = 0.0
    for x, y in zip(a, b, strict=True):
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
        d = float(np.max(np.abs(x - y))) / max(float(np.max(np.abs(y))), 1e-9)
        worst = max(worst, d if math.isfinite(d) else math.inf)
    return worst


# ------------------------------------------------------------------------------------------------
# the C harness


def harness_source(model: Any, prefix: str, states: Sequence[Sequence[np.ndarray]], *,
                   function: Any = None, header: str | None = None, symbol: str | None = None,
                   scalars_by_value: bool = True) -> str:
    """C99 source of the timing harness for ``model`` (any spec: sizes from the function table).

    By default it calls the public API ``<prefix>_controller`` of ``<prefix>.h`` (scalar inputs
    by value); ``function``/``header``/``symbol``/``scalars_by_value=False`` time another
    emitted function with the same inputs instead (core calling convention, see
    :mod:`regfb_codegen.emit.cemit`).

    Modes (``argv[1]``): ``time COUNT REPEATS`` prints ns per call of each repeat; ``calls COUNT``
    only calls (for callgrind); ``check`` prints every output at every state (``%.17g``).
    """
    f = model.functions["controller"] if function is None else function
    ins, outs = _signature(f)
    P = prefix
    header = header or f"{P}.h"
    symbol = symbol or f"{P}_controller"
    S = len(states)
    if S & (S - 1):
        raise ValueError("the number of states must be a power of two")
    nin = sum(k for _, k in ins)
    offs = list(itertools.accumulate([0] + [k for _, k in ins]))
    rows = []
    for st in states:
        flat = np.concatenate([np.asarray(v, dtype=float).ravel() for v in st])
        rows.append("    {" + ", ".join(_c_number(v) for v in flat) + "}")
    args = []
    for (_, k), o in zip(ins, offs, strict=False):
        args.append(f"in[{o}]" if (k == 1 and scalars_by_value) else f"in + {o}")
    out_decl = "\n".join(f"static {P}_real out{i}[{k}];" for i, (_, k) in enumerate(outs))
    out_args = ", ".join(f"out{i}" for i in range(len(outs)))
    sink = " + ".join(f"out{i}[0]" for i in range(len(outs)))
    check_print = "\n".join(
        f"        for (j = 0; j < {k}; ++j) printf(\"%.17g \", (double)out{i}[j]);"
        for i, (_, k) in enumerate(outs))
    names = [nm for nm, _ in ins]
    if names != ["q", "qd", "t", "theta_hat"]:
        raise GenerationError(f"unexpected controller inputs {names}")
    return f"""/* regfb bench harness for {model.name} (written by regfb_codegen.tools.bench). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "{header}"

#define NSTATES {S}
#define NIN {nin}
static const {P}_real IN[NSTATES][NIN] = {{
{(","+chr(10)).join(rows)}
}};
{out_decl}
static volatile double sink;

static double now_ns(void)
{{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}}

static void run(long count)
{{
    long i;
    double acc = 0.0;
    for (i = 0; i < count; ++i) {{
        const {P}_real *in = IN[i & (NSTATES - 1)];
        (void){symbol}({", ".join(args)}, {out_args});
        acc += (double)({sink});
    }}
    sink = acc;
}}

int main(int argc, char **argv)
{{
    long j, k;
    if (argc >= 4 && strcmp(argv[1], "time") == 0) {{
        long count = atol(argv[2]), repeats = atol(argv[3]), r;
        run(count / 10 + 1); /* warm up */
        for (r = 0; r < repeats; ++r) {{
            double t0 = now_ns();
            run(count);
            printf("%.4f\\n", (now_ns() - t0) / (double)count);
        }}
        return 0;
    }}
    if (argc >= 3 && strcmp(argv[1], "calls") == 0) {{
        run(atol(argv[2]));
        return 0;
    }}
    if (argc >= 2 && strcmp(argv[1], "check") == 0) {{
        for (k = 0; k < NSTATES; ++k) {{
            const {P}_real *in = IN[k];
            (void){symbol}({", ".join(args)}, {out_args});
{check_print}
            printf("\\n");
        }}
        return 0;
    }}
    (void)j;
    fprintf(stderr, "usage: %s time COUNT REPEATS | calls COUNT | check\\n", argv[0]);
    return 2;
}}
"""


def _harness(cc: Sequence[str], flags: Sequence[str], sources: Sequence[str], exe: Path,
             want: Sequence[np.ndarray], count: int, repeats: int) -> tuple[float, list[float]]:
    """Compile a harness, check its outputs against ``want`` (per state, outputs concatenated),
    time it; ``(max relative difference, ns per call of each repeat)``."""
    work = exe.parent
    _run([*cc, *flags, "-I.", "-o", exe.name, *sources, "-lm"], work, "compile harness")
    lines = _run([str(exe), "check"], work, "harness check").splitlines()
    if len(lines) != len(want):  # pragma: no cover
        raise GenerationError(f"{exe.name} check printed {len(lines)} lines, not {len(want)}")
    worst = 0.0
    for line, w in zip(lines, want, strict=True):
        worst = max(worst, _max_rel([np.array([float(v) for v in line.split()])], [w]))
    out = _run([str(exe), "time", str(count), str(repeats)], work, "harness time")
    return worst, [float(v) for v in out.split()]


def _callgrind_per_call(exe: Path, n1: int, n2: int, work: Path) -> float:
    """Instructions per call: (total(n2 calls) - total(n1 calls)) / (n2 - n1)."""
    return (_callgrind_total(exe, n2, work) - _callgrind_total(exe, n1, work)) / (n2 - n1)


def _callgrind_total(exe: Path, count: int, work: Path) -> int:
    out = work / f"callgrind.{count}.out"
    _run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), "calls",
          str(count)], work, "valgrind")
    text = out.read_text()
    m = re.search(r"^(?:summary|totals):\s*(\d+)", text, re.M)
    if not m:  # pragma: no cover
        raise GenerationError(f"no instruction total in {out}")
    return int(m.group(1))


# ------------------------------------------------------------------------------------------------
# one spec


@contextlib.contextmanager
def _timed_cm4_measurement() -> Iterator[list[float]]:
    """Time :func:`regfb_codegen.emit.firmware_report.measure_controller` while
    :func:`regfb_codegen.emit.codegen.render` runs it (the Cortex-M4 size and stack figures of
    ``manifest.json``: cross compiles of the controller); yields the list of durations.

    The measurement's cache is switched off meanwhile (``REGFB_NO_CACHE``): the bench times a
    cold generation, whatever the cache holds (a regeneration of unchanged sources reads the
    cached figures instead: about the time without the measurement)."""
    from regfb_codegen.emit import firmware_report

    orig = firmware_report.measure_controller
    spent: list[float] = []
    no_cache = os.environ.get("REGFB_NO_CACHE")
    os.environ["REGFB_NO_CACHE"] = "1"

    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return orig(*args, **kwargs)
        finally:
            spent.append(time.perf_counter() - t0)

    firmware_report.measure_controller = timed  # type: ignore[assignment]
    try:
        yield spent
    finally:
        firmware_report.measure_controller = orig  # type: ignore[assignment]
        if no_cache is None:
            os.environ.pop("REGFB_NO_CACHE", None)
        else:
            os.environ["REGFB_NO_CACHE"] = no_cache


#: ``skipped`` reason of a NumPy reference that could not be found or loaded (not a spec it does
#: not cover): the benchmark then fails its checks.
REFERENCE_MISSING = "the NumPy reference cannot be loaded"


def _load_reference(spec_path: Path) -> tuple[Any, str | None]:
    """``(NumpyReference(spec_path), None)``, or ``(None, why)`` when the spec is not covered
    (``why`` starts with "not covered") or the module is missing (:data:`REFERENCE_MISSING`)."""
    if not REFERENCE_PATH.is_file():
        return None, f"{REFERENCE_MISSING}: {REFERENCE_PATH} not found"
    try:
        mod = _load_py(REFERENCE_PATH, "regfb_bench_numpy_reference")
    except (ImportError, OSError, SyntaxError, GenerationError) as e:
        return None, f"{REFERENCE_MISSING}: {type(e).__name__}: {e}"
    try:
        return mod.NumpyReference(spec_path), None
    except mod.UnsupportedSpec as e:
        return None, f"not covered by the NumPy reference: {e}"
    except (KeyError, TypeError, ValueError) as e:
        return None, f"not covered by the NumPy reference: {type(e).__name__}: {e}"


def _fast_call(module: Any, lib_path: Path, in_sizes: Sequence[int]) -> Callable[..., Any]:
    """The ctypes fast path as a straight-line function ``step(q, qd, t, theta_hat)``."""
    lib = module.Library(str(lib_path))
    fc = lib.fast("controller")
    ns: dict[str, Any] = {"_fc": fc}
    params = [f"a{i}" for i in range(len(in_sizes))]
    body = []
    for i, k in enumerate(in_sizes):
        ns[f"_b{i}"] = fc.inputs[i]
        body.append(f"_b{i}.value = a{i}" if k == 1 else f"_b{i}[:] = a{i}")
    body.append("_fc()")
    for i in range(len(fc.outputs)):
        ns[f"_o{i}"] = fc.outputs[i]
    body.append("return " + ", ".join(f"_o{i}[:]" for i in range(len(fc.outputs))))
    src = f"def step({', '.join(params)}):\n" + "".join(f"    {b}\n" for b in body)
    exec(compile(src, "<regfb bench fast call>", "exec"), ns)
    return ns["step"]


def _casadi_buffer_call(f: Any) -> Callable[..., Any]:
    ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    buf, trigger = f.buffer()
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    for i, a in enumerate(outs):
        buf.set_res(i, memoryview(a))
    ns: dict[str, Any] = {"_trigger": trigger, "_keep": (f, buf)}
    params = [f"a{i}" for i in range(len(ins))]
    body = []
    for i, a in enumerate(ins):
        ns[f"_i{i}"] = a
        body.append(f"_i{i}[:] = a{i}")
    body.append("_trigger()")
    for i, a in enumerate(outs):
        ns[f"_o{i}"] = a
    body.append("return " + ", ".join(f"_o{i}.copy()" for i in range(len(outs))))
    src = f"def step({', '.join(params)}):\n" + "".join(f"    {b}\n" for b in body)
    exec(compile(src, "<regfb bench casadi buffer>", "exec"), ns)
    return ns["step"]


class _ControllerOnly:
    """The ``c`` backend's controller without its C loop: :func:`~regfb_codegen.run.simulation.simulate`
    then runs its Python loop around the C controller (the path before ``<prefix>_sim.c``)."""

    kind = "c"

    def __init__(self, backend: Any) -> None:
        self.controller = backend.controller


def _trajectory_states(model: Any, duration: float) -> list[list[np.ndarray]]:
    """Controller inputs along a sampled run of the symbolic backend (every 20th sample)."""
    from regfb_codegen.run.simulation import simulate

    res = simulate(model, backend="symbolic", mode="sampled", duration=duration,
                   rate_hz=_SIM_RATE_HZ)
    out = []
    for k in range(0, res.t.size, 20):
        out.append([res.q[k].copy(), res.qd[k].copy(), np.array([res.t[k]]),
                    res.theta_hat[k].copy()])
    return out


def bench_spec(spec_path: str | os.PathLike[str], *, quick: bool = False,
               work_dir: str | os.PathLike[str] | None = None,
               log: Callable[[str], None] | None = None,
               scaling_only: bool = False) -> dict[str, Any]:
    """Benchmark one spec (see the module docstring for the keys).

    Parameters
    ----------
    spec_path : path
        The spec file.
    quick : bool
        Short runs (for tests): fewer calls and repeats, 0.3 s simulated.
    work_dir : path, optional
        Where to generate and compile (default: a temporary folder, removed afterwards).
    log : callable, optional
        Receives one line per stage (progress).
    scaling_only : bool
        Only what the scaling table needs: generation and compile time, code size, the C step
        (100,000 calls x 7) and its callgrind count (no flag variants, experiments, Python
        paths, NumPy reference or simulations).
    """
    say = log or (lambda _msg: None)
    spec_path = Path(spec_path)
    tmp = None
    if work_dir is None:
        tmp = tempfile.mkdtemp(prefix="regfb-bench-")
        work = Path(tmp)
    else:
        work = Path(work_dir)
        work.mkdir(parents=True, exist_ok=True)
    try:
        return _bench_spec(spec_path, quick, work, say, scaling_only)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _bench_spec(spec_path: Path, quick: bool, work: Path, say: Callable[[str], None],
                scaling_only: bool = False) -> dict[str, Any]:
    from regfb_codegen.emit import codegen
    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build
    from regfb_codegen.run.backends import load_backend
    from regfb_codegen.run.simulation import simulate

    cc = _cc()
    res: dict[str, Any] = {"spec": str(spec_path), "scaling_only": scaling_only}

    # ---- spec -> build -> render -> compile (one wall time) ----------------------------------
    say("generate and compile")
    gen = work / "generated"
    t0 = time.perf_counter()
    spec = load_spec(spec_path)
    t1 = time.perf_counter()
    model = build(spec)
    check_model_size(model)  # the operation cap of regfb_codegen.core.limits, before any compile
    t2 = time.perf_counter()
    with _timed_cm4_measurement() as cm4_s:
        files = codegen.render(model)
    t3 = time.perf_counter()
    prefix = str(spec.codegen.prefix)
    for name, data in files.items():
        path = gen / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    t4 = time.perf_counter()
    _run([*cc, *_C_FLAGS, "-c", f"{prefix}_core.c", "-o", f"{prefix}_core.o"], gen, "compile")
    t5 = time.perf_counter()
    res["generate_and_compile_s"] = t5 - t0
    res["generate_and_compile_breakdown_s"] = {
        "load_spec": t1 - t0, "build": t2 - t1, "render": t3 - t2, "write": t4 - t3,
        "compile_core_object": t5 - t4, "render_cm4_measurement": sum(cm4_s)}
    res["generate_and_compile_without_cm4_s"] = t5 - t0 - sum(cm4_s)
    res["name"] = model.name
    res["dimensions"] = {"n": model.n, "nx": model.nx, "nr": model.nr, "m": model.m,
                         "p": model.p}
    res["dynamics"] = ("Newton-Euler" if spec.robot.kind == "dh" else "Lagrangian")
    res["x_kind"] = spec.x.kind
    res["plant_operation_count"] = int(model.functions["plant"].n_instructions())

    # ---- code size ---------------------------------------------------------------------------
    obj = gen / f"{prefix}_core.o"
    text_bytes = None
    out = _run(["size", "-A", str(obj)], gen, "size")
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0] == ".text":
            text_bytes = int(parts[1])
    ctrl_bytes = None
    out = _run(["nm", "-S", "--defined-only", str(obj)], gen, "nm")
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] == f"{prefix}_core_controller":
            ctrl_bytes = int(parts[1], 16)
    res["generated_code_bytes"] = {
        "core_c": len(files[f"{prefix}_core.c"]),
        "core_object_text": text_bytes,
        "controller_text": ctrl_bytes,
        "generated_files_total": sum(len(v) for v in files.values()),
    }
    f = model.functions["controller"]
    res["casadi_operation_count"] = int(f.n_instructions())
    ins, _outs = _signature(f)

    # ---- states ------------------------------------------------------------------------------
    states = _states(model, STATES, seed=5)
    py_states = [tuple(v.tolist() if v.size > 1 else float(v[0]) for v in st) for st in states]
    np_states = [tuple(v if v.size > 1 else float(v[0]) for v in st) for st in states]

    # ---- C harness ---------------------------------------------------------------------------
    say("C harness")
    ref_out = [np.concatenate([np.asarray(w).ravel(order="F") for w in f(*st)]) for st in states]
    count, repeats = (20_000, 5) if quick else ((100_000, 7) if scaling_only else (400_000, 15))
    (gen / "bench_harness.c").write_text(harness_source(model, prefix, states))
    exe = gen / "bench_harness"
    sources = ["bench_harness.c", f"{prefix}.c", f"{prefix}_core.c"]
    worst, samples = _harness(cc, _C_FLAGS, sources, exe, ref_out, count, repeats)
    res["c_harness_check"] = {"max_rel_diff_vs_casadi": worst, "states": len(ref_out),
                              "passed": worst <= 1e-12}
    res["c_step_ns"] = statistics.median(samples)
    res["c_step_ns_min"] = min(samples)
    res["c_step_ns_samples"] = samples
    res["c_step_calls_per_repeat"] = count
    variants = {}
    cpu = _cpu_flags()
    for flags in () if scaling_only else _FLAG_VARIANTS:
        if "-mavx2" in flags and not {"avx2", "fma"} <= cpu:
            continue
        alt = gen / ("bench_harness_" + re.sub(r"[^A-Za-z0-9]+", "_", " ".join(flags)).strip("_"))
        d, smp = _harness(cc, flags, sources, alt, ref_out, count, repeats)
        variants[" ".join(flags)] = {"c_step_ns": statistics.median(smp),
                                     "max_rel_diff_vs_casadi": d, "exe": alt}
    res["c_step_ns_by_flags"] = variants

    # ---- experiments: the same law with fewer operations ---------------------------------------
    say("experiments")
    import casadi as ca

    sx_in = f.sx_in()
    variants_fn = {
        "casadi_cse": (ca.Function("bench_x_controller", sx_in, ca.cse(f.call(sx_in)),
                                   f.name_in(), f.name_out()),
                       "casadi.cse() applied to the controller's outputs"),
    }
    experiments: dict[str, Any] = {}
    for key, (fun, what) in () if scaling_only else variants_fn.items():
        fun = ca.Function("bench_x_controller", fun.sx_in(), fun.call(fun.sx_in()),
                          f.name_in(), f.name_out())
        src, hdr = emit([fun], prefix="bench_x", header_name=f"bench_{key}_core.h")
        (gen / f"bench_{key}_core.c").write_text(src)
        (gen / f"bench_{key}_core.h").write_text(hdr)
        (gen / f"bench_harness_{key}.c").write_text(harness_source(
            model, "bench_x", states, function=fun, header=f"bench_{key}_core.h",
            symbol="bench_x_controller", scalars_by_value=False))
        d, smp = _harness(cc, _C_FLAGS, [f"bench_harness_{key}.c", f"bench_{key}_core.c"],
                          gen / f"bench_harness_{key}", ref_out, count, repeats)
        experiments[key] = {"what": what + "; emitted by cemit, timed by the same harness",
                            "casadi_operation_count": int(fun.n_instructions()),
                            "c_step_ns": statistics.median(smp),
                            "max_rel_diff_vs_casadi": d}
    res["experiments"] = experiments

    # ---- callgrind ---------------------------------------------------------------------------
    say("callgrind")
    if shutil.which("valgrind"):
        n1, n2 = 4 * STATES, (8 if quick else 40) * STATES
        res["callgrind_instructions_per_step"] = _callgrind_per_call(exe, n1, n2, gen)
        res["callgrind_calls"] = [n1, n2]
        for key, ex in res["experiments"].items():
            ex["callgrind_instructions_per_step"] = _callgrind_per_call(
                gen / f"bench_harness_{key}", n1, n2, gen)
        for flags, v in res["c_step_ns_by_flags"].items():
            # valgrind 3.19 does not decode the AVX-512 of -march=native on this CPU
            v["callgrind_instructions_per_step"] = (
                None if "-march=native" in flags
                else _callgrind_per_call(v["exe"], n1, n2, gen))
    else:  # pragma: no cover - valgrind is installed where the benchmarks run
        res["callgrind_instructions_per_step"] = None
        res["callgrind_calls"] = "valgrind not found"
    for v in res["c_step_ns_by_flags"].values():
        v.pop("exe")
    if scaling_only:
        return res

    # ---- Python-side paths -------------------------------------------------------------------
    say("Python paths")
    seconds, reps = (0.02, 3) if quick else (0.25, 7)
    lib = gen / f"lib{prefix}.so"
    _run([*cc, *_C_FLAGS, "-fPIC", "-shared", "-o", lib.name, f"{prefix}.c", f"{prefix}_core.c",
          "-lm"], gen, "compile shared library")
    ct = _load_py(gen / f"{prefix}_ctypes.py", f"regfb_bench_{prefix}_ctypes")
    fast = _fast_call(ct, lib, [k for _, k in ins])
    library = ct.Library(str(lib))
    cb = load_backend(model, "c", generated_dir=gen)
    variants = {
        "fast_call": _time_python(fast, py_states, seconds, reps)[0],
        "library_call": _time_python(library.controller, py_states, seconds, reps)[0],
        "backend_numpy": _time_python(cb.controller, np_states, seconds, reps)[0],
    }
    res["c_python_binding_step_ns"] = variants["fast_call"]
    res["c_python_binding_variants_ns"] = variants
    pure = _load_py(gen / f"{prefix}.py", f"regfb_bench_{prefix}_pure")
    res["python_generated_step_ns"] = _time_python(pure.controller, py_states, seconds, reps)[0]
    res["casadi_function_step_ns"] = _time_python(f, np_states, seconds, reps)[0]
    res["casadi_buffer_step_ns"] = _time_python(_casadi_buffer_call(f), np_states, seconds,
                                                reps)[0]
    res["python_loop_overhead_ns"] = _time_python(lambda *a: None, py_states, seconds, reps)[0]
    got = fast(*py_states[0])
    res["c_python_binding_check_max_rel_diff"] = _max_rel(
        [np.concatenate([np.array(v) for v in got])], [ref_out[0]])

    # ---- NumPy reference ---------------------------------------------------------------------
    say("NumPy reference")
    ref, why = _load_reference(spec_path)
    if ref is None:
        res["numpy_reference_step_ns"] = None
        res["numpy_reference_check"] = {"skipped": why}
        if why and why.startswith(REFERENCE_MISSING):  # not a spec it does not cover: a failure
            res["numpy_reference_check"]["passed"] = False
    else:
        check_states = list(states) + _trajectory_states(model, 2.0 if quick else 20.0)
        worst = 0.0
        worst_state = None
        for st in check_states:
            args = [v if v.size > 1 else float(v[0]) for v in st]
            d = _max_rel(ref.controller(*args), [np.asarray(v).ravel() for v in f(*args)])
            if d > worst:
                worst, worst_state = d, [np.asarray(v).tolist() for v in st]
        ok = worst <= NUMPY_REFERENCE_TOLERANCE
        res["numpy_reference_check"] = {
            "max_rel_diff": worst,
            "tolerance": NUMPY_REFERENCE_TOLERANCE,
            "states": len(check_states),
            "worst_state": worst_state,
            "passed": ok,
            "compared_with": "model.functions['controller'] (bit-identical to the generated C, "
                             "see c_harness_check)",
            "metric": "max over states and outputs of ||ref - gen||_inf / max(||gen||_inf, 1e-9)",
            "qdd_r": "complex step, exact to rounding (not a real finite difference)",
        }
        res["numpy_reference_step_ns"] = _time_python(ref.controller, np_states, seconds,
                                                      reps)[0]

    # ---- simulation throughput ---------------------------------------------------------------
    say("simulation throughput")
    dur = 0.3 if quick else 30.0
    thr: dict[str, float] = {}
    walls: dict[str, float] = {}
    runs: dict[str, Any] = {}
    backends: dict[str, Any] = {"symbolic": "symbolic", "python": "python", "c": cb,
                                "c_python_loop": _ControllerOnly(cb)}
    for kind, backend in backends.items():
        r = simulate(model, backend=backend, mode="sampled", duration=dur, rate_hz=_SIM_RATE_HZ,
                     generated_dir=str(gen))
        walls[kind] = float(r.metrics["wall_time_s"])
        thr[kind] = float(r.metrics["duration"]) / walls[kind]
        runs[kind] = r
    res["sim_throughput"] = thr
    res["sim_wall_s"] = walls
    res["sim_duration_s"] = dur
    res["sim_rate_hz"] = _SIM_RATE_HZ
    a, b = runs["c"], runs["c_python_loop"]
    res["sim_c_loop_check"] = {
        "samples": [int(a.t.size), int(b.t.size)],
        "max_rel_diff_vs_python_loop": max(
            float(np.max(np.abs(getattr(a, k) - getattr(b, k))) / max(
                float(np.max(np.abs(getattr(b, k)))), 1e-300))
            for k in ("q", "qd", "theta_hat", "tau", "theta_hat_dot"))
        if a.t.size == b.t.size else math.inf,
        "metric": "max over q, qd, theta_hat, tau, theta_hat_dot of max|C - Python| / max|Python| "
                  "(the same C controller; the Python loop's plant step has pi_true folded in by "
                  "CasADi, so the last bits differ)",
    }
    res["sim_c_loop_check"]["passed"] = res["sim_c_loop_check"]["max_rel_diff_vs_python_loop"] \
        <= 1e-9
    res["c_backend_30s_sampled_wall_s"] = walls["c"] if dur == 30.0 else None

    # ---- ratios (same run) ---------------------------------------------------------------------
    c = res["c_step_ns"]
    ratios = {
        "speedup_vs_casadi_function": res["casadi_function_step_ns"] / c,
        "speedup_vs_casadi_buffer": res["casadi_buffer_step_ns"] / c,
        "speedup_vs_python_generated": res["python_generated_step_ns"] / c,
        "speedup_vs_numpy": (res["numpy_reference_step_ns"] / c
                             if res["numpy_reference_step_ns"] else None),
        "binding_overhead_ns": res["c_python_binding_step_ns"] - c,
        "binding_speedup_vs_casadi_function":
            res["casadi_function_step_ns"] / res["c_python_binding_step_ns"],
        "sim_c_loop_vs_python_loop": thr["c"] / thr["c_python_loop"],
    }
    res["ratios"] = ratios
    res["targets"] = _targets(res)
    return res


def _targets(res: dict[str, Any]) -> list[dict[str, Any]]:
    flat = {**res, **res["ratios"]}
    out = []
    for key, limit, kind, text in TARGETS.get(res["name"], _DEFAULT_TARGETS):
        val = flat.get(key)
        met = None if val is None else (val <= limit if kind == "max" else val >= limit)
        out.append({"target": text, "key": key, "limit": limit, "value": val, "met": met})
    return out


# ------------------------------------------------------------------------------------------------
# scaling variants

#: The committed specs the scaling variants are built from (repository files, like the NumPy
#: reference: absent from an installed wheel).
SPECS_DIR = Path(__file__).resolve().parents[2] / "specs"

#: Feature points of the planar 8-link variants: the links carrying a point, per m.
PLANAR8_POINTS: dict[int, tuple[int, ...]] = {1: (8,), 2: (4, 8), 4: (2, 4, 6, 8)}

#: The camera of the planar 8-link variants: a pinhole 1 m above the base looking straight
#: down (camera x = world x, camera y = -world y), 500 px per metre in the robot plane.
PLANAR8_CAMERA = {"model": "pinhole", "focal": [500.0, 500.0], "principal": [320.0, 240.0],
                  "position": [0.0, 0.0, 1.0], "rpy": ["pi", 0.0, 0.0], "units": "px"}


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _elbow_3dof(dh6: dict[str, Any]) -> dict[str, Any]:
    """The first three links of the UR5-like spec (base yaw, shoulder, elbow): x = the 3-D
    position of the frame-3 origin (J_x is 3 x 3, J_x^+ = J_x^-1 where it exists), r = q with
    the elbow band q3 ~ 0 (external) and the shoulder singularity (the point on the axis of
    joint 1: -a2 cos q2 - a3 cos(q2 + q3) = 0 without the wrist offset), everything else (regions
    in x, trajectory, gains of the first three joints, plant) as in the 6-DOF spec."""
    d = copy.deepcopy(dh6)
    d["name"] = "bench_dh_3dof_elbow"
    d["description"] = "regfb bench scaling variant: the first 3 links of dh_6dof_cartesian"
    d["codegen"] = {"prefix": "bench_dh3"}
    d["robot"]["links"] = d["robot"]["links"][:3]
    d["simulation"]["plant"] = d["simulation"]["plant"][:3]
    for key in ("q0", "qd0"):
        d["simulation"][key] = d["simulation"][key][:3]
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = d["controller"]["K_s"][:3]
    reach = d["regions"]["reaching"]
    reach["external"] = [r for r in reach["external"] if r.get("joint", 0) <= 3]
    reach["internal"] = [{"kind": "expression", "k_r": 1.0e7,
                          "expression": "(-0.425*cos(q2) - 0.39225*cos(q2 + q3))**2 - 0.08**2"}]
    return d


def _planar8_image(p51: dict[str, Any], m: int) -> dict[str, Any]:
    """An 8-link planar arm as a DH chain (alpha = 0, the 5.1 arm's reach 0.7218 m in 8 equal
    links, 2.4 kg in all, the plant 20 % heavier), x = the images of ``m`` feature points (the
    ends of the links :data:`PLANAR8_POINTS`) through :data:`PLANAR8_CAMERA`, so dim x = 2 m <= 8
    = n as J_x^+ = J_x' (J_x J_x')^-1 needs. Each point gets the 5.1 regions and trajectory
    scaled by its link's reach (k/8) and mapped into the image (u = 500 X + 320,
    v = -500 Y + 240 px); r = q with the 5.1 joint bands on joint 2. A code-size variant, not a
    tuned experiment."""
    d = copy.deepcopy(p51)
    n = 8
    length = 0.7218 / n
    mass = 2.4 / n
    d["name"] = f"bench_planar8_image_m{m}"
    d["description"] = f"regfb bench scaling variant: 8-link planar DH arm, {m} image points"
    d["codegen"] = {"prefix": f"bench_p8m{m}"}
    rod = [1e-5, mass * length**2 / 12, mass * length**2 / 12, 0.0, 0.0, 0.0]
    d["robot"] = {"kind": "dh", "gravity": [0.0, 0.0, 0.0],
                  "links": [{"a": length, "alpha": 0.0, "d": 0.0, "mass": mass,
                             "com": [length / 2, 0.0, 0.0], "inertia": rod} for _ in range(n)]}
    d["simulation"]["plant"] = [{"mass": 1.2 * mass, "com": [0.55 * length, 0.0, 0.0],
                                 "inertia": [1.2 * v for v in rod]} for _ in range(n)]
    d["simulation"]["q0"] = [1.6] + [0.2] * (n - 1)
    d["simulation"]["qd0"] = [0.0] * n
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = [0.01] * n
    f, (cu, cv) = 500.0, PLANAR8_CAMERA["principal"]

    def point(xy: Sequence[float], s: float) -> list[float]:
        return [f * s * xy[0] + cu, -f * s * xy[1] + cv]

    desired, trajectories = [], []
    ref, tr = p51["regions"]["desired"], p51["trajectory"]
    for link in PLANAR8_POINTS[m]:
        s = link / n
        e = copy.deepcopy(ref)
        for region in [*e["external"], *e["internal"]]:
            region["center"] = point(region["center"], s)
            region["semi_axes"] = [f * s * a for a in region["semi_axes"]]
            region["weight"]["semi_axes"] = [f * s * a for a in region["weight"]["semi_axes"]]
        lo, up = e["task"]["lower"], e["task"]["upper"]
        e["task"]["lower"] = [f * s * lo[0] + cu, -f * s * up[1] + cv]
        e["task"]["upper"] = [f * s * up[0] + cu, -f * s * lo[1] + cv]
        desired.append(e)
        vx, vy = tr["varying"]
        trajectories.append({"constant": point(tr["constant"], s),
                             "varying": [f"{f * s}*({vx})", f"{-f * s}*({vy})"],
                             "period": tr["period"]})
    x: dict[str, Any] = {"kind": "image", "camera": dict(PLANAR8_CAMERA)}
    if m == 1:
        x["link"] = PLANAR8_POINTS[m][0]
        d["regions"]["desired"], d["trajectory"] = desired[0], trajectories[0]
    else:
        x["points"] = [{"link": k} for k in PLANAR8_POINTS[m]]
        d["regions"]["desired"], d["trajectory"] = desired, trajectories
    d["task"] = {"r": {"kind": "joint"}, "x": x}
    return d


def _planar8_lagrangian(p51: dict[str, Any]) -> dict[str, Any]:
    """The 8-link arm of :func:`_planar8_image` as ``robot.kind: planar`` (Lagrangian dynamics,
    x = the Cartesian tip with the 5.1 regions and trajectory unscaled): the formulation
    comparison of :func:`formulation_comparison`."""
    d = copy.deepcopy(p51)
    n = 8
    length, mass = 0.7218 / n, 2.4 / n
    d["name"] = "bench_planar8_lagrangian"
    d["codegen"] = {"prefix": "bench_p8l"}
    d["robot"]["links"] = [{"length": length, "mass": mass, "com": [length / 2, 0.0],
                            "inertia": mass * length**2 / 12} for _ in range(n)]
    d["simulation"]["plant"] = [{"mass": 1.2 * mass, "com": [0.55 * length, 0.0],
                                 "inertia": 1.2 * mass * length**2 / 12} for _ in range(n)]
    d["simulation"]["q0"] = [1.6] + [0.2] * (n - 1)
    d["simulation"]["qd0"] = [0.0] * n
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = [0.01] * n
    return d


def formulation_comparison() -> list[dict[str, Any]]:
    """CasADi operation counts of the same robot with different dynamics formulations (built,
    not compiled): the 6-DOF spec with ``dh_formulation`` ``rnea`` (default) and ``jacobian``
    (M from the link Jacobians, C from the Christoffel symbols by AD), and the 8-link planar arm
    as ``planar`` (symbolic Lagrangian) and as a DH chain (Newton-Euler). Empty when ``specs/``
    is absent."""
    import tempfile as _tempfile

    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build

    dh6, p51 = SPECS_DIR / "dh_6dof_cartesian.yaml", SPECS_DIR / "paper_5_1_singularity.yaml"
    if not (dh6.is_file() and p51.is_file()):
        return []
    rows = []

    def row(what: str, model: Any, seconds: float) -> dict[str, Any]:
        F = model.functions
        return {"robot": what, "n": model.n, "p": model.p, "build_s": seconds,
                **{f"{k}_operations": int(F[k].n_instructions())
                   for k in ("controller", "plant", "regressor")}}

    for formulation in ("rnea", "jacobian"):
        t0 = time.perf_counter()
        model = build(load_spec(dh6), dh_formulation=formulation)
        rows.append(row(f"dh_6dof_cartesian, {formulation}", model, time.perf_counter() - t0))
    import yaml

    with _tempfile.TemporaryDirectory(prefix="regfb-bench-formulations-") as tmp:
        for kind, doc in (("planar (Lagrangian)", _planar8_lagrangian(_read_yaml(p51))),
                          ("dh (Newton-Euler), image x", _planar8_image(_read_yaml(p51), 1))):
            path = Path(tmp) / f"{doc['name']}.yaml"
            path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
            t0 = time.perf_counter()
            model = build(load_spec(path))
            rows.append(row(f"8-link planar arm, {kind}", model, time.perf_counter() - t0))
    return rows


def scaling_variants(out_dir: str | os.PathLike[str]) -> list[Path]:
    """The specs of the scaling table beyond the ones benchmarked: a 3-DOF arm, the committed
    ``specs/elbow_3dof_singularity.yaml`` when it exists, else :func:`_elbow_3dof` written into
    ``out_dir``; and the planar 8-link arm with 1, 2 and 4 image feature points
    (:func:`_planar8_image`) written into ``out_dir``; built from
    ``specs/dh_6dof_cartesian.yaml`` and ``specs/paper_5_1_singularity.yaml``. Returns the paths
    (empty when ``specs/`` is absent)."""
    import yaml

    dh6, p51 = SPECS_DIR / "dh_6dof_cartesian.yaml", SPECS_DIR / "paper_5_1_singularity.yaml"
    if not (dh6.is_file() and p51.is_file()):
        return []
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    elbow = SPECS_DIR / "elbow_3dof_singularity.yaml"
    paths = [elbow] if elbow.is_file() else []
    docs = [] if paths else [_elbow_3dof(_read_yaml(dh6))]
    docs += [_planar8_image(_read_yaml(p51), m) for m in sorted(PLANAR8_POINTS)]
    for d in docs:
        path = out / f"{d['name']}.yaml"
        path.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
        paths.append(path)
    return paths


# ------------------------------------------------------------------------------------------------
# several specs


def bench(spec_paths: Sequence[str | os.PathLike[str]], *, quick: bool = False,
          log: Callable[[str], None] | None = None, scaling: bool = False) -> dict[str, Any]:
    """Benchmark every spec; one object: ``machine``, ``quick``, ``specs`` (name -> results),
    ``scaling_variants`` (name -> results of :func:`bench_spec` with ``scaling_only``, for the
    specs of :func:`scaling_variants` when ``scaling`` is true), ``scaling``
    (:func:`scaling_rows` of both), ``formulations`` (:func:`formulation_comparison`, with
    ``scaling``) and ``passed`` (every correctness check passed)."""
    machine = machine_info()
    specs: dict[str, Any] = {}
    for path in spec_paths:
        say = (lambda msg, _p=path: log(f"{_p}: {msg}")) if log else None
        r = bench_spec(path, quick=quick, log=say)
        specs[r["name"]] = r
    extra: dict[str, Any] = {}
    if scaling:
        with tempfile.TemporaryDirectory(prefix="regfb-bench-variants-") as tmp:
            from regfb_codegen.load import load_spec

            for path in scaling_variants(tmp):
                if load_spec(path).name in specs:  # benchmarked in full already
                    continue
                say = (lambda msg, _p=path.name: log(f"{_p}: {msg}")) if log else None
                r = bench_spec(path, quick=quick, log=say, scaling_only=True)
                if Path(tmp) in path.parents:
                    r["spec"] = f"(regfb_codegen.tools.bench.scaling_variants) {path.name}"
                extra[r["name"]] = r
    passed = all(
        r["c_harness_check"]["passed"]
        and r["numpy_reference_check"].get("passed", True)
        and r["c_python_binding_check_max_rel_diff"] <= 1e-12
        and r["sim_c_loop_check"]["passed"]
        for r in specs.values()) and all(r["c_harness_check"]["passed"] for r in extra.values())
    try:
        machine["loadavg_end"] = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        machine["loadavg_end"] = None
    return {"machine": machine, "quick": quick, "specs": specs, "scaling_variants": extra,
            "scaling": scaling_rows([*specs.values(), *extra.values()]),
            "formulations": formulation_comparison() if scaling else [], "passed": passed,
            "python_executable": sys.executable}


_SCALING_COLUMNS = (
    ("spec", "spec"), ("n", "n"), ("dim x", "nx"), ("features m", "m"), ("p", "p"),
    ("dynamics", "dynamics"), ("CasADi ops", "casadi_operation_count"),
    ("instructions / step", "callgrind_instructions_per_step"),
    ("C step ns", "c_step_ns"), ("core .c bytes", "core_c"),
    ("core .text bytes", "core_object_text"), ("controller .text bytes", "controller_text"),
    ("generate + compile s", "generate_and_compile_s"),
    ("without CM4 size s", "generate_and_compile_without_cm4_s"),
)


def scaling_rows(results: Any) -> list[dict[str, Any]]:
    """One row per benchmarked spec (any specs): dimensions, instruction count, code size and
    generation time, sorted by (n, dim x, m)."""
    rows = []
    for r in results:
        d = r["dimensions"]
        rows.append({
            "spec": r["name"], **d,
            "dynamics": r.get("dynamics"),
            "casadi_operation_count": r["casadi_operation_count"],
            "callgrind_instructions_per_step": r["callgrind_instructions_per_step"],
            "c_step_ns": r["c_step_ns"],
            **{k: r["generated_code_bytes"][k]
               for k in ("core_c", "core_object_text", "controller_text")},
            "generate_and_compile_s": r["generate_and_compile_s"],
            "generate_and_compile_without_cm4_s": r.get("generate_and_compile_without_cm4_s"),
        })
    return sorted(rows, key=lambda row: (row["n"], row["nx"], row["m"], row["spec"]))


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        if v >= 100:
            return f"{v:,.0f}"
        return f"{v:.3g}"
    if isinstance(v, int):
        return f"{v:,}"
    return str(v)


def scaling_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The scaling table (:func:`scaling_rows`) as Markdown."""
    head = "| " + " | ".join(h for h, _ in _SCALING_COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in _SCALING_COLUMNS) + "|"
    body = ["| " + " | ".join(_fmt(r.get(k)) for _, k in _SCALING_COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def summary_lines(result: dict[str, Any]) -> list[str]:
    """Human-readable report of :func:`bench`."""
    m = result["machine"]
    lines = [f"machine: {m['cpu_model']}, {m['logical_cpus']} logical CPUs, python "
             f"{m['python']}, casadi {m['casadi']}, {m['cc']}"]
    keys = ["c_step_ns", "c_python_binding_step_ns", "python_generated_step_ns",
            "casadi_function_step_ns", "casadi_buffer_step_ns", "numpy_reference_step_ns",
            "callgrind_instructions_per_step", "casadi_operation_count",
            "generate_and_compile_s", "generate_and_compile_without_cm4_s",
            "c_backend_30s_sampled_wall_s"]
    for name, r in result["specs"].items():
        lines.append(f"{name}:")
        for k in keys:
            lines.append(f"  {k:>36}: {_fmt(r.get(k))}")
        for k, v in r["generated_code_bytes"].items():
            lines.append(f"  {'generated_code_bytes.' + k:>36}: {_fmt(v)}")
        for k, v in r["sim_throughput"].items():
            lines.append(f"  {'sim_throughput.' + k:>36}: {_fmt(v)} sim s / wall s")
        chk = r["sim_c_loop_check"]
        lines.append(f"  sampled loop in C vs the Python loop: max rel diff "
                     f"{chk['max_rel_diff_vs_python_loop']:.1e}: "
                     f"{'ok' if chk['passed'] else 'FAILED'}")
        for k, v in r["ratios"].items():
            lines.append(f"  {k:>36}: {_fmt(v)}")
        chk = r["numpy_reference_check"]
        if "skipped" in chk:
            lines.append(f"  numpy reference: {'FAILED: ' if chk.get('passed') is False else ''}"
                         f"{chk['skipped']}")
        else:
            lines.append(f"  numpy reference vs generated: max rel diff {chk['max_rel_diff']:.2e}"
                         f" over {chk['states']} states (tolerance {chk['tolerance']:.0e}): "
                         f"{'ok' if chk['passed'] else 'FAILED'}")
        for t in r["targets"]:
            met = {True: "met", False: "MISSED", None: "not measured"}[t["met"]]
            lines.append(f"  target {t['target']}: {_fmt(t['value'])} -> {met}")
    for name, r in result.get("scaling_variants", {}).items():
        lines.append(f"{name} (scaling variant): C step {_fmt(r['c_step_ns'])} ns, "
                     f"{_fmt(r['callgrind_instructions_per_step'])} instructions, "
                     f"vs CasADi {r['c_harness_check']['max_rel_diff_vs_casadi']:.1e}")
    lines.append("")
    lines.append(scaling_markdown(result["scaling"]))
    return lines
