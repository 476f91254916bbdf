"""Acceptance of the Sec. 5.1 experiment (the paper, Sec. 5.1; README) on the committed spec.

Full-length runs: sampled at 1 kHz with the generated C controller, and continuous with the
generated C controller inside the adaptive-step solve. Each takes a few seconds.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.run.simulation import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC = os.path.join(ROOT, "specs", "paper_5_1_singularity.yaml")
GEN = os.path.join(ROOT, "generated", "paper_5_1_singularity")


@pytest.fixture(scope="module")
def model():
    return build(load_spec(SPEC))


@pytest.fixture(scope="module")
def sampled(model):
    return simulate(model, backend="c", mode="sampled", generated_dir=GEN)


@pytest.fixture(scope="module")
def continuous(model):
    return simulate(model, backend="c", mode="continuous", generated_dir=GEN)


def test_starts_next_to_the_singularity(model, sampled):
    np.testing.assert_allclose(sampled.x[0], [-0.05, 0.72], atol=1e-6)
    q2 = sampled.q[0, 1]
    assert 0 < q2 < np.pi / 15  # inside the joint region of Eq. (7)
    assert sampled.r_active[0] == 1.0 and sampled.x_active[0] == 0.0


def test_leaves_the_singular_region_on_joint_feedback(sampled):
    m = sampled.metrics
    assert m["success"], m["message"]
    assert m["time_left_r_region"] is not None and m["time_left_r_region"] < 2.0
    assert m["time_r_region_final_exit"] == m["time_left_r_region"]  # it does not come back
    k = int(np.searchsorted(sampled.t, m["time_left_r_region"]))
    assert np.all(np.abs(sampled.q[:k, 1]) > 0)  # moved away from q2 = 0 on r-feedback only
    assert np.all(sampled.x_active[: max(k - 50, 1)] == 0.0)


def test_transit_without_torque_jump(sampled):
    """Around the switch from r- to x-feedback the torque changes smoothly (per 1 ms sample)."""
    t_sw = sampled.metrics["time_left_r_region"]
    win = (sampled.t > t_sw - 0.2) & (sampled.t < t_sw + 0.2)
    jumps = np.abs(np.diff(sampled.tau[win], axis=0)).max()
    assert jumps < 1e-3  # measured 3.6e-5 N m


def test_converges_to_the_circle(sampled):
    m = sampled.metrics
    assert m["tracking_error_max_last_period"] <= 1e-3  # the acceptance target (measured 0.75 mm)
    assert m["nominal_error_max_last_period"] <= 1e-3  # w = 1 on the circle: the printed circle
    assert np.all(np.isfinite(sampled.tau))


def test_lyapunov_non_increasing_in_continuous_time(continuous):
    m = continuous.metrics
    assert m["success"], m["message"]
    assert m["lyapunov_max_increase"] <= 1e-9  # measured 0: V falls at every 1 ms sample
    assert m["vdot_max"] < 0
    assert m["tracking_error_max_last_period"] <= 1e-3
    # the change of V matches the integral of (59) up to the term Eq. (47) would cancel
    assert m["lyapunov_rate_mismatch"] < 1e-5
