"""What every measurement of ``regfb bench`` uses: the compiler, the flags, the recorded states
and the Python timing loop (see :mod:`regfb_codegen.tools.bench`)."""

from __future__ import annotations

import gc
import importlib.util
import itertools
import math
import os
import re
import shlex
import shutil
import statistics
import subprocess
import time
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import GenerationError, ToolError

__all__ = ["C_FLAGS", "FLAG_VARIANTS", "STATES", "SIM_RATE_HZ", "cpu_flags", "cc_command",
           "run_tool", "signature", "random_states", "time_python", "load_py", "max_rel"]

#: Number of recorded states the timing loops cycle through (a power of two).
STATES = 256

#: Control rate of the simulations the bench runs [Hz].
SIM_RATE_HZ = 1000.0

#: The flags of the generated Makefile: the headline C step is timed with them.
C_FLAGS = ("-std=c99", "-O2")
#: Other compiler flags the C step is timed with (``c_step_ns_by_flags``; not the headline):
#: -O2 without gcc's straight-line (SLP) vectorizer, which gcc 12 turns on at -O2 and which
#: packs scalar operations of the generated code into SSE2 pairs with extra shuffles (still
#: portable and bit-identical); VEX-encoded AVX2 code without contraction (``-std=c99`` keeps
#: ``-ffp-contract=off``); the native ISA at -O3; and the native ISA with FMA contraction (no
#: longer bit-identical). The AVX2 variant is skipped when /proc/cpuinfo does not list avx2 and
#: fma.
FLAG_VARIANTS = (("-std=c99", "-O2", "-fno-tree-slp-vectorize"),
                 ("-std=c99", "-O2", "-mavx2", "-mfma"),
                 ("-std=c99", "-O3", "-march=native"),
                 ("-std=c99", "-O2", "-march=native", "-ffp-contract=fast"))


def cpu_flags() -> set[str]:
    """The ISA flags of ``/proc/cpuinfo`` (empty where it cannot be read)."""
    try:
        m = re.search(r"^flags\s*:\s*(.+)$", Path("/proc/cpuinfo").read_text(), re.M)
    except OSError:
        return set()
    return set(m.group(1).split()) if m else set()


def cc_command() -> list[str]:
    """The C compiler command (``$CC`` or ``gcc``), split into words.

    Raises
    ------
    ToolError
        The compiler is not found.
    """
    cc = shlex.split(os.environ.get("CC", "") or "gcc")
    if not cc or shutil.which(cc[0]) is None:
        raise ToolError(f"C compiler {cc[0] if cc else ''!r} not found (install gcc or set CC)")
    return cc


def run_tool(cmd: Sequence[str], cwd: Path, what: str) -> str:
    """Run ``cmd`` in ``cwd`` and return its standard output.

    Raises
    ------
    GenerationError
        The command failed (``what`` names it in the message, with its output).
    """
    proc = subprocess.run(list(cmd), cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise GenerationError(f"{what} failed ({shlex.join(cmd)}):\n{proc.stderr}{proc.stdout}")
    return proc.stdout


def signature(f: Any) -> tuple[list[tuple[str, int]], list[tuple[str, int]]]:
    """``(inputs, outputs)`` of the CasADi function ``f`` as (name, number of entries)."""
    ins = [(f.name_in(i), f.nnz_in(i)) for i in range(f.n_in())]
    outs = [(f.name_out(i), f.nnz_out(i)) for i in range(f.n_out())]
    return ins, outs


def random_states(model: Any, count: int, seed: int) -> list[list[np.ndarray]]:
    """``count`` random controller inputs: q ~ U(-pi, pi), q-dot ~ U(-1, 1) rad/s,
    t ~ U(0, duration), theta_hat = theta_hat(0) * U(0.8, 1.2) (per input of ``controller``)."""
    f = model.functions["controller"]
    ins, _ = signature(f)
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


def time_python(fn: Callable[..., Any], args: Sequence[tuple], seconds: float,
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


def load_py(path: Path, name: str) -> types.ModuleType:
    """The Python file ``path`` imported as a module called ``name`` (not in ``sys.modules``)."""
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover
        raise GenerationError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def max_rel(a: Sequence[Any], b: Sequence[Any]) -> float:
    """max over outputs of ||a - b||_inf / max(||b||_inf, 1e-9)."""
    worst = 0.0
    for x, y in zip(a, b, strict=True):
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
        d = float(np.max(np.abs(x - y))) / max(float(np.max(np.abs(y))), 1e-9)
        worst = max(worst, d if math.isfinite(d) else math.inf)
    return worst
