"""``regfb analyze``: the linearization at the goal, checked by independent means.

The independent path: a copy of the 5.1 spec whose trajectory is the constant ``x_v(t0)``
(every ``t`` of the trajectory expressions replaced by ``t0``) is built by the ordinary pipeline,
so its own ``controller`` *is* the regulation law; its closed loop is differentiated by central
finite differences and simulated with :func:`regfb_codegen.run.simulation.simulate`. Nothing here
uses the law, the Jacobians or the loop of :mod:`regfb_codegen.checks.analyze`.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.checks.analyze import analyze
from regfb_codegen.cli import main
from regfb_codegen.run.simulation import simulate

SPEC = Path(__file__).resolve().parent.parent / "specs" / "paper_5_1_singularity.yaml"
T0 = 0.0


@pytest.fixture(scope="module")
def model():
    return build(load_spec(SPEC))


@pytest.fixture(scope="module")
def report(model):
    return analyze(model, t0=T0)


def _frozen_spec(tmp_path: Path, q0=None, theta0=None) -> Path:
    """The 5.1 spec with x_v(t) := x_v(T0) (and optionally another q0 / theta_hat(0))."""
    text = SPEC.read_text()
    m = re.search(r"^  varying: \[(.*)\]$", text, re.M)
    exprs = re.findall(r'"([^"]*)"', m.group(1))
    frozen = [re.sub(r"\bt\b", f"({T0!r})", e) for e in exprs]
    text = text.replace(m.group(0), "  varying: [" + ", ".join(f'"{e}"' for e in frozen) + "]")
    if q0 is not None:
        text = re.sub(r"^  q0: \[.*\]$", "  q0: [" + ", ".join(repr(float(v)) for v in q0) + "]",
                      text, flags=re.M)
    if theta0 is not None:
        text = re.sub(r"^  theta0: .*$", "  theta0: [" + ", ".join(repr(float(v)) for v in theta0)
                      + "]", text, flags=re.M)
    path = tmp_path / "frozen.yaml"
    path.write_text(text)
    return path


def _closed_loop(m2):
    """z = (q, qd) -> dz/dt with the frozen spec's own controller at theta_hat = theta."""
    ctrl, plant = m2.functions["controller"], m2.functions["plant"]
    theta, pi, n = np.array(m2.theta_true), np.array(m2.pi_true), m2.n

    def f(z):
        q, qd = z[:n], z[n:]
        tau = np.asarray(ctrl(q, qd, 7.0, theta)[0]).ravel()  # any t: the trajectory is frozen
        return np.concatenate([qd, np.asarray(plant(q, qd, tau, pi)).ravel()])

    return f


def test_goal_is_an_equilibrium_of_the_frozen_spec(tmp_path, report):
    m2 = build(load_spec(_frozen_spec(tmp_path)))
    q = np.array(report["goal"]["q"])
    d = m2.functions["diagnostics"](q, np.zeros(2), 3.0, m2.theta_true, m2.theta_true)
    x, x_d = np.asarray(d[0]).ravel(), np.asarray(d[1]).ravel()
    assert np.max(np.abs(x - x_d)) < 1e-12
    assert np.max(np.abs(_closed_loop(m2)(np.concatenate([q, np.zeros(2)])))) < 1e-10
    assert report["law_check_max_rel_diff"] < 1e-12  # analyze's composed law == controller


def test_poles_match_finite_differences_of_the_closed_loop(tmp_path, report):
    """Each one-sided linearization against central differences (step 1e-8) of the frozen
    spec's closed loop, evaluated inside that orthant at offsets of 1e-6 m and 2e-6 m from the
    goal (the steps stay inside) and extrapolated to the goal (Richardson, the poles move
    linearly with the offset: ~2.4e-4 relative per 1e-5 m)."""
    m2 = build(load_spec(_frozen_spec(tmp_path)))
    f = _closed_loop(m2)
    q = np.array(report["goal"]["q"])
    Jx = np.asarray(m2.functions["kinematics"](q)[1])

    def fd_poles(sig, offset):
        z = np.concatenate([q + np.linalg.solve(Jx, offset * sig), np.zeros(2)])
        h = 1e-8
        Acl = np.column_stack([(f(z + h * e) - f(z - h * e)) / (2 * h) for e in np.eye(4)])
        return np.sort_complex(np.linalg.eigvals(Acl))

    for o in report["orthants"]:
        sig = np.array([1.0 if s == "upper" else -1.0 for s in o["sides"]])
        fd = 2 * fd_poles(sig, 1e-6) - fd_poles(sig, 2e-6)
        got = np.sort_complex(np.array([complex(a, b) for a, b in o["poles"]]))
        assert np.allclose(got, fd, rtol=1e-6, atol=1e-8), (o["sides"], got, fd)


def test_continuous_loop_at_the_goal_is_stable(report):
    assert report["continuous_stable"]
    for o in report["orthants"]:
        assert all(re_ < 0 for re_, _ in o["poles"])
    assert all(re_ < 0 for re_, _ in report["poles_continuous"])
    assert all(0 < z <= 1 for z in report["damping"])
    # with theta_hat as a state, the adaptation adds p marginal poles (no gravity: Y = 0 at rest)
    assert report["adaptation_marginal_modes"] == 4


def test_sampled_predictions(report):
    assert report["rate_hz"] == 1000.0
    assert report["spectral_radius"] < 1
    assert report["switched_growth_factor"] < 1
    T = report["max_stable_period_s"]
    T_every = report["max_stable_period_s_every_orthant"]
    assert T is not None and T_every is not None and T_every <= T
    # each orthant's own limit is where its spectral radius crosses 1
    for o in report["orthants"]:
        assert o["max_stable_period_s"] >= T_every
    ver = report["verification"]
    assert ver["passed"]
    assert ver["spec_rate_run"]["outcome"] == "converged"
    assert ver["stable_run"]["predicted"] == "stable"
    assert ver["stable_run"]["outcome"] == "converged"
    assert ver["unstable_run"]["predicted"] == "unstable"
    assert ver["unstable_run"]["outcome"] == "diverged"
    assert ver["every_orthant_run"]["outcome"] == "converged"
    # the fitted growth of the converging runs is the predicted one
    for key in ("spec_rate_run", "stable_run", "every_orthant_run"):
        r = ver[key]
        assert abs(r["measured_growth_per_sample"] - r["predicted_growth_per_sample"]) < 2e-3


def test_max_stable_period_confirmed_by_simulate(tmp_path, report, model):
    """The two periods around ``max_stable_period_s``, run through the ordinary ``simulate``
    of the frozen spec from a 1e-6 m offset at rest with theta_hat(0) = theta."""
    q = np.array(report["goal"]["q"])
    Jx = np.asarray(model.functions["kinematics"](q)[1])
    dx = -1e-6 * np.ones(2) / math.sqrt(2)
    q0 = q + np.linalg.solve(Jx, dx)
    m2 = build(load_spec(_frozen_spec(tmp_path, q0=q0, theta0=model.theta_true)))
    T = report["max_stable_period_s"]
    e0 = float(np.linalg.norm(q0 - q))

    def final_error(period, samples):
        res = simulate(m2, backend="symbolic", mode="sampled", rate_hz=1.0 / period,
                       duration=samples * period)
        z = np.concatenate([res.q[-1] - q, res.qd[-1]])
        return res, float(np.linalg.norm(z))

    res, e = final_error(0.8 * T, 600)
    assert res.metrics["success"] and e < 1e-3 * e0
    res, e = final_error(1.25 * T, 200)
    assert (not res.metrics["success"]) or e > 1e3 * e0


def test_cli_analyze_json(capsys):
    assert main(["analyze", str(SPEC), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("poles_continuous", "damping", "natural_frequencies_rad_s", "spectral_radius",
                "rate_hz", "max_stable_period_s", "max_stable_period_s_every_orthant",
                "orthants", "verification"):
        assert key in rep
    assert {"stable_run", "unstable_run", "spec_rate_run"} <= set(rep["verification"])


def test_cli_analyze_bad_input(capsys):
    assert main(["analyze", "no/such/spec.yaml"]) == 2
    assert main(["analyze", str(SPEC), "--rate", "0"]) == 2
