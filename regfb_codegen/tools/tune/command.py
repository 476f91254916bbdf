"""The ``regfb tune`` subcommand: its arguments and their checks (stage **tools**; the command
line, :mod:`regfb_codegen.cli`, adds the parser and dispatches here)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from regfb_codegen.errors import SpecError

__all__ = ["add_tune_parser", "cmd_tune"]


def add_tune_parser(sub: Any) -> None:
    """Add ``regfb tune`` to the subparsers ``sub``."""
    tu = sub.add_parser("tune", help="search the gains (k_p, alpha, K_s, L_d, k_r, k_x, k_c, "
                        "k_T) for the smallest worst tracking error over starts and +-30 %% "
                        "mass, lint-clean; Optuna on Dask, resumable; writes the tuned spec")
    tu.add_argument("spec", metavar="SPEC")
    tu.add_argument("-o", "--output", required=True, metavar="TUNED.yaml",
                    help="the tuned spec (the original's comments and layout kept)")
    tu.add_argument("--trials", type=int, default=60, metavar="N",
                    help="finished trials, the spec's gains included (default 60)")
    tu.add_argument("--gains", metavar="K1,K2", help="tune only these keys (k_p, alpha_x, "
                    "alpha_r, K_s, L_d, k_r, k_x, k_c, k_T; default all the spec has)")
    tu.add_argument("--seed", type=int, default=0, help="seed of the sampler and the starts")
    tu.add_argument("--starts", type=int, default=0, metavar="K",
                    help="starts from the atlas's Sobol sampler besides simulation.q0 (0)")
    tu.add_argument("--mass", type=float, default=0.3, metavar="S",
                    help="plants with the model's link masses and inertias times 1 -/+ S (0.3; "
                         "0: the spec's plant only)")
    tu.add_argument("--span", type=float, default=30.0, metavar="F",
                    help="each gain searched in [v/F, v*F], log scale (default 30)")
    tu.add_argument("--duration", type=float, metavar="S", help="horizon (default the spec's)")
    tu.add_argument("--engine", choices=("spec", "regfb"), default="spec",
                    help="the trials' plant: the spec's engine (MuJoCo with simulation.engine: "
                         "mujoco, the spec's friction, encoders, delay) or regfb's lean loop")
    tu.add_argument("--screen", type=float, default=30.0, metavar="R",
                    help="on MuJoCo: run a trial there only if regfb's plant in C errs below R "
                         "times the bound (30; 0: no screen)")
    tu.add_argument("--verify-duration", type=float, metavar="S",
                    help="run the best trials and the spec's gains again over S s (the trials "
                         "over --duration): the tuned gains are the verified best")
    tu.add_argument("--verify", type=int, default=3, metavar="N",
                    help="trials verified with --verify-duration (default 3)")
    tu.add_argument("--timeout", type=float, metavar="S",
                    help="ask no new batch of trials after S s of search (then fewer than "
                         "--trials); the verification and the report follow")
    tu.add_argument("--decimate", type=int, default=10, metavar="K",
                    help="diagnostics on every K-th sample (default 10)")
    tu.add_argument("--lint-samples", type=int, default=200, metavar="N",
                    help="joint samples of each trial's equilibrium search (0: none)")
    tu.add_argument("--final-lint-samples", type=int, default=1000, metavar="N",
                    help="joint samples of the whole lint of the spec and of the best trials")
    tu.add_argument("--workers", type=int, default=2, metavar="W",
                    help="local Dask worker processes (default 2; 0: in this process)")
    tu.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster")
    tu.add_argument("--out", metavar="DIR", help="search folder: journal, report, figures "
                    "(default runs/<spec name>/tune)")
    tu.add_argument("--resume", action="store_true", help="continue the search in --out")
    tu.add_argument("--json", action="store_true", help="print the report alone, as JSON")


def _count(name: str, value: int, low: int, high: int) -> None:
    if not low <= value <= high:
        raise SpecError(f"{name} must be an integer in [{low}, {high}], found {value}")


def cmd_tune(args: Any) -> int:
    """Run ``regfb tune`` (0 when a lint-clean tuned spec was written, 1 when the spec's gains
    were kept)."""
    from regfb_codegen.load import load_spec
    from regfb_codegen.tools.tune import TuneSettings, run_tune

    spec = load_spec(args.spec)
    _count("--trials", args.trials, 1, 100000)
    _count("--starts", args.starts, 0, 1024)
    _count("--decimate", args.decimate, 1, 1000000)
    _count("--lint-samples", args.lint_samples, 0, 1000000)
    _count("--final-lint-samples", args.final_lint_samples, 10, 1000000)
    _count("--workers", args.workers, 0, 1024)
    if not (0 <= args.mass < 1):
        raise SpecError(f"--mass must be in [0, 1), found {args.mass:g}")
    if not (math.isfinite(args.span) and args.span > 1):
        raise SpecError(f"--span must be a number > 1, found {args.span:g}")
    for flag, v in (("--duration", args.duration), ("--verify-duration", args.verify_duration),
                    ("--timeout", args.timeout)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise SpecError(f"{flag} must be a positive number of seconds, found {v:g}")
    if not (math.isfinite(args.screen) and args.screen >= 0):
        raise SpecError(f"--screen must be a number >= 0, found {args.screen:g}")
    _count("--verify", args.verify, 1, 100)
    out_spec = Path(args.output)
    if out_spec.resolve() == Path(args.spec).resolve():
        raise SpecError(f"-o {args.output}: would overwrite the spec; choose another file")
    if not out_spec.parent.is_dir():
        raise SpecError(f"-o {args.output}: folder {out_spec.parent} does not exist")
    gains = tuple(g.strip() for g in (args.gains or "").split(",") if g.strip())
    known = {"k_p", "alpha_x", "alpha_r", "K_s", "L_d", "k_r", "k_x", "k_c", "k_T"}
    if set(gains) - known:
        raise SpecError(f"--gains: unknown key {sorted(set(gains) - known)[0]!r}; expected "
                        f"some of {', '.join(sorted(known))}")
    settings = TuneSettings(gains=gains, trials=args.trials, seed=args.seed, starts=args.starts,
                            mass=args.mass, span=args.span, duration=args.duration,
                            decimate=args.decimate, lint_samples=args.lint_samples,
                            final_lint_samples=args.final_lint_samples, engine=args.engine,
                            screen=args.screen, verify_duration=args.verify_duration,
                            verify=args.verify, timeout=args.timeout)
    folder = Path(args.out or Path("runs") / spec.name / "tune")
    show = not args.json and sys.stderr.isatty()
    rep = run_tune(args.spec, out_spec, folder, settings, workers=args.workers,
                   scheduler=args.scheduler, resume=args.resume, show_progress=show)
    if args.json:
        print(json.dumps(rep, sort_keys=True, default=float))
    else:
        b, a = rep["before"], rep["after"]
        print(f"tune {spec.name}: {rep['trials']} trials; worst error {b['worst_error']:.4g} -> "
              f"{a['worst_error']:.4g} (bound {rep['bound']:g}); peak torque "
              f"{b['torque_max']:.4g} -> {a['torque_max']:.4g}; lint "
              f"{'clean' if not rep['lint_after'] else ', '.join(rep['lint_after'])}")
        print(f"  wrote {out_spec} and {folder / 'report.md'}")
    return 0 if rep["tuned"] else 1
