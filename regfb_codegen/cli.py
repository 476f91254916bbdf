"""Command line: ``regfb generate | simulate | verify | bench | analyze``.

Exit codes: 0 ok, 1 a check failed, 2 bad input (spec or arguments). User errors print one line
(``file:line: key: message``) on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .errors import CheckFailed, GenerationError, RegfbError, SpecError

__all__ = ["main"]

EXIT_OK, EXIT_CHECK, EXIT_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's default prints usage + exits 2, keep it
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="regfb", description="Regional feedback controller toolchain (Li & Cheah).")
    p.add_argument("--version", action="version", version=f"regfb {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    g = sub.add_parser("generate", help="generate C and Python from specs")
    g.add_argument("specs", nargs="+", metavar="SPEC")
    g.add_argument("-o", "--output", metavar="DIR", help="output folder (one spec) or parent "
                   "folder (several specs); default generated/<spec name>")
    g.add_argument("--check", action="store_true",
                   help="do not write; exit 1 if the files on disk differ from what would be generated")
    g.add_argument("--real", choices=["double", "float"],
                   help="default precision of the generated C (overrides codegen.real; both "
                   "precisions compile from the same source)")

    s = sub.add_parser("simulate", help="closed-loop simulation of a spec")
    s.add_argument("spec", metavar="SPEC")
    s.add_argument("--backend", choices=["symbolic", "python", "c"])
    s.add_argument("--mode", choices=["continuous", "sampled"])
    s.add_argument("--duration", type=float, metavar="S")
    s.add_argument("--q0", metavar="Q1,Q2,...",
                   help="initial joint angles [rad], one per joint, comma-separated; numbers or "
                   "constant expressions (pi-0.1); default simulation.q0 (write --q0=-0.1,... "
                   "when the first value is negative)")
    s.add_argument("--out", metavar="DIR", help="folder for the NPZ, CSV and PNG (default runs/<spec name>)")
    s.add_argument("--generated", metavar="DIR", help="generated folder (default generated/<spec name>)")
    s.add_argument("--json", action="store_true", help="print the metrics as one JSON object")

    v = sub.add_parser("verify", help="generated code vs symbolic model, Jacobians vs finite differences")
    v.add_argument("spec", metavar="SPEC")
    v.add_argument("--samples", type=int, default=10_000, metavar="N")
    v.add_argument("--generated", metavar="DIR")
    v.add_argument("--json", action="store_true")

    b = sub.add_parser("bench", help="controller cost side by side: C, Python binding, pure "
                       "Python, CasADi, NumPy; instructions, code size, generation time")
    b.add_argument("specs", nargs="*", metavar="SPEC", help="default: specs/*.yaml")
    b.add_argument("--quick", action="store_true", help="short runs (for tests)")
    b.add_argument("--json", action="store_true", help="print the results as one JSON object")
    b.add_argument("--scaling", action="store_true",
                   help="add the scaling variants (3-DOF arm, planar 8-link arm with 1, 2, 4 "
                        "feature points) to the scaling table")

    a = sub.add_parser("analyze", help="closed loop linearized at the goal: poles, damping, "
                       "sampled-data stability and the longest stable sample period")
    a.add_argument("spec", metavar="SPEC")
    a.add_argument("--t0", type=float, default=0.0, metavar="S",
                   help="time at which the trajectory is frozen (default 0)")
    a.add_argument("--rate", type=float, metavar="HZ", help="control rate (default the spec's)")
    a.add_argument("--json", action="store_true", help="print the results as one JSON object")

    lt = sub.add_parser("lint", help="check the conditions of the global-convergence theorem "
                        "by sampling the workspace (coverage, overlap, Jacobians, regions, Eq. 53, "
                        "equilibria)")
    lt.add_argument("spec", metavar="SPEC")
    lt.add_argument("--samples", type=int, default=4000, metavar="N",
                    help="joint-space samples (default 4000)")
    lt.add_argument("--json", action="store_true", help="print the findings as one JSON object")
    return p


def _load(path: str, real: str | None = None) -> Any:
    import dataclasses

    from .controller import build
    from .spec import load_spec

    spec = load_spec(path)
    if real is not None:
        spec = dataclasses.replace(spec, codegen=dataclasses.replace(spec.codegen, real=real))
    return build(spec)


def _cmd_generate(args: argparse.Namespace) -> int:
    from . import codegen

    models = [_load(p, args.real) for p in args.specs]  # validate every spec before writing
    names = [m.name for m in models]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SpecError(f"several specs have the name {sorted(dup)}; names must be unique")
    status = EXIT_OK
    for m in models:
        if args.output and len(models) == 1:
            out = Path(args.output)
        else:
            out = Path(args.output or "generated") / m.name
        if args.check:
            diffs = codegen.check(m, out)
            if diffs:
                status = EXIT_CHECK
                print(f"{out}: stale ({len(diffs)} difference(s)); run 'regfb generate {m.spec.file}'")
                for d in diffs:
                    print(f"  {d}")
            else:
                print(f"{out}: up to date")
        else:
            codegen.generate(m, out)
            print(f"{out}: generated")
    return status


def _checks(model: Any, metrics: dict[str, Any]) -> list[str]:
    """Failed simulation checks declared in the spec (``simulation.checks``)."""
    checks = getattr(model.spec.simulation, "checks", None) or {}
    failed = []
    for key, limit in dict(checks).items():
        val = metrics.get(key)
        if val is None or not (val <= limit):
            failed.append(f"{key} = {val} exceeds {limit}")
    return failed


def _parse_q0(text: str, n: int) -> list[float]:
    """The joint angles of ``--q0``: n comma-separated numbers or constant expressions."""
    from .expr import constant_value

    parts = [p.strip() for p in text.split(",")]
    if len(parts) != n:
        raise SpecError(f"--q0 expects {n} comma-separated joint angles (one per joint), "
                        f"found {len(parts)}: {text!r}")
    values = []
    for i, p in enumerate(parts):
        try:
            values.append(constant_value(p))
        except SpecError as e:
            raise SpecError(f"--q0: joint {i + 1}: {e.message}") from None
    return values


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .plotting import plot_result
    from .simulation import simulate

    model = _load(args.spec)
    q0 = None if args.q0 is None else _parse_q0(args.q0, model.n)
    res = simulate(model, backend=args.backend, mode=args.mode, duration=args.duration,
                   generated_dir=args.generated, q0=q0)
    out = Path(args.out or Path("runs") / model.name)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{model.name}_{res.metrics['backend']}_{res.metrics['mode']}"
    res.save_npz(str(out / f"{stem}.npz"))
    res.to_csv(str(out / f"{stem}.csv"))
    png = plot_result(res, model, str(out / f"{stem}.png"))
    failed = _checks(model, res.metrics)
    metrics = dict(res.metrics)
    metrics["files"] = [str(out / f"{stem}.npz"), str(out / f"{stem}.csv"), str(png)]
    metrics["checks_failed"] = failed
    if args.json:
        from .simulation import _jsonable

        print(json.dumps(_jsonable(metrics), sort_keys=True))
    else:
        for k in sorted(metrics):
            print(f"{k:>32}: {metrics[k]}")
        for f in failed:
            print(f"CHECK FAILED: {f}", file=sys.stderr)
    return EXIT_CHECK if failed else EXIT_OK


def _cmd_verify(args: argparse.Namespace) -> int:
    from .verify import verify

    if args.samples < 1:
        raise SpecError(f"--samples must be >= 1, found {args.samples}")
    model = _load(args.spec)
    rep = verify(model, samples=args.samples, generated_dir=args.generated)
    if args.json:
        print(json.dumps(rep.as_dict(), sort_keys=True))
    else:
        print("\n".join(rep.lines()))
    return EXIT_OK if rep.passed else EXIT_CHECK


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import bench, summary_lines
    from .spec import load_spec

    paths = list(args.specs) or sorted(str(p) for p in Path("specs").glob("*.yaml"))
    if not paths:
        raise SpecError("no SPEC given and no specs/*.yaml here")
    names = [load_spec(p).name for p in paths]  # validate every spec before measuring
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SpecError(f"several specs have the name {sorted(dup)}; names must be unique")
    log = None if args.json else (lambda msg: print(msg, file=sys.stderr, flush=True))
    result = bench(paths, quick=args.quick, log=log, scaling=args.scaling)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        print("\n".join(summary_lines(result)))
    if not result["passed"]:
        print("regfb: check failed: a benchmarked implementation disagrees with the generated "
              "code", file=sys.stderr)
    return EXIT_OK if result["passed"] else EXIT_CHECK


def _cmd_analyze(args: argparse.Namespace) -> int:
    import math

    from .analyze import analyze, summary_lines

    if args.rate is not None and not (args.rate > 0 and math.isfinite(args.rate)):
        raise SpecError(f"--rate must be a positive number, found {args.rate}")
    if not math.isfinite(args.t0):
        raise SpecError(f"--t0 must be finite, found {args.t0}")
    model = _load(args.spec)
    rep = analyze(model, t0=args.t0, rate_hz=args.rate)
    ok = bool(rep["continuous_stable"]) and rep["verification"]["passed"] \
        and rep["verification"]["spec_rate_run"]["predicted"] == "stable"
    if args.json:
        print(json.dumps(rep, sort_keys=True))
    else:
        print("\n".join(summary_lines(rep)))
    return EXIT_OK if ok else EXIT_CHECK


def _cmd_lint(args: argparse.Namespace) -> int:
    from .lint import lint

    if args.samples < 10:
        raise SpecError(f"--samples must be >= 10, found {args.samples}")
    rep = lint(_load(args.spec), samples=args.samples)
    if args.json:
        print(json.dumps(rep.as_dict(), sort_keys=True))
    else:
        print("\n".join(rep.lines()))
    return EXIT_OK if rep.ok else EXIT_CHECK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``regfb`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        return {"generate": _cmd_generate, "simulate": _cmd_simulate, "verify": _cmd_verify,
                "bench": _cmd_bench, "analyze": _cmd_analyze, "lint": _cmd_lint}[args.command](args)
    except SpecError as e:
        print(f"regfb: error: {e.one_line()}", file=sys.stderr)
        return EXIT_INPUT
    except CheckFailed as e:
        print(f"regfb: check failed: {e}", file=sys.stderr)
        return EXIT_CHECK
    except (GenerationError, RegfbError) as e:
        print(f"regfb: error: {e}", file=sys.stderr)
        return EXIT_CHECK
    except OSError as e:
        print(f"regfb: error: {e}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
