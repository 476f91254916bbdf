"""The report of ``regfb tune``: ``report.md``, ``report.json`` and two figures (stage **tools**).

``report.md`` holds the before/after table over the robustness set (worst tracking error over
the last period, its margin ``bound / error``, the latest settling time, the peak torque, the
saturated fraction of samples, the lint), the tuned values against the spec's, and the search's
convergence (best score so far per trial, also ``convergence.png``); ``errors.png`` draws the
tracking error of every run of the robustness set with the spec's and the tuned gains.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

__all__ = ["write_report", "best_so_far"]


def best_so_far(results: dict[int, dict[str, Any]]) -> list[tuple[int, float]]:
    """``(trial number, best score up to it)`` in trial order."""
    out, best = [], math.inf
    for n in sorted(results):
        best = min(best, float(results[n]["value"]))
        out.append((n, best))
    return out


def _fmt(v: Any, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{float(v):.4g}{unit}"


def _row(name: str, r: dict[str, Any], bound: float, lint: list[str]) -> str:
    worst = r.get("worst_error")
    margin = bound / worst if worst and math.isfinite(worst) and worst > 0 else None
    return (f"| {name} | {_fmt(worst)} | {_fmt(margin)} | {_fmt(r.get('t_converge'), ' s')} | "
            f"{_fmt(r.get('torque_max'))} | {_fmt(r.get('saturated_fraction'))} | "
            f"{'clean' if not lint else '; '.join(lint)} |")


def _figures(folder: Path, conv: list[tuple[int, float]], before: dict[str, Any],
             after: dict[str, Any], bound: float) -> list[str]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    ax.step([n for n, _ in conv], [v for _, v in conv], where="post")
    ax.set_xlabel("trial")
    ax.set_ylabel("best score so far (log10 of error / bound)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "convergence.png", dpi=110)
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    for res, style, tag in ((before, "--", "spec"), (after, "-", "tuned")):
        for run in res.get("runs", []):
            if run.get("t"):
                ax.semilogy(run["t"], [max(e, 1e-9) for e in run["e"]], style, lw=0.8,
                            label=f"{tag}: {run['label']}")
    ax.axhline(bound, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|x - x_d|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(folder / "errors.png", dpi=110)
    return ["convergence.png", "errors.png"]


def _engine_text(engine: str, settings: Any, duration: float, search: float | None,
                 verified: list[dict[str, Any]]) -> str:
    """What the trials ran on, and the verification."""
    plant = ("MuJoCo, the spec's plant (friction, armature, torque limits, encoders, delay)"
             if engine == "mujoco" else "regfb's plant, the lean sampled loop")
    out = f"Runs on {plant}"
    if engine == "mujoco" and float(getattr(settings, "screen", 0) or 0) > 0:
        out += (f"; each trial screened on regfb's plant in C first (MuJoCo only below "
                f"{settings.screen:g} times the bound)")
    out += "."
    if search is not None and search != duration:
        out += f" Trials over {search:g} s; the spec's gains and the best trials again over " \
               f"{duration:g} s:"
        out += " " + ", ".join(f"trial {v['trial']} score {v['search_value']:.3g} -> "
                               f"{v['value']:.3g} (worst {v['worst_error']:.4g})"
                               for v in verified) + "." if verified else " none lint-clean."
    return out


def write_report(folder: Path, *, spec_path: Path, output: Path, tun: list[Any],
                 values: dict[str, float], results: dict[int, dict[str, Any]],
                 before: dict[str, Any], after: dict[str, Any], lint_before: list[str],
                 lint_after: list[str], tuned: bool, bound: float, settings: Any,
                 duration: float, study_best: float | None, engine: str = "regfb",
                 search_duration: float | None = None,
                 verified: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Write ``report.md``, ``report.json`` and the figures; return the JSON's content
    (``duration`` the horizon of the before/after runs, ``search_duration`` that of the trials,
    ``verified`` the trials run again at ``duration``)."""
    from regfb_codegen.tools.tune.yamledit import format_value

    conv = best_so_far(results)
    figs = _figures(folder, conv, before, after, bound)
    wall = sum(float(r.get("load_s", 0)) + float(r.get("lint_s", 0)) + float(r.get("compile_s", 0))
               + float(r.get("runs_s", 0)) for r in results.values())
    lines = [f"# regfb tune: {spec_path.name}", "",
             f"Tuned spec: `{output}`. {len(results)} trials, seed {settings.seed}; "
             f"{len(before.get('runs', []))} runs per trial of {duration:g} s; bound {bound:g}.",
             "", _engine_text(engine, settings, duration, search_duration, verified or []), "", "| gains | worst error, last period | margin bound/error | settling | "
             "peak torque | saturated | lint |", "|---|---|---|---|---|---|---|",
             _row("spec", before, bound, lint_before), _row("tuned", after, bound, lint_after),
             ""]
    if not tuned:
        lines += ["No trial beat the spec's gains while passing the lint: the spec is kept.", ""]
    lines += ["| value | spec | tuned |", "|---|---|---|"]
    lines += [f"| `{t.name}` | {format_value(t.value)} | {format_value(values[t.name])} |"
              for t in tun]
    lines += ["", "| run | error (spec) | error (tuned) |", "|---|---|---|"]
    after_runs = {r["label"]: r for r in after.get("runs", [])}
    for r in before.get("runs", []):
        a = after_runs.get(r["label"], {})
        lines.append(f"| {r['label']} | {_fmt(r['error'])} | {_fmt(a.get('error'))} |")
    lines += ["", "Convergence (best score so far, log10 of worst error / bound):", "",
              ", ".join(f"{n}: {v:.3g}" for n, v in conv), "",
              f"Trial time, summed over the workers: {wall:.0f} s.", ""]
    lines += [f"![{f}]({f})" for f in figs]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
    content = {"spec": str(spec_path), "output": str(output), "tuned": tuned, "bound": bound,
               "trials": len(results), "values": values,
               "spec_values": {t.name: t.value for t in tun},
               "before": {k: before.get(k) for k in ("worst_error", "torque_max", "t_converge",
                                                      "saturated_fraction", "status")},
               "after": {k: after.get(k) for k in ("worst_error", "torque_max", "t_converge",
                                                    "saturated_fraction", "status")},
               "before_runs": [{k: v for k, v in r.items() if k not in ("t", "e")}
                               for r in before.get("runs", [])],
               "after_runs": [{k: v for k, v in r.items() if k not in ("t", "e")}
                              for r in after.get("runs", [])],
               "lint_before": lint_before, "lint_after": lint_after,
               "best_so_far": conv, "study_best": study_best, "trial_wall_s": wall,
               "figures": figs, "engine": engine,
               "search_duration": duration if search_duration is None else search_duration,
               "verified": verified or [], "trial": after.get("trial")}
    (folder / "report.json").write_text(json.dumps(content, indent=1, default=float) + "\n")
    return content
