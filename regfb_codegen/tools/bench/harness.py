"""The C timing harness of ``regfb bench``: source written at bench time, compiled with the
generated sources, checked against CasADi, timed, and counted under callgrind."""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import GenerationError
from regfb_codegen.tools.bench.common import max_rel, run_tool, signature

__all__ = ["harness_source", "compile_and_time", "callgrind_per_call"]


def _c_number(v: float) -> str:
    if not math.isfinite(v):  # pragma: no cover - the states are finite
        raise ValueError(v)
    return repr(float(v))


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
    ins, outs = signature(f)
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


def compile_and_time(cc: Sequence[str], flags: Sequence[str], sources: Sequence[str],
                     exe: Path, want: Sequence[np.ndarray], count: int,
                     repeats: int) -> tuple[float, list[float]]:
    """Compile a harness, check its outputs against ``want`` (per state, outputs concatenated),
    time it; ``(max relative difference, ns per call of each repeat)``."""
    work = exe.parent
    run_tool([*cc, *flags, "-I.", "-o", exe.name, *sources, "-lm"], work, "compile harness")
    lines = run_tool([str(exe), "check"], work, "harness check").splitlines()
    if len(lines) != len(want):  # pragma: no cover
        raise GenerationError(f"{exe.name} check printed {len(lines)} lines, not {len(want)}")
    worst = 0.0
    for line, w in zip(lines, want, strict=True):
        worst = max(worst, max_rel([np.array([float(v) for v in line.split()])], [w]))
    out = run_tool([str(exe), "time", str(count), str(repeats)], work, "harness time")
    return worst, [float(v) for v in out.split()]


def callgrind_per_call(exe: Path, n1: int, n2: int, work: Path) -> float:
    """Instructions per call: (total(n2 calls) - total(n1 calls)) / (n2 - n1)."""
    return (_callgrind_total(exe, n2, work) - _callgrind_total(exe, n1, work)) / (n2 - n1)


def _callgrind_total(exe: Path, count: int, work: Path) -> int:
    out = work / f"callgrind.{count}.out"
    run_tool(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), "calls",
          str(count)], work, "valgrind")
    text = out.read_text()
    m = re.search(r"^(?:summary|totals):\s*(\d+)", text, re.M)
    if not m:  # pragma: no cover
        raise GenerationError(f"no instruction total in {out}")
    return int(m.group(1))
