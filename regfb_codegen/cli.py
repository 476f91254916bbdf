"""Command line: ``regfb generate | simulate | verify``.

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
    s.add_argument("--out", metavar="DIR", help="folder for the NPZ, CSV and PNG (default runs/<spec name>)")
    s.add_argument("--generated", metavar="DIR", help="generated folder (default generated/<spec name>)")
    s.add_argument("--json", action="store_true", help="print the metrics as one JSON object")

    v = sub.add_parser("verify", help="generated code vs symbolic model, Jacobians vs finite differences")
    v.add_argument("spec", metavar="SPEC")
    v.add_argument("--samples", type=int, default=10_000, metavar="N")
    v.add_argument("--generated", metavar="DIR")
    v.add_argument("--json", action="store_true")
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


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .plotting import plot_result
    from .simulation import simulate

    model = _load(args.spec)
    res = simulate(model, backend=args.backend, mode=args.mode, duration=args.duration,
                   generated_dir=args.generated)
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``regfb`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        return {"generate": _cmd_generate, "simulate": _cmd_simulate, "verify": _cmd_verify}[
            args.command
        ](args)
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
