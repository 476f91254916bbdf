"""Several specs through ``regfb bench`` and the report: one result object for every spec (and
the scaling variants), the scaling table, the human-readable summary, and the command line of
``python -m regfb_codegen.tools.bench`` (the options of ``regfb bench``)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from regfb_codegen.tools.bench.machine import machine_info
from regfb_codegen.tools.bench.measurements import bench_spec
from regfb_codegen.tools.bench.variants import formulation_comparison, scaling_variants

__all__ = ["bench", "scaling_rows", "scaling_markdown", "summary_lines", "main"]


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
        })
    return sorted(rows, key=lambda row: (row["n"], row["nx"], row["m"], row["spec"]))


def _fmt(v: Any) -> str:
    """A number of the report: thousands separated, 3 significant digits below 100."""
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
            "generate_and_compile_s",
            "c_backend_30s_sampled_wall_s", "lint_wall_s"]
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


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m regfb_codegen.tools.bench [SPEC ...] [--quick] [--json] [--scaling]``.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``); the options of ``regfb bench``.

    Returns
    -------
    int
        0 when every correctness check passed, 1 otherwise (as ``regfb bench``).
    """
    p = argparse.ArgumentParser(prog="python -m regfb_codegen.tools.bench",
                                description="controller cost side by side (as regfb bench)")
    p.add_argument("specs", nargs="*", metavar="SPEC", help="default: specs/*.yaml")
    p.add_argument("--quick", action="store_true", help="short runs (for tests)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--scaling", action="store_true", help="add the scaling variants")
    args = p.parse_args(argv)
    paths = list(args.specs) or sorted(str(q) for q in Path("specs").glob("*.yaml"))
    if not paths:
        p.error("no SPEC given and no specs/*.yaml here")
    log = None if args.json else (lambda msg: print(msg, file=sys.stderr, flush=True))
    result = bench(paths, quick=args.quick, log=log, scaling=args.scaling)
    print(json.dumps(result, sort_keys=True) if args.json else "\n".join(summary_lines(result)))
    return 0 if result["passed"] else 1
