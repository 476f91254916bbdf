"""`regfb verify` on the 5.1 model over 10,000 random states, and the user-facing testing helpers,
including that they catch what they are meant to catch."""

from __future__ import annotations

import os

import numpy as np
import pytest

from regfb_codegen import build, load_backend, load_spec
from regfb_codegen.checks.verify import GENERATED_TOL, verify
from regfb_codegen.testing import (
    casadi_callable,
    central_difference,
    check_jacobian_fd,
    compare_with_symbolic,
    relative_error,
    sample_inputs,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GEN = os.path.join(ROOT, "generated", "paper_5_1_singularity")


@pytest.fixture(scope="module")
def model():
    return build(load_spec(os.path.join(ROOT, "specs", "paper_5_1_singularity.yaml")))


def test_generated_code_equals_symbolic_over_10000_states(model):
    rep = verify(model, samples=10_000, generated_dir=GEN, fd_samples=200)
    assert rep.passed, "\n".join(rep.lines())
    for kind in ("python", "c"):
        for fname in ("controller", "controller_measured", "diagnostics", "plant"):
            c = rep.generated[f"{kind}.{fname}"]
            assert c.samples == 10_000 and c.nonfinite == 0 and c.worst <= GENERATED_TOL
        for fname in ("controller", "diagnostics"):
            s = rep.singular[f"{kind}.{fname}"]
            assert s.samples >= 16 and s.nonfinite == 0 and s.worst <= GENERATED_TOL


def test_samples_reach_the_regions(model):
    """The random states exercise every regime: r-feedback, x-feedback, weight band, both."""
    ins = sample_inputs(model, "diagnostics", 4000, seed=0)
    out = model.functions["diagnostics"].map(4000)(*[v.T for v in ins])
    names = model.functions["diagnostics"].name_out()
    d = {k: np.array(v) for k, v in zip(names, out, strict=True)}
    w = d["w"].ravel()
    assert (d["r_active"] > 0).mean() > 0.1 and (d["x_active"] > 0).mean() > 0.1
    assert ((w > 0) & (w < 1)).sum() > 50 and (w == 1).sum() > 50 and (w == 0).sum() > 50


def test_compare_with_symbolic_catches_a_wrong_backend(model):
    good = load_backend(model, "symbolic")

    class Off:
        kind = "off"

        def controller(self, *args):
            tau, thd = good.controller(*args)
            return tau * (1 + 1e-9), thd

    assert compare_with_symbolic(model, good, "controller", samples=200).worst == 0.0
    bad = compare_with_symbolic(model, Off(), "controller", samples=200)
    assert 0.5e-9 < bad.max_error["tau"] < 2e-9 and bad.max_error["theta_hat_dot"] == 0.0
    with pytest.raises(AssertionError, match="tau"):
        bad.assert_ok(1e-12)


def test_jacobian_helpers(model):
    kin = model["kinematics"]
    q = np.array([[0.3, 1.2], [2.0, -0.4], [-1.0, 2.9]])
    check_jacobian_fd(casadi_callable(kin, "x"), casadi_callable(kin, "J_x"), q).assert_ok(1e-6)
    # a Jacobian with one column swapped is caught
    wrong = check_jacobian_fd(casadi_callable(kin, "x"),
                              lambda v: np.array(kin(v)[1])[:, ::-1], q)
    assert not wrong.ok(1e-3)
    # the five-point stencil is exact on cubics (up to round-off), the central one is not
    f = lambda v: np.array([v[0] ** 3])  # noqa: E731
    assert abs(central_difference(f, [2.0], h=1e-2, order=4)[0, 0] - 12.0) < 1e-9
    assert abs(central_difference(f, [2.0], h=1e-2, order=2)[0, 0] - 12.0) > 1e-5


def test_relative_error_floor():
    b = np.array([[1.0, 0.0], [2.0, 1e-30]])
    a = b + np.array([[1e-13, 1e-13], [0.0, 0.0]])
    err = relative_error(a, b)
    # entries near zero are measured against 1e-6 of the largest |b| (2.0), not against 0
    assert err[0, 0] == pytest.approx(1e-13) and err[0, 1] == pytest.approx(1e-13 / 2e-6)
