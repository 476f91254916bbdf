"""The running-error bound of the float build (:mod:`regfb_codegen.run.float_bound`) on small
SX functions, against hand formulas and IEEE binary32 arithmetic (NumPy's float32), without
the target."""

from __future__ import annotations

import casadi as ca
import numpy as np

from regfb_codegen.run import float_bound as fb

U = 2.0 ** -24


def _one(f, *cols):
    run = fb.running_error(f, [np.asarray(c, dtype=float).reshape(-1, 1) for c in cols])
    return run["values"][0][:, 0], run["bounds"][0][:, 0], run["float"][0][:, 0], run["branched"]


def test_bound_of_one_minus_a_square_is_the_hand_formula():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [1 - x * x])
    xs = np.float32(np.linspace(0.5, 0.9999, 7)).astype(float)  # reals a float build can hold
    v, e, v32, _ = _one(f, xs)
    # y = x*x rounded once (u |y|), 1 - y rounded once (u |1 - y|), the constant 1 exact
    assert np.array_equal(e, U * xs * xs + U * np.abs(1 - xs * xs))
    assert np.allclose(v, 1 - xs * xs, rtol=0, atol=1e-16)
    x32 = xs.astype(np.float32)
    exact = np.float32(1) - x32 * x32  # IEEE binary32, as the FPU computes it
    assert np.array_equal(v32, exact.astype(float))
    assert np.all(np.abs(exact.astype(float) - (1 - xs * xs)) <= e)


def test_cancellation_at_the_entry_of_a_weight_band_is_in_the_bound():
    """w_E = 1 - (f^4 - c^4)^4 / c^16 (Li and Cheah, Appendix A, Eq. A.2) just inside the band
    (f slightly below 0): w is about 1e-9, its float error about u, hundreds of times u |w|."""
    fs = ca.SX.sym("f")
    c = 0.85 ** -2 - 1.0  # kappa^-n - 1 for kappa = 0.85, n = 2 (an ellipsoid's weight)
    f = ca.Function("w", [fs], [1 - (fs ** 4 - c ** 4) ** 4 / c ** 16])
    fv = -np.float32([1e-3, 2e-3, 3e-3, 4e-3]).astype(float)
    v, e, v32, _ = _one(f, fv)
    w = 1 - (fv ** 4 - c ** 4) ** 4 / c ** 16
    assert np.allclose(v, w, rtol=1e-6)
    assert np.all(w < 1e-7) and np.all(e > 100 * U * np.abs(w))  # the cancellation
    assert np.all(np.abs(v32 - w) <= e) and np.all(e < 64 * U)  # u-sized, not 1-sized


def test_a_comparison_within_rounding_takes_the_float_side_and_a_far_one_does_not():
    x = ca.SX.sym("x")
    f = ca.Function("g", [x], [ca.if_else(3 * x - 1 > 0, 5.0, -5.0)])
    near = float(np.float32(1 / 3))  # 3 x - 1 = 3e-8 in double; 3 x rounds to 1 in float
    assert 3 * near - 1 > 0 and np.float32(3) * np.float32(near) - np.float32(1) == 0
    v, e, v32, branched = _one(f, [near, 0.5])
    assert branched.tolist() == [True, False]
    assert v32.tolist() == [-5.0, 5.0] and v.tolist() == [-5.0, 5.0]  # the float side taken


def test_check_replay_catches_a_relative_error_of_1e_3():
    rng = np.random.default_rng(1)
    tau = rng.normal(size=(50, 3)) * 10
    bound = U * 64 * np.abs(tau).max() * np.ones_like(tau)  # a torque known to 64 u of its scale
    good = {"tau": tau, "reference": tau, "emulated": tau, "tau_target": tau, "bound": bound,
            "error": np.abs(tau * (1 + 30 * U) - tau)}
    assert fb.check_replay(good)["ok"]
    bad = dict(good, error=np.abs(tau * (1 + 1e-3) - tau))
    out = fb.check_replay(bad)
    assert not out["ok"] and out["violations"] > 0 and out["ratio"] > fb.BOUND_FACTOR


def test_exact_zero_operands_give_a_finite_bound_and_a_nan_one_fails_the_check():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("h", [x, y], [x * ca.sqrt(y)])  # sqrt at 0: an infinite partial
    _, e, _, _ = _one(f, [0.5, 0.5], [0.0, 0.25])
    # y = 0: sqrt rounds 0 (no error), its operand is exact, so the infinite partial adds
    # nothing; y = 0.25: sqrt rounded (u 0.5) times |x|, then the product rounded (u 0.25)
    assert e.tolist() == [0.0, 0.5 * U * 0.5 + U * 0.25]
    nan = {"tau": np.ones((2, 1)), "reference": np.ones((2, 1)), "emulated": np.ones((2, 1)),
           "tau_target": np.ones((2, 1)), "bound": np.array([[np.nan], [1.0]]),
           "error": np.array([[1e-9], [0.0]])}
    assert not fb.check_replay(nan)["ok"]
