"""One chunk of atlas runs, as a worker process executes it.

A worker (a Dask worker process, or the calling process for a local run) rebuilds the model from
the spec file and the controller from the generated C (:func:`regfb_codegen.run.backends.
load_backend`, compiled once into the on-disk cache and then only loaded: ctypes handles do not
travel between processes), keeps both for the next chunks of the same spec, runs every run of
the chunk on the lean path (:func:`regfb_codegen.run.lean.lean_run`) and returns one column per
field: plain NumPy arrays and lists, cheap to send back.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.tools.atlas.classify import classify

__all__ = ["Chunk", "run_chunk", "worker_model", "spec_digest", "adopt_model"]

#: Per process: the model and the C backend by spec digest.
_CACHE: dict[str, tuple[Any, Any]] = {}


def spec_digest(path: str | Path) -> str:
    """SHA-256 of the spec file's bytes (the key of the worker's cache and of ``--resume``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class Chunk:
    """The runs of one task.

    Attributes
    ----------
    index : int
        The chunk's number (its file ``chunks/chunk_<index>.parquet``).
    spec : str
        Absolute path of the spec file (the workers must see it).
    digest : str
        :func:`spec_digest` of the spec when the atlas was planned.
    runs : numpy.ndarray
        The runs' numbers (rows of the plan).
    start : numpy.ndarray
        The start each run belongs to.
    q0, pi : numpy.ndarray
        Initial joint angles and plant parameters, one row per run.
    noise_seed : numpy.ndarray
        Noise seed per run (-1: the spec's seeds).
    duration : float
        The horizon [s].
    decimate : int
        Diagnostics grid (:func:`regfb_codegen.run.lean.lean_run`).
    bound : float
        The tracking bound of the classification.
    """

    index: int
    spec: str
    digest: str
    runs: np.ndarray
    start: np.ndarray
    q0: np.ndarray
    pi: np.ndarray
    noise_seed: np.ndarray
    duration: float
    decimate: int
    bound: float


def worker_model(spec: str, digest: str) -> tuple[Any, Any]:
    """The model and the C backend of a spec, built once per process."""
    hit = _CACHE.get(digest)
    if hit is not None:
        return hit
    from regfb_codegen.errors import ToolError
    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build
    from regfb_codegen.run.backends import load_backend

    if spec_digest(spec) != digest:
        raise ToolError(f"{spec}: the spec changed while the atlas ran")
    model = build(load_spec(spec))
    backend = load_backend(model, "c")
    _CACHE.clear()
    _CACHE[digest] = (model, backend)
    return model, backend


def adopt_model(digest: str, model: Any) -> None:
    """Cache an already built model of the spec with this digest in this process (a local
    atlas runs its chunks here); its C backend is loaded once."""
    if digest in _CACHE and _CACHE[digest][0] is model:
        return
    from regfb_codegen.run.backends import load_backend

    _CACHE.clear()
    _CACHE[digest] = (model, load_backend(model, "c"))


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _rho_end(model: Any, q0: Any, m: dict[str, Any]) -> float:
    """The largest ``T rho(dq_r/dq)`` (the lint's ``sampled_loop``) at the start and the last
    finite samples of a run (``q_tail``; continuous joints wrapped), NaN when none is finite."""
    from regfb_codegen.checks.lint.conditions.sampled_loop import rho

    Q = np.vstack([np.asarray(q0, dtype=float)[None, :],
                   np.atleast_2d(np.asarray(m.get("q_tail", np.zeros((0, model.n))), float))])
    t = np.concatenate([[0.0], np.asarray(m.get("t_tail", np.zeros(0)), dtype=float)])
    cont = np.asarray(model.spec.robot.continuous, dtype=bool)
    Q[:, cont] = np.mod(Q[:, cont] + np.pi, 2 * np.pi) - np.pi
    ok = np.all(np.isfinite(Q), axis=1) & np.all(np.abs(Q) < 1e6, axis=1)
    if not np.any(ok):
        return float("nan")
    with np.errstate(all="ignore"):
        r = rho(model, Q[ok], t[ok])
    r = r[np.isfinite(r)]
    return float(np.max(r)) if r.size else float("nan")


def run_chunk(chunk: Chunk) -> dict[str, Any]:
    """Run every run of ``chunk``.

    Returns
    -------
    dict
        Columns (one entry per run): ``run``, ``start``, ``noise_seed``, ``q0`` (rows),
        ``pi`` (rows), ``outcome``, ``reason``, ``t_converge``, ``t_x_enter``, ``t_r_exit``,
        ``error_final``, ``error_max_last_period``, ``progress``, ``det_B_min``, ``torque_max``,
        ``torque_saturated_samples``, ``q_end``, ``x_start``, ``x_end`` (rows), ``message``,
        ``rho_end`` (diverged runs: :func:`_rho_end`),
        ``wall_time_s``; and ``chunk_wall_s`` (the whole task in the worker) and ``setup_s`` (of
        that, the model and the C library: nonzero only for the first chunk of a process).
    """
    from regfb_codegen.run.lean import lean_run

    wall0 = time.perf_counter()
    model, backend = worker_model(chunk.spec, chunk.digest)
    setup = time.perf_counter() - wall0
    cols: dict[str, list[Any]] = {k: [] for k in (
        "outcome", "reason", "t_converge", "t_x_enter", "t_r_exit", "error_final",
        "error_max_last_period", "progress", "det_B_min", "torque_max",
        "torque_saturated_samples", "q_end", "x_start", "x_end", "message", "wall_time_s",
        "det_B_end", "weight_band_end", "rho_end")}
    n = model.n
    diag = model.functions["diagnostics"]
    nx = int(diag.nnz_out(list(diag.name_out()).index("x")))
    for i in range(chunk.runs.size):
        seed = int(chunk.noise_seed[i])
        m = lean_run(model, backend, chunk.q0[i], duration=chunk.duration, pi=chunk.pi[i],
                     noise_seed=None if seed < 0 else seed, decimate=chunk.decimate)
        c = classify(model, m, chunk.bound)
        cols["outcome"].append(c["outcome"])
        cols["reason"].append(c["reason"])
        cols["t_converge"].append(_num(c["t_converge"]))
        cols["progress"].append(c["progress"])
        cols["t_x_enter"].append(_num(m.get("time_x_first_active")))
        cols["t_r_exit"].append(_num(m.get("time_r_region_final_exit")))
        cols["error_final"].append(_num(m.get("tracking_error_final")))
        cols["error_max_last_period"].append(_num(m.get("tracking_error_max_last_period")))
        cols["det_B_min"].append(_num(m.get("det_B_min")))
        cols["det_B_end"].append(_num(m.get("det_B_end")))
        cols["weight_band_end"].append(bool(m.get("weight_band_end", False)))
        cols["rho_end"].append(_rho_end(model, chunk.q0[i], m) if c["outcome"] == "diverged"
                               else float("nan"))
        cols["torque_max"].append(_num(m.get("torque_max")))
        cols["torque_saturated_samples"].append(int(m.get("torque_saturated_samples", 0) or 0))
        cols["q_end"].append(np.asarray(m.get("q_end", np.full(n, np.nan)), dtype=float))
        cols["x_start"].append(m.get("x_start"))
        cols["x_end"].append(m.get("x_end"))
        cols["message"].append(str(m.get("message", "")))
        cols["wall_time_s"].append(float(m["wall_time_s"]))
    for key in ("x_start", "x_end"):
        cols[key] = [np.full(nx, np.nan) if v is None else np.asarray(v, dtype=float)
                     for v in cols[key]]
    out: dict[str, Any] = {"chunk": chunk.index, "run": chunk.runs, "start": chunk.start,
                           "noise_seed": chunk.noise_seed, "q0": chunk.q0, "pi": chunk.pi}
    for k, v in cols.items():
        out[k] = (np.array(v) if k not in ("outcome", "reason", "message") else list(v))
    out["chunk_wall_s"] = time.perf_counter() - wall0
    out["setup_s"] = setup
    return out
