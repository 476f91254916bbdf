"""The lean path of many runs: one sampled closed loop reduced to its metrics (stage 4, **run**).

:func:`lean_run` runs the sampled loop of :func:`regfb_codegen.run.simulation.simulate` (the same
loop: in C with the ``c`` backend and no sensor model, else the Python loop) from a given start,
with the plant's parameters and the noise seed given per run, and returns only the figures of
merit: no CSV, NPZ or figure, and the diagnostics evaluated on a decimated grid (every
``decimate``-th sample and the last one): the maxima over the last trajectory period of
:func:`~regfb_codegen.run.results.compute_metrics` are then taken on that grid (``decimate = 1``
gives those of ``regfb simulate``; at 1 kHz and ``decimate = 10`` the 5.1 spec's differ by less
than 1e-3 relative, the error changing over seconds), the times of entry and exit are known to
``decimate / rate_hz``. The stop of a loop (a non-finite sample) is found on every sample.

Besides :func:`~regfb_codegen.run.results.compute_metrics` (computed on that grid) the metrics
hold what a classification of the run needs: ``error_series`` (``|x - x_d|`` on the grid, with
``error_t``), ``q_end``, ``qd_end``, ``q_tail`` and ``t_tail`` (the last :data:`TAIL` samples),
``det_B_end`` (min of det_B over the last :data:`TAIL`
samples), ``weight_band_end`` (some weight strictly between 0 and 1 there: the arm in a weight
band of Eqs. 47, A.2-A.3), ``q_min``/``q_max`` over every sample (the joint ranges),
``torque_saturated_samples`` with ``robot.torque_limits``, ``success``, ``diverged``,
``message`` and ``wall_time_s`` (the loop and the metrics).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from regfb_codegen.run.actuators import saturated_samples
from regfb_codegen.run.diagnostics import sampled_diagnostics
from regfb_codegen.run.results import run_metrics

__all__ = ["lean_run", "lean_indices", "TAIL"]


#: Samples before the end of a run at which the diagnostics are evaluated at every sample (the
#: approach of a stop: ``det_B_end``, ``weight_band_end``).
TAIL = 50


def lean_indices(t: np.ndarray, decimate: int) -> np.ndarray:
    """The samples at which the lean path evaluates the diagnostics.

    Parameters
    ----------
    t : numpy.ndarray
        The sample times of the run.
    decimate : int
        Keep every ``decimate``-th sample (1: every sample).

    Returns
    -------
    numpy.ndarray
        Sorted unique indices into ``t``, the first sample, every one of the last
        :data:`TAIL` samples and the last included.
    """
    N = int(t.size)
    if N == 0:
        return np.zeros(0, dtype=int)
    step = max(1, int(decimate))
    return np.unique(np.concatenate([np.arange(0, N, step), np.arange(max(0, N - TAIL), N)]))


def lean_run(model: Any, backend: Any, q0: Any, *, duration: float, pi: Any = None,
             qd0: Any = None, noise_seed: int | None = None, decimate: int = 10,
             substeps: int = 4) -> dict[str, Any]:
    """One sampled closed-loop run reduced to its metrics.

    Parameters
    ----------
    model : Model
        The built model (its ``spec.simulation`` gives the rate and ``qd0``).
    backend : object
        A loaded backend (:func:`regfb_codegen.run.backends.load_backend`; the ``c`` one runs the
        loop in C). Load it once and reuse it for every run.
    q0 : array_like
        Initial joint angles [rad].
    duration : float
        Simulated time [s].
    pi : array_like, optional
        The true plant's parameters (``model.pi_names``); default ``model.pi_true``.
    qd0 : array_like, optional
        Initial joint velocities; default ``simulation.qd0``.
    noise_seed : int, optional
        Reseeds the noise of the sensor models (``simulation.sensors``: x and r generators, the
        second one with ``noise_seed + 1``) and of the joint encoders (``simulation.sensing``);
        default the spec's seeds, so that the run is that of ``regfb simulate``.
    decimate : int, optional
        Diagnostics on every ``decimate``-th sample (see the module docstring).
    substeps : int, optional
        RK4 steps of the plant per control period.

    Returns
    -------
    dict
        See the module docstring.
    """
    from regfb_codegen.run.simulation import _initial_state, _run_sampled, _sensor_for

    wall0 = time.perf_counter()
    sim = model.spec.simulation
    rate = float(sim.rate_hz)
    q0a, qd0a, th0 = _initial_state(model, q0)
    if qd0 is not None:
        qd0a = np.asarray(qd0, dtype=float).reshape(-1)
    tgrid = np.arange(int(round(float(duration) * rate)) + 1) / rate
    sensor = _sensor_for(model, "sampled")
    if sensor is not None and noise_seed is not None:
        sensor.rng_x = np.random.default_rng(int(noise_seed))
        sensor.rng_r = np.random.default_rng(int(noise_seed) + 1)
    kind = str(getattr(backend, "kind", ""))
    with np.errstate(all="ignore"):
        tt, q, qd, th, tau, thd, _steps, ok, msg, meas = _run_sampled(
            model, backend, kind, tgrid, q0a, qd0a, th0, 1.0 / rate, substeps, sensor,
            pi=pi, noise_seed=noise_seed)
    period = float(model.spec.features[0].trajectory.period)
    idx = lean_indices(tt, decimate)
    sub_meas = None if meas is None else {k: v[idx] for k, v in meas.items()}
    with np.errstate(all="ignore"):
        diag = sampled_diagnostics(model, tt[idx], q[idx], qd[idx], th[idx], sub_meas, sensor)
    series = {"q": q[idx], "qd": qd[idx], "theta_hat": th[idx], "tau": tau[idx],
              "theta_hat_dot": thd[idx]}
    metrics, outcome = run_metrics(tt[idx], series, diag, ok, msg, period=period)
    if not ok or not np.all(np.isfinite(q)):  # a non-finite sample between grid points
        outcome["diverged"] = outcome["diverged"] or "non-finite" in msg
    metrics.update(outcome)
    if tt.size:
        with np.errstate(all="ignore"):
            err = np.linalg.norm(np.atleast_2d(diag["x"]).reshape(idx.size, -1)
                                 - np.atleast_2d(diag["x_d"]).reshape(idx.size, -1), axis=1)
        metrics.update(q_tail=q[-TAIL:].copy(), t_tail=tt[-TAIL:].copy())
        metrics.update(error_t=tt[idx], error_series=err, q_end=q[-1].copy(),
                       qd_end=qd[-1].copy(), q_min=np.min(q, axis=0), q_max=np.max(q, axis=0))
        tail = idx >= tt.size - TAIL
        if "det_B" in diag:
            metrics["det_B_end"] = float(np.min(np.asarray(diag["det_B"])[tail]))
        if "w" in diag:
            w = np.asarray(diag["w"], dtype=float).reshape(idx.size, -1)[tail]
            metrics["weight_band_end"] = bool(np.any((w > 0) & (w < 1)))
    metrics.update(saturated_samples(model, tau))
    metrics["duration"] = float(tt[-1]) if tt.size else 0.0
    metrics["duration_requested"] = float(duration)
    metrics["wall_time_s"] = time.perf_counter() - wall0
    return metrics
