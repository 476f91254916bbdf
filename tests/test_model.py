"""The frozen model: named functions, tunable gains, base parameters."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from regfb_codegen import build, load_backend, load_spec

SPEC = "specs/paper_5_1_singularity.yaml"


@pytest.fixture(scope="module")
def model():
    return build(load_spec(SPEC))


def test_model_is_frozen_and_functions_are_named(model):
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.n = 3  # type: ignore[misc]
    f = model["controller"]
    assert f.name_in() == ["q", "qd", "t", "theta_hat"]
    assert f.name_out() == ["tau", "theta_hat_dot"]
    assert model["controller_tunable"].name_in()[-1] == "gains"
    assert len(model.gain_names) == model["controller_tunable"].numel_in(4) == len(model.gains)


def test_tunable_controller_equals_the_baked_one_at_the_spec_gains(model):
    c, ct = model["controller"], model["controller_tunable"]
    rng = np.random.default_rng(0)
    for _ in range(500):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)
        t, th = rng.uniform(0, 30), np.array(model.theta_hat0) * rng.uniform(0.5, 1.5, model.p)
        a, b = c(q, qd, t, th), ct(q, qd, t, th, model.gains)
        assert np.array_equal(np.array(a[0]), np.array(b[0]))
        assert np.array_equal(np.array(a[1]), np.array(b[1]))


def test_tunable_gains_act_as_in_eqs_54_55(model):
    """Raising K_s changes tau by -dK_s s (Eq. 54); scaling L_d scales dtheta/dt (Eq. 55)."""
    ct, diag = model["controller_tunable"], model["diagnostics"]
    n, p = model.n, model.p
    q, qd, t = np.array([1.0, 1.3]), np.array([0.2, -0.3]), 3.0
    th = np.array(model.theta_hat0)
    g = np.array(model.gains)
    s = np.array(diag(q, qd, t, th, model.theta_true)[6]).ravel()
    g2 = g.copy()
    g2[3:3 + n] += 0.5
    tau1 = np.array(ct(q, qd, t, th, g)[0]).ravel()
    tau2 = np.array(ct(q, qd, t, th, g2)[0]).ravel()
    np.testing.assert_allclose(tau2 - tau1, -0.5 * s, rtol=1e-9, atol=1e-15)
    g3 = g.copy()
    g3[3 + n:] *= 7.0
    d1 = np.array(ct(q, qd, t, th, g)[1]).ravel()
    d3 = np.array(ct(q, qd, t, th, g3)[1]).ravel()
    np.testing.assert_allclose(d3, 7.0 * d1, rtol=1e-12)
    assert p == 4


def test_base_parameters_are_deterministic_and_identifiable(model):
    again = build(load_spec(SPEC))
    assert again.theta_names == model.theta_names and again.base_matrix == model.base_matrix
    K = np.array(model.base_matrix)
    assert np.linalg.matrix_rank(K) == model.p
    np.testing.assert_allclose(K @ np.array(model.pi_true), model.theta_true, rtol=1e-15)


def test_the_generated_callables_match_the_model(model):
    q, qd, t, th = [1.6, 0.03], [0.1, 0.0], 0.5, list(model.theta_hat0)
    ref = np.array(model["controller"](q, qd, t, th)[0]).ravel()
    for kind in ("python", "c"):
        out = load_backend(model, kind, "generated/paper_5_1_singularity").controller(q, qd, t, th)
        assert np.array_equal(out.tau, ref)
