"""``regfb tune``: search the gains of a spec for the smallest worst tracking error (stage **tools**).

The robustness set (:func:`robustness_set`) crosses the starts (the spec's ``simulation.q0`` and
``starts`` more from the atlas's Sobol sampler, :func:`regfb_codegen.tools.atlas.starts.plan_runs`)
with the true plants: the spec's own and the model's links with their masses and inertias times
``1 - mass`` and ``1 + mass`` (:class:`regfb_codegen.run.perturb.Perturbation` ``link_scale``,
the rows ``links -30 %`` / ``links +30 %`` of ``regfb robustness``). Sensor and encoder noise,
when the spec declares them, run with the spec's seeds, friction with the spec's plant.

The runs are on the spec's own engine (``engine = "spec"``): a spec with ``simulation.engine:
mujoco`` runs every trial on MuJoCo (:mod:`.evaluate`: the spec's friction, armature, torque
limits, encoders and delay, screened on the lean C loop), one on regfb's plant on the lean
sampled loop (in C, or the Python loop with the spec's encoders and sensors); ``engine =
"regfb"`` forces the lean loop. With ``verify_duration`` the trials run a shorter horizon
(``duration``) and the ``verify`` best lint-clean trials are run again, with the spec's gains,
over the whole robustness set at ``verify_duration`` without a screen (on the Dask workers, in
parallel): the tuned gains are the verified best, kept only if they beat the spec's there.

:func:`run_tune` lints the spec once (the conditions that depend on the regions only), runs the
study (:mod:`.study`), takes the best trial that passes the whole lint (every violation waived by
the spec, as ``regfb lint`` exits 0), runs the spec's and the tuned gains again with their error
series, and writes the tuned spec (:func:`.yamledit.write_tuned`) and the report
(:mod:`.report`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import SpecError
from regfb_codegen.tools.tune.evaluate import TrialTask, accepted
from regfb_codegen.tools.tune.study import _client, _evaluate_batch
from regfb_codegen.tools.tune.yamledit import read_tree, tunables, write_tuned

__all__ = ["TuneSettings", "robustness_set", "run_tune"]


@dataclass(frozen=True)
class TuneSettings:
    """The options of ``regfb tune`` (its command-line flags)."""

    trials: int = 60
    seed: int = 0
    starts: int = 0
    mass: float = 0.3
    span: float = 30.0
    duration: float | None = None
    decimate: int = 10
    lint_samples: int = 200
    lint_starts: int = 40
    final_lint_samples: int = 1000
    gains: tuple[str, ...] = ()
    engine: str = "spec"
    screen: float = 30.0
    verify_duration: float | None = None
    verify: int = 3
    timeout: float | None = None

    def select(self, tun: list[Any]) -> list[Any]:
        """The tunables searched: those whose last key is in ``gains`` (all when empty)."""
        if not self.gains:
            return tun
        return [t for t in tun if t.name.rsplit(".", 1)[-1] in self.gains]

    def plan(self, spec_digest: str, names: list[str]) -> dict[str, Any]:
        """What a resumed search must share with the first one."""
        return {"seed": self.seed, "starts": self.starts, "mass": self.mass, "span": self.span,
                "duration": self.duration, "decimate": self.decimate,
                "lint_samples": self.lint_samples, "lint_starts": self.lint_starts,
                "spec_sha256": spec_digest, "tunables": names, "engine": self.engine,
                "screen": self.screen}


def _link_params(spec: Any) -> np.ndarray:
    from regfb_codegen.symbolic.robot import dh_standard_parameters, standard_parameters

    std = standard_parameters if spec.robot.kind == "planar" else dh_standard_parameters
    return np.asarray(std(spec.simulation.plant), dtype=float)


def robustness_set(model: Any, settings: TuneSettings) -> tuple[np.ndarray, np.ndarray,
                                                                 tuple[str, ...]]:
    """Starts, plants and labels of the runs of every trial (module docstring)."""
    from regfb_codegen.run.perturb import Perturbation, apply_perturbation
    from regfb_codegen.tools.atlas.starts import plan_runs

    spec = model.spec
    q0s = [np.asarray(spec.simulation.q0, dtype=float)]
    names = ["q0"]
    if settings.starts > 0:
        plan = plan_runs(model, settings.starts, seed=settings.seed)
        q0s.extend(plan.q0)
        names.extend(f"start {i + 1}" for i in range(plan.q0.shape[0]))
    pi0 = np.asarray(model.pi_true, dtype=float)
    own = _link_params(spec)
    plants = [("plant", pi0)]
    if settings.mass > 0:
        for s in (1.0 - settings.mass, 1.0 + settings.mass):
            p = apply_perturbation(spec, Perturbation("m", "m", link_scale=s))
            pi = pi0.copy()
            pi[:own.size] = _link_params(p)
            plants.append((f"links x{s:g}", pi))
    Q, P, L = [], [], []
    for q, qn in zip(q0s, names, strict=True):
        for pn, pi in plants:
            Q.append(q)
            P.append(pi)
            L.append(f"{qn}, {pn}")
    return np.array(Q), np.array(P), tuple(L)


def _scales(runs: int, settings: TuneSettings) -> tuple[float | None, ...]:
    """The link scale of each of the ``runs`` runs of :func:`robustness_set` (``None``: the
    spec's plant), in its order: the plants of each start."""
    per: list[float | None] = [None]
    if settings.mass > 0:
        per += [1.0 - settings.mass, 1.0 + settings.mass]
    return tuple(per * (runs // len(per)))


def _engine(model: Any, settings: TuneSettings) -> str:
    """``mujoco`` when the runs are on MuJoCo (module docstring), else ``regfb``."""
    if settings.engine == "regfb":
        return "regfb"
    return "mujoco" if str(getattr(model.spec.simulation, "engine", "regfb")) == "mujoco" \
        else "regfb"


def _bound(model: Any) -> float:
    """``simulation.checks.tracking_error_max_last_period``, else 1e-3 (in x's unit)."""
    b = dict(model.spec.simulation.checks).get("tracking_error_max_last_period")
    return float(b) if b is not None and b > 0 else 1e-3


def _jump_max(model: Any) -> float:
    """``simulation.checks.torque_max_jump`` [N m], else 0 (none)."""
    b = dict(model.spec.simulation.checks).get("torque_max_jump")
    return float(b) if b is not None and b > 0 else 0.0


def _full_lint(path: Path, text: str, samples: int) -> list[str]:
    """Unwaived violations of the whole lint of a spec text."""
    from regfb_codegen.checks.lint import lint
    from regfb_codegen.model.build import build
    from regfb_codegen.tools.tune.evaluate import _load

    task = TrialTask(-1, str(path), text, np.zeros((0, 1)), np.zeros((0, 1)), (), 0.0, 1.0)
    with np.errstate(all="ignore"):
        rep = lint(build(_load(task)), samples=samples)
    return [f"{f.condition}: {f.where}" for f in rep.findings
            if f.severity == "violation" and f.waived is None]


def run_tune(spec_path: str | Path, output: str | Path, folder: str | Path,
             settings: TuneSettings, *, workers: int = 2, scheduler: str | None = None,
             resume: bool = False, show_progress: bool = False) -> dict[str, Any]:
    """Tune the gains of a spec.

    Parameters
    ----------
    spec_path : str or pathlib.Path
        The spec.
    output : str or pathlib.Path
        Where the tuned spec is written.
    folder : str or pathlib.Path
        The search's folder (journal, trial log, report, figures).
    settings : TuneSettings
        The options.
    workers : int
        Worker processes of the embedded Dask cluster (0: this process).
    scheduler : str, optional
        Address of a Dask scheduler to use instead.
    resume : bool
        Continue the search in ``folder``.
    show_progress : bool
        Draw the progress bar.

    Returns
    -------
    dict
        The report's content (:func:`regfb_codegen.tools.tune.report.write_report`).
    """
    import hashlib

    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build
    from regfb_codegen.tools.tune.report import write_report
    from regfb_codegen.tools.tune.study import run_study

    spec_path = Path(spec_path).resolve()
    folder = Path(folder)
    model = build(load_spec(spec_path))  # the spec's own errors first, as regfb generate
    text, tree = read_tree(spec_path)
    tun = settings.select(tunables(tree))
    if not tun:
        raise SpecError(f"{spec_path}: no numeric gain to tune (controller, adaptation, regions"
                        + (f"; --gains {','.join(settings.gains)}" if settings.gains else "") + ")")
    duration = float(settings.duration or model.spec.simulation.duration)
    final = float(settings.verify_duration or duration)
    q0, pi, labels = robustness_set(model, settings)
    bound = _bound(model)
    jump_max = _jump_max(model)
    engine = _engine(model, settings)
    scales = _scales(q0.shape[0], settings)

    def make_task(number: int, values: dict[str, float], series: bool = False,
                  horizon: float | None = None) -> TrialTask:
        return TrialTask(number, str(spec_path), write_tuned(text, tree, values), q0, pi, labels,
                         duration if horizon is None else horizon, bound, settings.decimate,
                         settings.lint_samples, settings.lint_starts, series, engine=engine,
                         scales=scales, screen=settings.screen, jump_max=jump_max)

    digest = hashlib.sha256(text.encode()).hexdigest()
    plan = settings.plan(digest, [t.name for t in tun])
    client, cluster = (None, None) if workers == 0 and scheduler is None else \
        _client(workers, scheduler)
    try:
        study, results = run_study(folder, tun, make_task, trials=settings.trials,
                                   seed=settings.seed, span=settings.span, workers=workers,
                                   scheduler=scheduler, resume=resume, plan=plan,
                                   show_progress=show_progress, client=client,
                                   timeout=settings.timeout)
        base_values = {t.name: t.value for t in tun}
        cands, lints = _candidates(spec_path, text, tree, results, bound, base_values,
                                   settings, jump_max)
        lint_before = (_full_lint(spec_path, text, settings.final_lint_samples)
                       if settings.final_lint_samples > 0 else [])
        tasks = [make_task(-1, base_values, True, final)] + [
            make_task(-2 - k, r["params"], True, final) for k, r in enumerate(cands)]
        finals = list(_evaluate_batch(client, tasks))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    before, chosen, after = finals[0], None, finals[0]
    lint_after: list[str] = []
    ok = [j for j in range(len(cands)) if accepted(finals[1 + j])]  # none at a limit
    if ok:
        k = min(ok, key=lambda j: (float(finals[1 + j]["value"]), j))
        if settings.verify_duration is None or float(finals[1 + k]["value"]) < float(
                before["value"]):
            chosen, after = cands[k], finals[1 + k]
            after["trial"] = int(cands[k]["number"])
            lint_after = lints[k]
    values = chosen["params"] if chosen is not None else base_values
    tuned_text = write_tuned(text, tree, values, note="tuned by regfb tune")
    Path(output).write_text(tuned_text)
    return write_report(folder, spec_path=spec_path, output=Path(output), tun=tun,
                        values=values, results=results, before=before, after=after,
                        lint_before=lint_before, lint_after=lint_after if chosen else lint_before,
                        tuned=chosen is not None, bound=bound, settings=settings,
                        duration=final, study_best=float(study.best_value)
                        if math.isfinite(float(study.best_value)) else None,
                        engine=engine, search_duration=duration,
                        verified=[{"trial": int(r["number"]), "search_value": float(r["value"]),
                                   "value": float(f["value"]),
                                   "worst_error": float(f["worst_error"])}
                                  for r, f in zip(cands, finals[1:], strict=True)])


def _candidates(spec_path: Path, text: str, tree: Any, results: dict[int, dict[str, Any]],
                bound: float, base_values: dict[str, float],
                settings: TuneSettings,
                jump_max: float = 0.0) -> tuple[list[dict[str, Any]], list[list[str]]]:
    """The best accepted trials (:func:`.evaluate.accepted`: every run made, none with a sample
    at a torque limit) that pass the whole lint (at most one, or ``settings.verify`` with a
    verification horizon; the spec's own gains excluded), of the five best, and their lint."""
    from regfb_codegen.tools.tune.evaluate import rescore

    ranked = sorted((r for r in results.values() if accepted(r)),
                    key=lambda r: (rescore(r, bound, jump_max), r["number"]))
    want = max(1, settings.verify) if settings.verify_duration is not None else 1
    cands: list[dict[str, Any]] = []
    lints: list[list[str]] = []
    for r in ranked[:5 + want - 1]:
        if all(math.isclose(r["params"][k], v, rel_tol=1e-12) for k, v in base_values.items()):
            if settings.verify_duration is None:
                break  # the spec's own gains are the best: nothing to tune
            continue
        lint = (_full_lint(spec_path, write_tuned(text, tree, r["params"]),
                           settings.final_lint_samples)
                if settings.final_lint_samples > 0 else [])
        if not lint:
            cands.append(r)
            lints.append(lint)
            if len(cands) >= want:
                break
    return cands, lints
