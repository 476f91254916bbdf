"""``regfb atlas``: closed-loop runs from everywhere, classified, explained, summarised.

:func:`run_atlas` plans the runs (:mod:`~regfb_codegen.tools.atlas.starts`), cuts them into
chunks and executes them (:mod:`~regfb_codegen.tools.atlas.engine`: this process or Dask), each
on the lean path of :mod:`regfb_codegen.run.lean` and classified
(:mod:`~regfb_codegen.tools.atlas.classify`); then it explains each run that does not converge by
the lint's findings (:mod:`~regfb_codegen.tools.atlas.explain`) and writes, in the atlas folder:

``results.parquet``
    One row per run (its start ``q0_*``, plant ``pi_*``, noise seed, outcome, times, errors,
    end point, explanation).
``summary.json``
    :func:`summarise`: the fractions per class, the worst runs with their starts and
    explanations, the times' quantiles and the throughput.
``chunks/``, ``plan.json``
    The per-chunk results and the settings (``--resume``).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.tools.atlas.classify import OUTCOMES, tracking_bound
from regfb_codegen.tools.atlas.engine import chunk_size_for, execute
from regfb_codegen.tools.atlas.explain import explain
from regfb_codegen.tools.atlas.starts import plan_runs
from regfb_codegen.tools.atlas.worker import Chunk, spec_digest

__all__ = ["AtlasSettings", "run_atlas", "summarise", "WORST"]

#: Runs listed per class in the summary's ``worst``.
WORST = 5


@dataclass(frozen=True)
class AtlasSettings:
    """The options of an atlas (``regfb atlas``'s arguments).

    Attributes
    ----------
    starts : int
        Number of starts.
    sampler : str
        ``sobol``, ``halton`` or ``grid``.
    seed : int
        Seed of the starts, perturbations (and hence of every result).
    perturbations, perturb_scale : int, float
        Perturbed plants per start and their relative half-width.
    noise_seeds : int
        Noise seeds per start and plant (0: the spec's).
    duration : float or None
        Horizon [s]; default ``simulation.duration``.
    decimate : int
        Diagnostics grid of the lean path.
    chunk_size : int or None
        Runs per chunk (default :func:`~regfb_codegen.tools.atlas.engine.chunk_size_for`).
    lint_samples : int
        Joint samples of the lint that explains the failures (0: no lint).
    """

    starts: int = 256
    sampler: str = "sobol"
    seed: int = 0
    perturbations: int = 0
    perturb_scale: float = 0.1
    noise_seeds: int = 0
    duration: float | None = None
    decimate: int = 10
    chunk_size: int | None = None
    lint_samples: int = 2000


def _names(model: Any) -> dict[str, list[str]]:
    n = [str(j + 1) for j in range(model.n)]
    diag = model.functions["diagnostics"]
    nx = int(diag.nnz_out(list(diag.name_out()).index("x")))
    xs = [str(k + 1) for k in range(nx)]
    pis = [str(j + 1) for j in range(len(model.pi_true))]
    return {"q0": n, "q_end": n, "pi": pis, "x_start": xs, "x_end": xs}


def _lint_findings(model: Any, samples: int, seed: int) -> list[Any]:
    if samples <= 0:
        return []
    from regfb_codegen.checks.lint import lint

    return list(lint(model, samples=samples, seed=seed).findings)


def _explain_table(model: Any, table: Any, findings: list[Any]) -> Any:
    """``table`` with the columns ``explanation``, ``explained_by``, ``witness_distance``."""
    import pyarrow as pa

    cols = table.to_pydict()
    names = _names(model)
    R = table.num_rows
    q_end = np.column_stack([cols[f"q_end_{s}"] for s in names["q_end"]]) if R else None
    x_end = np.column_stack([cols[f"x_end_{s}"] for s in names["x_end"]]) if R else None
    out: dict[str, list[Any]] = {"explanation": [], "explained_by": [], "witness_distance": []}
    for i in range(R):
        e = explain(model, findings, cols["outcome"][i],
                    {"q_end": q_end[i] if q_end is not None else None,
                     "x_end": x_end[i] if x_end is not None else None,
                     "det_B_min": cols["det_B_min"][i], "det_B_end": cols["det_B_end"][i],
                     "weight_band_end": cols["weight_band_end"][i],
                     "rho_end": cols["rho_end"][i] if "rho_end" in cols else None})
        for k in out:
            out[k].append(e[k])
    for k, v in out.items():
        table = table.append_column(k, pa.array(v))
    return table


def _quantiles(v: np.ndarray) -> dict[str, float | None]:
    v = v[np.isfinite(v)]
    if not v.size:
        return {"count": 0, "median": None, "p90": None, "max": None}
    return {"count": int(v.size), "median": float(np.median(v)),
            "p90": float(np.quantile(v, 0.9)), "max": float(np.max(v))}


def summarise(model: Any, table: Any, *, bound: float, bound_source: str,
              settings: AtlasSettings, timing: dict[str, Any]) -> dict[str, Any]:
    """The JSON summary of an atlas (module docstring)."""
    cols = table.to_pydict()
    R = table.num_rows
    outcome = np.array(cols["outcome"], dtype=object)
    names = _names(model)
    counts = {k: int(np.sum(outcome == k)) for k in OUTCOMES}
    err = np.asarray(cols["error_max_last_period"], dtype=float)
    worst = []
    for k in OUTCOMES[1:]:
        idx = np.flatnonzero(outcome == k)
        order = idx[np.argsort(-np.nan_to_num(err[idx], nan=np.inf))][:WORST]
        for i in order:
            worst.append({
                "run": int(cols["run"][i]), "outcome": k, "reason": cols["reason"][i],
                "q0": [float(cols[f"q0_{s}"][i]) for s in names["q0"]],
                "q_end": [float(cols[f"q_end_{s}"][i]) for s in names["q_end"]],
                "x_end": [float(cols[f"x_end_{s}"][i]) for s in names["x_end"]],
                "noise_seed": int(cols["noise_seed"][i]),
                "error_max_last_period": None if not np.isfinite(err[i]) else float(err[i]),
                "explanation": cols["explanation"][i]})
    failed = (outcome != "converged") & (outcome != "converged_late")
    expl = np.array(cols["explained_by"], dtype=object)
    by: dict[str, int] = {}
    for e in expl[failed]:
        by[e or "unexplained"] = by.get(e or "unexplained", 0) + 1
    run_wall = np.asarray(cols["wall_time_s"], dtype=float)
    elapsed = float(timing.get("elapsed_s", 0.0))
    return {
        "spec": str(model.spec.name), "runs": R, "starts": int(settings.starts),
        "settings": asdict(settings), "bound": bound, "bound_source": bound_source,
        "counts": counts, "fractions": {k: (v / R if R else 0.0) for k, v in counts.items()},
        "failures_explained_by": by,
        "times": {"t_converge": _quantiles(np.asarray(cols["t_converge"], dtype=float)),
                  "t_x_enter": _quantiles(np.asarray(cols["t_x_enter"], dtype=float)),
                  "t_r_exit": _quantiles(np.asarray(cols["t_r_exit"], dtype=float))},
        "worst": worst,
        "timing": {**{k: v for k, v in timing.items() if k != "tables"},
                   "run_wall_mean_s": float(np.mean(run_wall)) if R else None,
                   "runs_per_s": (timing.get("ran_runs", 0) / elapsed) if elapsed > 0 else None},
    }


def run_atlas(spec: str | os.PathLike[str], out: str | os.PathLike[str],
              settings: AtlasSettings, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False,
              show_progress: bool = False, figures: bool = True) -> dict[str, Any]:
    """Plan, run, classify, explain and summarise an atlas of a spec.

    Parameters
    ----------
    spec : path
        The spec file (the workers read it: on a remote cluster it must be at the same path).
    out : path
        The atlas folder.
    settings : AtlasSettings
        What to run.
    workers : int, optional
        0: in this process, no Dask; n: an embedded local cluster of n worker processes (default
        the machine's cores); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler.
    resume : bool
        Continue an atlas whose folder holds some chunks already.
    show_progress : bool
        Draw a progress bar on stderr.
    figures : bool
        Write the figures (:mod:`~regfb_codegen.tools.atlas.figures`).

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build

    spec_path = str(Path(spec).resolve())
    folder = Path(out)
    model = build(load_spec(spec_path))
    duration = float(model.spec.simulation.duration if settings.duration is None
                     else settings.duration)
    bound, source = tracking_bound(model)
    plan = plan_runs(model, settings.starts, sampler=settings.sampler, seed=settings.seed,
                     perturbations=settings.perturbations, perturb_scale=settings.perturb_scale,
                     noise_seeds=settings.noise_seeds)
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    size = settings.chunk_size or chunk_size_for(len(plan))
    digest = spec_digest(spec_path)
    if n_workers == 0 and scheduler is None:  # this process is the worker: reuse the model
        from regfb_codegen.tools.atlas.worker import adopt_model

        adopt_model(digest, model)
    chunks = [Chunk(index=k, spec=spec_path, digest=digest, runs=np.arange(a, min(a + size, len(plan))),
                    start=plan.start[a:a + size], q0=plan.q0[a:a + size], pi=plan.pi[a:a + size],
                    noise_seed=plan.noise_seed[a:a + size], duration=duration,
                    decimate=int(settings.decimate), bound=bound)
              for k, a in enumerate(range(0, len(plan), size))]
    plan_json = {**asdict(settings), "duration": duration, "chunk_size": size,
                 "spec_digest": digest, "runs": len(plan), "bound": bound}
    res = execute(chunks, folder, plan_json, _names(model), workers=n_workers,
                  scheduler=scheduler, resume=resume, show_progress=show_progress)
    table = pa.concat_tables([res["tables"][k] for k in sorted(res["tables"])])
    table = _explain_table(model, table, _lint_findings(model, settings.lint_samples,
                                                        settings.seed))
    pq.write_table(table, folder / "results.parquet")
    timing = {k: res[k] for k in ("ran", "ran_runs", "resumed", "elapsed_s", "run_wall_s",
                                  "task_wall_s", "setup_s")}
    timing["workers"] = n_workers if scheduler is None else None
    timing["scheduler"] = scheduler
    timing["chunk_size"] = size
    busy = res["task_wall_s"] - res["setup_s"]
    timing["task_overhead_fraction"] = 1.0 - res["run_wall_s"] / busy if busy > 0 else None
    summary = summarise(model, table, bound=bound, bound_source=source, settings=settings,
                        timing=timing)
    (folder / "summary.json").write_text(json.dumps(_clean(summary), indent=1, sort_keys=True)
                                         + "\n")
    if figures:
        from regfb_codegen.tools.atlas.figures import atlas_figures

        summary["figures"] = [Path(f).name for f in atlas_figures(model, table, folder,
                                                                   bound=bound)]
        (folder / "summary.json").write_text(json.dumps(_clean(summary), indent=1,
                                                        sort_keys=True) + "\n")
    return _clean(summary)


def _clean(v: Any) -> Any:
    from regfb_codegen.run.results import jsonable

    return jsonable(v)
