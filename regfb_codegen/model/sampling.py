"""Sample states of a model: random inputs of its generated functions and its singular
configurations. The golden vectors (:mod:`regfb_codegen.emit.vectors`) and the comparison helpers
(:mod:`regfb_codegen.testing`) draw their states from here."""

from __future__ import annotations

import numpy as np

from regfb_codegen.core.reference import reference
from regfb_codegen.model.model import Model

__all__ = ["sample_inputs", "singular_configurations"]


def _period(model: Model) -> float:
    return float(model.spec.features[0].trajectory.period)


def singular_configurations(model: Model, per_config: int = 8, seed: int = 1) -> np.ndarray:
    """Joint configurations where the planar arm's Jacobian is singular: every combination of
    ``q_j in {0, pi}`` for ``j >= 2`` with ``per_config`` random values of ``q_1``."""
    rng = np.random.default_rng(seed)
    n = model.n
    out = []
    for code in range(2 ** (n - 1)):
        for _ in range(per_config):
            q = np.zeros(n)
            q[0] = rng.uniform(-np.pi, np.pi)
            for j in range(1, n):
                q[j] = np.pi if (code >> (j - 1)) & 1 else 0.0
            out.append(q)
    return np.array(out)


def _sample_q(model: Model, count: int, rng: np.random.Generator) -> np.ndarray:
    """Joint samples: half uniform, half concentrated where regions and bands are active."""
    n = model.n
    q = rng.uniform(-np.pi, np.pi, (count, n))
    k = count // 2
    if n >= 2 and k:
        # q_n near 0 and near pi (inside the joint regions of Eqs. 7-8) and across the workspace
        # radius (x-region bands): q_n = pi * u^2 concentrates samples near both ends.
        u = rng.uniform(-1, 1, k)
        q[:k, -1] = np.where(rng.uniform(size=k) < 0.5, 0.3 * u, np.pi - 0.4 * u)
        q[k // 2 : k, -1] = rng.uniform(0.2, 2.8, k - k // 2) * np.sign(rng.uniform(-1, 1, k - k // 2))
    return q


def sample_inputs(
    model: Model, function: str, count: int, seed: int = 0, q: np.ndarray | None = None
) -> list[np.ndarray]:
    """Random inputs for a model function, one array (count, size) per input, by input name.

    ``q`` joint angles (see :func:`_sample_q`, or the ``q`` given), ``qd`` in [-2, 2] rad/s,
    ``t`` in [0, 2 periods], ``theta_hat`` and ``theta`` within +-50 % of theta(0) and the true
    plant, ``pi`` within +-10 % of the true plant, ``tau`` in [-2, 2] N m, ``qd_r``/``qdd_r`` in
    [-2, 2], task-space ``x``/``x_d``/``r`` from the kinematics of sampled ``q``, measured
    ``x_meas``/``r_meas`` the same plus Gaussian noise of 0.1 % of their range, ``visible`` 1.0
    with probability 3/4 per feature point, else 0.0.
    """
    rng = np.random.default_rng(seed)
    f = model.functions[function]
    qs = _sample_q(model, count, rng) if q is None else np.asarray(q, dtype=float)
    count = qs.shape[0]
    # the reference evaluator, not CasADi's (libm): these inputs are written into golden vectors
    x_all, _, r_all, _ = reference(model.functions["kinematics"])(qs)
    out: list[np.ndarray] = []
    for name in f.name_in():
        size = f.size1_in(name) * f.size2_in(name)
        if name == "q":
            v = qs
        elif name in ("qd", "qd_r", "qdd_r", "a"):
            v = rng.uniform(-2, 2, (count, size))
        elif name == "t":
            v = rng.uniform(0, 2 * _period(model), (count, 1))
        elif name == "theta_hat":
            v = np.array(model.theta_hat0) * rng.uniform(0.5, 1.5, (count, size))
        elif name == "theta":
            v = np.array(model.theta_true) * rng.uniform(0.5, 1.5, (count, size))
        elif name == "gains":
            v = np.array(model.gains) * rng.uniform(0.5, 1.5, (count, size))
        elif name == "pi":
            v = np.array(model.pi_true) * rng.uniform(0.9, 1.1, (count, size))
        elif name == "tau":
            v = rng.uniform(-2, 2, (count, size))
        elif name == "x":
            v = x_all
        elif name == "x_d":
            des = reference(model.functions["desired"])
            v = des(x_all, rng.uniform(0, _period(model), (count, 1)))[0]
        elif name == "r":
            v = r_all
        elif name in ("x_meas", "r_meas"):  # the prediction plus 0.1 % of the range of noise
            base = x_all if name == "x_meas" else r_all
            scale = np.maximum(np.abs(base).max(axis=0), 1e-9)
            v = base + 1e-3 * scale * rng.standard_normal(base.shape)
        elif name == "visible":  # each feature point visible with probability 3/4
            v = (rng.uniform(0, 1, (count, size)) < 0.75).astype(float)
        else:
            v = rng.uniform(-1, 1, (count, size))
        out.append(np.asarray(v, dtype=float).reshape(count, size))
    return out
