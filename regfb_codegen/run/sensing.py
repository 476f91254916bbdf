"""Joint sensing of the sampled loop: what the controller reads instead of the true ``(q, qd)``.

``simulation.sensing`` (docs/spec.md) models the joint encoders of a real robot. At each sample
``k`` (period ``T``), in this order:

1. white noise: ``q_n = q_k + w_k``, ``w_k ~ N(0, noise_std^2)`` per joint (a generator seeded
   with ``seed``; off by default);
2. quantisation by the encoder: ``q_m = Delta round(q_n / Delta)``, ``Delta = 2 pi /
   encoder_counts`` [rad] per joint, so ``|q_m - q_n| <= Delta / 2`` (half a count);
3. the velocity: with an encoder, noise or a filter, the backward difference
   ``(q_m,k - q_m,k-1) / T`` through the first-order low-pass of cut-off ``f_c =
   velocity_filter_hz``, ``v_k = v_k-1 + a (diff_k - v_k-1)``, ``a = 1 - exp(-2 pi f_c T)`` (the
   exact discretisation of ``tau_f dv/dt = diff - v``, ``tau_f = 1 / (2 pi f_c)``, for a
   difference held over the period; ``a = 1``, the raw difference, without a filter); the
   estimate starts at the spec's ``qd0`` (``v_0 = qd0``, as firmware initialises its filter from
   the known start); without any of the three the true ``qd_k``;
4. the delay: the controller at sample ``k`` reads the pair of sample ``k - delay_samples``
   (that of sample 0 while ``k < delay_samples``); its clock ``t_k`` and its own ``theta_hat``
   are not delayed.

The continuous mode has no samples and applies none of this. The diagnostics stay those of the
true state; the readings are added as ``q_meas`` and ``qd_meas``.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from regfb_codegen.spec.types import JointSensing

__all__ = ["JointEncoders", "joint_encoders"]


class JointEncoders:
    """The joint measurements of one run, sample by sample (:meth:`read` once per sample).

    Parameters
    ----------
    sensing : JointSensing
        The spec's ``simulation.sensing``.
    period : float
        The control period ``T`` [s].
    qd0 : array_like
        The initial velocity, the filter's start ``v_0``.
    """

    def __init__(self, sensing: JointSensing, period: float, qd0: Any) -> None:
        self.sensing = sensing
        self.period = float(period)
        self.resolution = (None if sensing.encoder_counts is None else
                           2.0 * math.pi / np.asarray(sensing.encoder_counts, dtype=float))
        noise = sensing.noise_std
        self.noise = (np.asarray(noise, dtype=float)
                      if noise is not None and any(v > 0 for v in noise) else None)
        self.rng = np.random.default_rng(sensing.seed)
        fc = sensing.velocity_filter_hz
        self.gain = 1.0 if fc is None else 1.0 - math.exp(-2.0 * math.pi * fc * self.period)
        self.differences = (self.resolution is not None or self.noise is not None
                            or fc is not None)
        self.velocity = np.asarray(qd0, dtype=float).copy()
        self.previous: np.ndarray | None = None
        self.queue: deque[tuple[np.ndarray, np.ndarray]] = deque()

    def quantise(self, q: np.ndarray) -> np.ndarray:
        """``Delta round(q / Delta)`` per joint (``q`` itself without an encoder)."""
        if self.resolution is None:
            return q
        return self.resolution * np.round(q / self.resolution)

    def read(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The controller's ``(q, qd)`` at this sample, from the true ``(q_k, qd_k)``.

        Parameters
        ----------
        q, qd : numpy.ndarray
            The true joint angles and velocities at sample ``k``.

        Returns
        -------
        tuple of numpy.ndarray
            The reading of sample ``k - delay_samples`` (steps 1-4 of the module docstring).
        """
        qn = q if self.noise is None else q + self.noise * self.rng.standard_normal(q.size)
        qm = self.quantise(qn)
        if not self.differences:
            vm = qd.copy()
        else:
            if self.previous is not None:
                diff = (qm - self.previous) / self.period
                self.velocity = self.velocity + self.gain * (diff - self.velocity)
            vm = self.velocity.copy()
            self.previous = qm
        self.queue.append((np.array(qm, dtype=float), vm))
        if len(self.queue) > self.sensing.delay_samples + 1:
            self.queue.popleft()
        return self.queue[0]


def joint_encoders(model: Any, period: float) -> JointEncoders | None:
    """The joint sensing of a model's spec, or ``None`` when it is absent or all off.

    Parameters
    ----------
    model : Model
        The built model (``spec.simulation.sensing``, ``spec.simulation.qd0``).
    period : float
        The control period [s].

    Returns
    -------
    JointEncoders or None
        ``None``: the controller reads the true state (the loop is that of a spec without the
        key, bit for bit).
    """
    sim = getattr(model.spec, "simulation", None)
    sensing = getattr(sim, "sensing", None)
    if sim is None or sensing is None or not sensing.active:
        return None
    return JointEncoders(sensing, period, sim.qd0)
