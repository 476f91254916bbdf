"""The search of ``regfb tune``: an Optuna study whose trials run on Dask (stage **tools**).

The study (TPE sampler, multivariate, seeded with ``seed``) is stored in an Optuna journal file
``study.journal`` in the output folder, so that ``resume`` continues it: trials finished are
kept, a trial left running by a killed search is marked failed. Trials are asked in batches of
``batch`` (the worker count by default), evaluated in parallel (:func:`.evaluate.evaluate`) on
an embedded :class:`distributed.LocalCluster` or on the scheduler at ``scheduler``, as the atlas
does (:mod:`regfb_codegen.tools.atlas.engine`), and told in the order asked: the sequence of
suggestions depends only on the seed and the batch size, not on which worker finishes first, so
the same seed and batch give the same study. With ``workers = 0`` the trials run in this process.

Optuna rather than a hand-written search or SciPy's differential evolution: its TPE sampler
models the good and the bad trials separately, which suits a score with infeasible plateaus (a
lint violation, a failed run), on a log scale over eleven gains; its ask-and-tell interface lets
the trials run wherever Dask puts them; its journal storage makes a search resumable without a
database server; ``enqueue_trial`` puts the spec's gains first.

Trial 0 of a new study is the spec's own gains (``study.enqueue_trial``), the "before" of the
report. Each value is searched log-uniformly within a factor ``span`` of the spec's value.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from regfb_codegen.errors import ToolError
from regfb_codegen.tools.resume import open_plan
from regfb_codegen.tools.tune.evaluate import TrialTask, evaluate
from regfb_codegen.tools.tune.yamledit import Tunable

__all__ = ["run_study", "STUDY_NAME"]

#: The study's name in the journal.
STUDY_NAME = "regfb-tune"


def _storage(folder: Path) -> Any:
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    return JournalStorage(JournalFileBackend(str(folder / "study.journal")))


def _check_plan(folder: Path, plan: dict[str, Any], resume: bool) -> None:
    def clear() -> None:
        (folder / "study.journal").unlink(missing_ok=True)
        (folder / "study.journal.lock").unlink(missing_ok=True)

    open_plan(folder, plan, resume, "a search", clear)


def _client(workers: int, scheduler: str | None) -> tuple[Any, Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover - installed with the tune extra
        raise ToolError("regfb tune runs on Dask: pip install 'regfb[tune]'") from e
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=30), None
        except OSError as e:
            raise ToolError(f"--scheduler {scheduler}: cannot connect ({e})") from e
    cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _evaluate_batch(client: Any, tasks: list[TrialTask]) -> Iterator[dict[str, Any]]:
    if client is None:
        yield from (evaluate(t) for t in tasks)
        return
    futures = client.map(evaluate, tasks, pure=False)
    for fut in futures:  # in the order asked (module docstring)
        yield fut.result()
        fut.release()


def run_study(folder: Path, tun: list[Tunable], make_task: Callable[[int, dict[str, float]],
              TrialTask], *, trials: int, seed: int, span: float, workers: int,
              scheduler: str | None, resume: bool, plan: dict[str, Any], show_progress: bool,
              batch: int | None = None, client: Any = None,
              timeout: float | None = None) -> tuple[Any, dict[int, dict[str, Any]]]:
    """Run (or continue) the study until it holds ``trials`` finished trials.

    Parameters
    ----------
    folder : pathlib.Path
        The output folder (``study.journal``, ``plan.json``, ``trials.jsonl``).
    tun : list of Tunable
        The searched values.
    make_task : callable
        ``(number, values) -> TrialTask``.
    trials : int
        Finished trials wanted (the spec's gains included).
    seed : int
        Seed of the sampler.
    span : float
        Each value is searched in ``[v / span, v * span]`` (log scale).
    workers, scheduler
        Where the trials run (module docstring).
    resume : bool
        Continue the study in ``folder``.
    plan : dict
        The settings, compared with ``plan.json`` on resume.
    show_progress : bool
        Draw a progress bar on stderr.
    batch : int, optional
        Trials asked at once (default ``max(1, workers)``).
    client : distributed.Client, optional
        A client to run the trials on, left open (default: one made from ``workers`` and
        ``scheduler`` and closed at the end).
    timeout : float, optional
        No new batch is asked after this many seconds of the search (the study then holds
        fewer than ``trials`` trials; a resumed search has a new budget).

    Returns
    -------
    (optuna.Study, dict)
        The study and every finished trial's result by number (read back from
        ``trials.jsonl``).
    """
    import optuna
    from optuna.trial import TrialState
    from tqdm import tqdm

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    _check_plan(folder, plan, resume)
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                         n_startup_trials=max(5, min(10, trials // 4)))
    study = optuna.create_study(study_name=STUDY_NAME, storage=_storage(folder),
                                sampler=sampler, direction="minimize", load_if_exists=True)
    log = folder / "trials.jsonl"
    results = _read_log(log) if resume else {}
    if not resume:
        log.unlink(missing_ok=True)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        if t.state == TrialState.RUNNING:  # left by a killed search
            study.tell(t.number, state=TrialState.FAIL)
    if not study.trials:
        study.enqueue_trial({t.name: t.value for t in tun})
    done = lambda: sum(1 for t in study.get_trials(deepcopy=False)  # noqa: E731
                       if t.state == TrialState.COMPLETE)
    size = max(1, int(batch or workers or 1))
    own = client is None
    client, cluster = (client, None) if not own or (workers == 0 and scheduler is None) else \
        _client(workers, scheduler)
    bar = tqdm(total=trials, initial=min(done(), trials), unit="trial", file=sys.stderr,
               disable=not show_progress, dynamic_ncols=True)
    start = time.monotonic()
    try:
        while done() < trials and (timeout is None or time.monotonic() - start < timeout):
            asked = [study.ask() for _ in range(min(size, trials - done()))]
            tasks = []
            for tr in asked:
                values = {t.name: tr.suggest_float(t.name, t.value / span, t.value * span,
                                                   log=True) for t in tun}
                tasks.append(make_task(tr.number, values))
            for tr, res in zip(asked, _evaluate_batch(client, tasks), strict=True):
                res["params"] = dict(tr.params)
                for key in ("worst_error", "torque_max", "status"):
                    tr.set_user_attr(key, res[key])
                study.tell(tr, float(res["value"]))
                results[tr.number] = res
                with log.open("a") as fh:
                    fh.write(json.dumps(res, default=float) + "\n")
                best = study.best_value
                bar.set_postfix_str(f"best {best:.3g}", refresh=False)
                bar.update(1)
    finally:
        bar.close()
        if client is not None and own:
            client.close()
        if cluster is not None:
            cluster.close()
    return study, results


def _read_log(path: Path) -> dict[int, dict[str, Any]]:
    out: dict[int, dict[str, Any]] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                out[int(rec["number"])] = rec
    return out
