"""One trial of ``regfb tune``: a spec text with candidate gains, scored over the robustness set.

A worker (a Dask worker process, or the calling process) writes the trial's spec next to the
original (so that relative paths in it, a URDF file, still resolve; the file is removed once
read), loads and builds it, runs the lint's checks that depend on the gains on the model (the
equilibrium and plateau search of :mod:`regfb_codegen.checks.lint.conditions.equilibria`: the
other conditions depend on the regions only, and are checked once on the spec and on the tuned
result; a violation the spec does not waive makes the trial infeasible: the theorem of Li and
Cheah, Automatica 2013, Sec. 4, does not cover it), compiles the controller (the gains of the region potentials, Eqs. 28-40, are
constants of the generated C, so each trial is a new controller; the compiled library is cached
by its sources) and runs every run of the robustness set on the lean sampled loop in C
(:func:`regfb_codegen.run.lean.lean_run`).

The score (smaller is better) is ``log10(e / bound)``, ``e`` the worst over the runs of the
largest tracking error over the last trajectory period (a run that stops, diverges or leaves a
finite error undefined counts as :data:`FAILED_RATIO` times the bound), plus two graded
penalties. When a run reaches a torque limit (``robot.torque_limits``): :data:`SATURATED` plus
:data:`SATURATION` times the largest fraction of samples at the limit, at most
:data:`SATURATION_CAP` (a trial 0.9 times the bound at the limit for 0.25 % of its samples, the
start's transient, scores about 0.5, above one that stalls 440 times the bound off the path,
2.64, so that the sampler searches near it; a run at the limit is still outside the proof, and
:func:`regfb_codegen.tools.tune.tune.run_tune` never accepts a result with a sample at a
limit: :func:`accepted`). When the spec bounds ``simulation.checks.torque_max_jump``:
:data:`JUMP` times ``log10(jump / limit)`` for the largest change of the torque between samples
above it, at most :data:`JUMP_CAP` (measured at the control rate: on MuJoCo, or the lean loop
with ``decimate = 1``; the lean loop's coarser grid does not measure it). A trial whose
lint finds an unwaived violation scores :data:`INFEASIBLE` plus a tenth per violation; a spec
the loader refuses, :data:`INVALID`. A trial with a violation is neither compiled nor run; the runs stop at the first failed one (its score is then
known to be at least that of a failure), which prunes hopeless trials at the cost of one run.

On MuJoCo (``engine = "mujoco"``, a spec whose ``simulation.engine`` is ``mujoco``) every run
of the robustness set is :func:`regfb_codegen.run.mujoco_engine.simulate_mujoco` of the spec's
own plant (its friction, armature, torque limits, encoders and delay), the links of a
perturbed plant scaled as :class:`regfb_codegen.run.perturb.Perturbation` ``link_scale`` does,
the same generated C controller. A MuJoCo run costs about 50 times the lean C loop, so a
*screen* (``screen > 0``) runs the spec's plant first on the lean C loop (the same plant
function with its friction and torque limits, the joints read without encoders): a trial whose
screen error is above ``screen`` times the bound (or fails) is scored on that run alone, and
the MuJoCo runs stop at the first whose error is above it too (the worst is then at least that
error). A screened trial's score is that of regfb's plant: it ranks the hopeless trials among
themselves, not against the ones MuJoCo measured (those are all below the screen's error).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TrialTask", "evaluate", "rescore", "accepted", "FAILED_RATIO", "SATURATED",
           "SATURATION", "SATURATION_CAP", "JUMP", "JUMP_CAP", "INFEASIBLE", "INVALID"]

#: A failed run counts as this many times the bound (score 3).
FAILED_RATIO = 1.0e3
#: Score added when a run reaches a torque limit (graded: plus :data:`SATURATION` times the
#: fraction of samples at the limit; the result is never one at a limit, :func:`accepted`).
SATURATED = 0.3
#: Weight of the saturated fraction of samples in the score (1 % of the samples: +1).
SATURATION = 100.0
#: Largest saturation penalty (that of a failed run).
SATURATION_CAP = 3.0
#: Weight of ``log10(torque_max_jump / limit)`` above the spec's ``torque_max_jump``.
JUMP = 0.5
#: Largest torque-jump penalty.
JUMP_CAP = 1.5
#: Score of a trial with an unwaived lint violation (plus 0.1 per violation).
INFEASIBLE = 4.0
#: Score of a trial the loader refuses.
INVALID = 6.0


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs for one trial.

    Attributes
    ----------
    number : int
        The Optuna trial's number.
    spec_path : str
        The original spec (its folder receives the trial's file for a moment).
    text : str
        The trial's spec text.
    q0, pi : numpy.ndarray
        Starts and true-plant parameters of the robustness set, one row per run.
    labels : tuple of str
        A label per run (``q0 spec, mass x0.7``).
    duration : float
        The horizon [s].
    bound : float
        The tracking bound (``simulation.checks.tracking_error_max_last_period``).
    decimate : int
        Diagnostics grid of the lean loop.
    lint_samples, lint_starts : int
        Joint samples and equilibrium-search starts of the trial's lint (0 samples: none).
    series : bool
        Return each run's error series (the report's figures).
    engine : {"regfb", "mujoco"}
        The plant of the runs (module docstring).
    scales : tuple of float or None
        With ``engine = "mujoco"``: per run, the link scale of the perturbed plant (``None``:
        the spec's plant); the rows of ``pi`` are the same plants for regfb's loop.
    screen : float
        With ``engine = "mujoco"``: the screen's ratio to the bound (0: no screen).
    jump_max : float
        The spec's ``simulation.checks.torque_max_jump`` [N m] (0: none), a graded penalty.
    """

    number: int
    spec_path: str
    text: str
    q0: np.ndarray
    pi: np.ndarray
    labels: tuple[str, ...]
    duration: float
    bound: float
    decimate: int = 10
    lint_samples: int = 200
    lint_starts: int = 40
    series: bool = False
    extra: dict[str, Any] = field(default_factory=dict)
    engine: str = "regfb"
    scales: tuple[float | None, ...] = ()
    screen: float = 0.0
    jump_max: float = 0.0


def _load(task: TrialTask) -> Any:
    from regfb_codegen.load import load_spec

    src = Path(task.spec_path)
    tmp = src.with_name(f".{src.stem}.tune-{os.getpid()}-{task.number}.yaml")
    tmp.write_text(task.text)
    try:
        return load_spec(tmp)
    finally:
        tmp.unlink(missing_ok=True)


def _num(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return float("nan")
    return f


def _lean_model(model: Any) -> Any:
    """The model whose joints are read without encoders (the lean loop then runs in C)."""
    from dataclasses import replace

    sim = model.spec.simulation
    return replace(model, spec=replace(model.spec, simulation=replace(sim, sensing=None)))


def _mujoco_metrics(model: Any, backend: Any, task: TrialTask, i: int) -> dict[str, Any]:
    """One run of the robustness set on MuJoCo, as the metrics of a lean run."""
    from regfb_codegen.model.build import build
    from regfb_codegen.run.mujoco_engine import simulate_mujoco
    from regfb_codegen.run.perturb import Perturbation, apply_perturbation

    scale = task.scales[i] if i < len(task.scales) else None
    plant = model if scale is None else build(apply_perturbation(
        model.spec, Perturbation("links", "links", link_scale=float(scale))))
    wall0 = time.perf_counter()
    with np.errstate(all="ignore"):
        res = simulate_mujoco(plant, duration=task.duration, q0=task.q0[i], backend=backend,
                              record_friction=False)
        m = dict(res.metrics)
        N = res.t.size
        if N:
            x = np.asarray(res.diagnostics["x"], dtype=float).reshape(N, -1)
            xd = np.asarray(res.diagnostics["x_d"], dtype=float).reshape(N, -1)
            m.update(error_t=res.t, error_series=np.linalg.norm(x - xd, axis=1),
                     q_end=res.q[-1].copy(), q_min=np.min(res.q, axis=0),
                     q_max=np.max(res.q, axis=0))
    m["wall_time_s"] = time.perf_counter() - wall0
    return m


def _run_one(model: Any, backend: Any, task: TrialTask, i: int,
             lean: bool = False) -> dict[str, Any]:
    from regfb_codegen.run.lean import lean_run
    from regfb_codegen.tools.atlas.classify import classify

    if task.engine == "mujoco" and not lean:
        m = _mujoco_metrics(model, backend, task, i)
    else:
        m = lean_run(_lean_model(model) if lean else model, backend, task.q0[i],
                     duration=task.duration, pi=task.pi[i], decimate=task.decimate)
    c = classify(model, m, task.bound)
    err = _num(m.get("tracking_error_max_last_period"))
    ok = bool(m.get("success", False)) and not m.get("diverged") and math.isfinite(err)
    samples = max(1, int(round(task.duration * float(model.spec.simulation.rate_hz))))
    row = {"label": task.labels[i], "error": err if ok else float("nan"), "failed": not ok,
           "outcome": c["outcome"], "t_converge": _num(c["t_converge"]),
           "torque_max": _num(m.get("torque_max")),
           "torque_max_jump": (_num(m.get("torque_max_jump"))
                               if (task.engine == "mujoco" and not lean) or task.decimate == 1
                               else float("nan")),
           "saturated_fraction": int(m.get("torque_saturated_samples", 0) or 0) / samples,
           "wall_s": float(m["wall_time_s"])}
    if task.series and "error_series" in m:
        step = max(1, int(np.asarray(m["error_t"]).size // 1500))
        row["t"] = np.asarray(m["error_t"])[::step].tolist()
        row["e"] = np.asarray(m["error_series"])[::step].tolist()
    return row


def evaluate(task: TrialTask) -> dict[str, Any]:
    """Score one trial (module docstring).

    Returns
    -------
    dict
        ``number``, ``value`` (the score), ``status`` (``ok``, ``failed``, ``lint``,
        ``invalid``), ``worst_error``, ``torque_max``, ``t_converge`` (the latest over the
        runs), ``saturated_fraction``, ``runs`` (one dict per run made), ``violations`` (the
        unwaived lint findings, ``condition: where``), ``message`` and the times ``load_s``,
        ``lint_s``, ``compile_s``, ``runs_s``.
    """
    from regfb_codegen.errors import RegfbError

    out: dict[str, Any] = {"number": task.number, "runs": [], "violations": [], "message": "",
                           "load_s": 0.0, "lint_s": 0.0, "compile_s": 0.0, "runs_s": 0.0}
    t0 = time.perf_counter()
    try:
        from regfb_codegen.model.build import build

        model = build(_load(task))
    except RegfbError as e:
        out.update(value=INVALID, status="invalid", message=str(e).splitlines()[0],
                   worst_error=float("nan"), torque_max=float("nan"),
                   t_converge=float("nan"), saturated_fraction=float("nan"))
        return out
    t1 = time.perf_counter()
    out["load_s"] = t1 - t0
    if task.lint_samples > 0:
        from regfb_codegen.checks.lint.conditions import equilibria
        from regfb_codegen.checks.lint.runner import run_checks
        from regfb_codegen.checks.lint.settings import LintSettings

        settings = LintSettings(samples=task.lint_samples, equilibrium_starts=task.lint_starts)
        with np.errstate(all="ignore"):
            rep = run_checks(model, settings, checks=(equilibria.CHECK,))
        out["violations"] = [f"{f.condition}: {f.where}" for f in rep.findings
                             if f.severity == "violation" and f.waived is None]
    t2 = time.perf_counter()
    out["lint_s"] = t2 - t1
    if out["violations"] and not task.series:  # infeasible: no need to compile and run
        return _score(out, task)
    from regfb_codegen.run.backends import load_backend

    backend = load_backend(model, "c")
    t3 = time.perf_counter()
    out["compile_s"] = t3 - t2
    screened = task.engine == "mujoco" and task.screen > 0 and not task.series
    limit = task.screen * task.bound if screened else math.inf
    if screened:
        row = _run_one(model, backend, task, 0, lean=True)
        row["label"] += " (screen: regfb's plant, C loop)"
        if row["failed"] or not row["error"] <= limit:
            out["runs"].append(row)
            out["screened"] = True
            out["runs_s"] = time.perf_counter() - t3
            return _score(out, task)
        out["screen_error"] = row["error"]
    for i in range(task.q0.shape[0]):
        row = _run_one(model, backend, task, i)
        out["runs"].append(row)
        if (row["failed"] or not row["error"] <= limit) and not task.series:
            break
    out["runs_s"] = time.perf_counter() - t3
    return _score(out, task)


def rescore(result: dict[str, Any], bound: float, jump_max: float = 0.0) -> float:
    """The score of a logged trial result under the present rules (a study continued after a
    change of the rules is ranked consistently)."""
    if result.get("status") == "invalid":
        return INVALID
    task = TrialTask(-1, "", "", np.zeros((0, 1)), np.zeros((0, 1)), (), 0.0, bound,
                     jump_max=jump_max)
    out = {"runs": list(result.get("runs", [])), "violations": list(result.get("violations", []))}
    return float(_score(out, task)["value"])


def accepted(result: dict[str, Any]) -> bool:
    """Whether a trial result may be the tuned one: its runs all made on the spec's engine
    (status ``ok``, not stopped by the screen) and none with a sample at a torque limit (the
    proof assumes unbounded torque; docs/spec.md ``robot.torque_limits``)."""
    runs = list(result.get("runs", []))
    return result.get("status") == "ok" and not result.get("screened") and bool(runs) and all(
        float(r.get("saturated_fraction", 0.0)) == 0.0 for r in runs)


def _jump_penalty(runs: list[dict[str, Any]], limit: float) -> float:
    jumps = [float(r.get("torque_max_jump", float("nan"))) for r in runs]
    worst = max((j for j in jumps if math.isfinite(j)), default=0.0)
    if limit <= 0 or worst <= limit:
        return 0.0
    return min(JUMP_CAP, JUMP * math.log10(worst / limit))


def _score(out: dict[str, Any], task: TrialTask) -> dict[str, Any]:
    runs = out["runs"]
    errs = [FAILED_RATIO * task.bound if r["failed"] else r["error"] for r in runs]
    worst = max(errs) if errs else float("nan")
    sat = max((r["saturated_fraction"] for r in runs), default=0.0)
    value = math.log10(max(worst, 1e-12) / task.bound)
    if sat > 0:  # a run at a torque limit is outside the proof (docs/spec.md robot.torque_limits)
        value += min(SATURATION_CAP, SATURATED + SATURATION * sat)
    value += _jump_penalty(runs, task.jump_max)
    failed = any(r["failed"] for r in runs)
    status = "failed" if failed else "ok"
    if out["violations"]:
        run_part = max(0.0, min(value, 3.0)) if runs else 0.0
        value = INFEASIBLE + 0.1 * len(out["violations"]) + run_part / 10
        status = "lint"
    finite_t = [r["t_converge"] for r in runs]
    out.update(value=float(value), status=status, worst_error=float(worst),
               torque_max=max((r["torque_max"] for r in runs), default=float("nan")),
               t_converge=(float("nan") if failed or any(not math.isfinite(t) for t in finite_t)
                           else max(finite_t, default=float("nan"))),
               saturated_fraction=float(sat))
    return out
