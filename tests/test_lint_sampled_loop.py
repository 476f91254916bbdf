"""`regfb lint`'s ``sampled_loop`` (T rho(dq_r/dq), regfb_codegen.checks.lint.conditions.sampled_loop).

Independent sources: the eigenvalue of dq_r/dq in the joint band of Sec. 5.1 written out from
Eqs. (7), (28), (53) by hand; the Jacobian against central finite differences of the model's
``qd_ref``; and the closed loop itself, a zero-order-hold loop written here (the controller held
over T = 1 ms, the true plant by RK4): from a state the check flags it blows up, and with the gain
its fix names lowered by its factor it does not.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.checks.lint import lint
from regfb_codegen.checks.lint.conditions.sampled_loop import RHO_MAX, rate_parts, rho
from regfb_codegen.run.simulation import rk4_plant_step

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_5_1_singularity.yaml"
#: a start in the band of the internal potential (38) of Sec. 5.1, |x| = 0.155 m, w = 0
START = (2.203, 2.710)


@pytest.fixture(scope="module")
def paper():
    model = build(load_spec(str(PAPER)))
    return model, lint(model, samples=1000)


def _sampled_run(model, q0, seconds: float) -> tuple[bool, float]:
    """(finite throughout, largest |tau|) of the ZOH loop from rest at q0."""
    T = 1.0 / model.spec.simulation.rate_hz
    ctrl = model.functions["controller"]
    step = rk4_plant_step(model, T, 4)
    q, qd = np.array(q0, float), np.zeros(model.n)
    th = np.asarray(model.theta_hat0, float).copy()
    peak = 0.0
    for k in range(int(round(seconds / T))):
        tau, thd = (np.asarray(v, float).ravel() for v in ctrl(q, qd, k * T, th))
        if not np.all(np.isfinite(tau)) or np.max(np.abs(tau)) > 1e6:
            return False, math.inf
        peak = max(peak, float(np.max(np.abs(tau))))
        qn, qdn = step(q, qd, tau)
        q, qd = np.asarray(qn, float).ravel(), np.asarray(qdn, float).ravel()
        th = th + T * thd
    return True, peak


def test_the_eigenvalue_in_the_joint_band_is_the_hand_formula(paper):
    """At q2 = 0.05 the tip is at |x| = 0.7214 m > 0.718 m (f_E > 0: no x-feedback, w = 0), so
    qd_r = -alpha_r dP_E/dq of (28), P_E = k_r/N h^N, h = b^2 - q2^2 (7): dqd_r2/dq2 =
    2 alpha_r k_r h^(N-2) (h - 2 (N-1) q2^2), the other eigenvalue 0."""
    model, _ = paper
    b, k_r, N, q2 = math.pi / 15, 20000.0, 4, 0.05
    h = b * b - q2 * q2
    lam = 2 * 1.0 * k_r * h ** (N - 2) * (h - 2 * (N - 1) * q2 * q2)
    got = rho(model, np.array([[0.3, q2]]))[0]
    assert got == pytest.approx(1e-3 * abs(lam), rel=1e-9)
    J = np.asarray(rate_parts(model)(np.array([0.3, q2]), 0.0)[0])
    assert np.allclose(sorted(np.linalg.eigvals(J).real), sorted([0.0, lam]), atol=1e-9)


def test_the_jacobian_is_the_finite_difference_of_qd_ref(paper):
    model, _ = paper
    f = model.functions["qd_ref"]
    for q, t in ((START, 0.0), ((1.0, 2.6), 3.0), ((-2.0, 2.55), 7.0)):
        J = np.asarray(rate_parts(model)(np.array(q), t)[0])
        eps = 1e-7
        fd = np.column_stack([
            (np.asarray(f(np.array(q) + eps * e, t)).ravel()
             - np.asarray(f(np.array(q) - eps * e, t)).ravel()) / (2 * eps)
            for e in np.eye(model.n)])
        assert np.allclose(J, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.max(np.abs(J))))


def test_the_paper_spec_is_flagged_in_the_internal_potential_band(paper):
    model, rep = paper
    f = [g for g in rep.by_condition("sampled_loop")][0]
    assert f.severity == "warning" and f.measured["threshold"] == RHO_MAX  # the default
    assert f.measured["rho"] > 1.0 and f.measured["part"] == "x"
    assert "regions.desired.internal[0].k_x" in f.fix
    assert all(len(line) <= 100 for line in rep.lines())
    # the witness: its own T rho, recomputed
    assert rho(model, np.array([f.witness["q"]]), f.witness["t"])[0] == pytest.approx(
        f.measured["rho"], rel=1e-9)


def test_a_flagged_start_blows_up_and_the_fix_stops_it(paper, tmp_path):
    model, rep = paper
    assert rho(model, np.array([START]))[0] > RHO_MAX  # the check flags the start itself
    ok, _ = _sampled_run(model, START, 0.1)
    assert not ok  # the 1 kHz loop blows up (|tau| > 1e6 N m) within 0.1 s
    f = rep.by_condition("sampled_loop")[0]
    text = PAPER.read_text()
    old = "k_x: 200000            # k_xI11"
    assert old in text
    new_k = 200000 / f.measured["factor"]
    spec = tmp_path / "lowered.yaml"
    spec.write_text(text.replace(old, f"k_x: {new_k:.6g}"))
    low = build(load_spec(str(spec)))
    assert rho(low, np.array([START]))[0] <= RHO_MAX
    ok, peak = _sampled_run(low, START, 0.5)
    assert ok and peak < 10.0  # N m; the flagged run passed 1e6 N m


def test_the_threshold_and_the_severity_are_settings(paper):
    model, rep = paper
    top = rep.by_condition("sampled_loop")[0].measured["rho"]
    above = lint(model, samples=1000, sampled_rho_max=2 * top).by_condition("sampled_loop")[0]
    assert above.severity == "info" and above.measured["rho"] == pytest.approx(top, rel=1e-12)
    strict = lint(model, samples=1000, sampled_severity="violation")
    assert strict.by_condition("sampled_loop")[0].severity == "violation" and not strict.ok
    with pytest.raises(ValueError, match="sampled_severity"):
        lint(model, samples=100, sampled_severity="fatal")
