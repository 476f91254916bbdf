"""Sec. 5.1 on a realistic plant (specs/paper_5_1_realistic.yaml, README "Realistic plant").

The plant: Coulomb 0.3 N m (exact sign) and viscous 0.1 N m s/rad per joint, 0.02 kg m^2 rotor
inertia, 20 N m torque limits, 2^17-count encoders with the velocity from filtered differences,
one sample of delay, links 20 % heavier than the model; MuJoCo as the plant, the generated C at
1 kHz. Fourteen seconds of the run are checked here (the 60 s numbers are in the README): the arm
leaves the singular band on joint-space feedback, is on the circle within a millimetre, the
torque stays far inside its limits without a spike, and V of (58) does not rise. The shipped
Sec. 5.1 law (specs/paper_5_1_singularity.yaml) on the same plant is the contrast: it stalls
in the band, because both potentials (N = 4) are flat where its narrow band hands r- over to
x-feedback and the feedback torque is below the friction.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from regfb_codegen.load import load_spec
from regfb_codegen.model.build import build
from regfb_codegen.run.simulation import simulate

pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "paper_5_1_realistic.yaml"
PAPER = ROOT / "specs" / "paper_5_1_singularity.yaml"
DURATION = 14.0
B_E1 = np.pi / 4        # the realistic spec's q2 band
COULOMB = 0.3           # N m, the plant's Coulomb friction per joint


@cache
def _run():
    model = build(load_spec(SPEC))
    return model, simulate(model, duration=DURATION)


def test_runs_in_mujoco_with_the_realistic_plant() -> None:
    model, r = _run()
    sim = model.spec.simulation
    assert r.metrics["engine"] == "mujoco" and r.backend == "c" and r.mode == "sampled"
    assert sim.sensing is not None and sim.sensing.delay_samples == 1
    assert all(j.coulomb == COULOMB and j.coulomb_smoothing is None for j in sim.plant_joints)


def test_leaves_the_band_and_tracks() -> None:
    _, r = _run()
    D = r.diagnostics
    # leaves the r-region (q2 past b_E1) within 7 s (measured 5.08 s) and never returns
    assert r.metrics["time_left_r_region"] < 7.0
    assert r.metrics["time_r_region_final_exit"] == r.metrics["time_left_r_region"]
    assert r.q[np.searchsorted(r.t, 7.0), 1] > B_E1
    e = np.linalg.norm(D["x"] - D["x_d"], axis=1)
    on_circle = r.t >= DURATION - 2.0
    # on the circle (w = 1) within 1 mm over the last 2 s (measured 0.67 mm)
    assert np.all(D["w"][on_circle] == 1.0)
    assert e[on_circle].max() < 1e-3


def test_torque_a_motor_can_deliver() -> None:
    model, r = _run()
    limits = np.asarray(model.spec.robot.torque_limits)
    tau = np.abs(r.tau)
    assert r.metrics["torque_saturated_samples"] == 0
    # peak well inside the limit (measured 1.28 N m) and no step above 1 N m (measured 0.22)
    assert tau.max() < 0.5 * limits.min()
    assert r.metrics["torque_max_jump"] < 1.0
    # tracking torque (measured 0.39 N m): above the friction it overcomes, and the transient's
    # peak within 10x it (measured 3.3x)
    tracking = tau[r.t >= DURATION - 2.0].max()
    assert tracking > COULOMB
    assert tau.max() < 10 * tracking


def test_lyapunov_does_not_rise() -> None:
    _, r = _run()
    # relative rise of V between samples (measured 6.8e-6: quantisation, delay and the exact
    # Coulomb sign are outside the proof of (59), docs/theory.md "Friction and armature")
    assert r.metrics["lyapunov_max_increase"] < 5e-5
    assert r.metrics["V_end"] < 0.6 * r.metrics["V_start"]   # measured 0.160 of 0.304


def test_the_paper_5_1_law_stalls_on_this_plant(tmp_path: Path) -> None:
    """The shipped 5.1 law (b_E1 = pi/15, 5.1 gains) with this plant, sensing and model friction."""
    real = yaml.safe_load(SPEC.read_text())
    d = yaml.safe_load(PAPER.read_text())
    d["name"] = "paper_5_1_on_realistic_plant"
    d["codegen"] = {"prefix": "regfb_p51s"}
    d["robot"]["joints"] = real["robot"]["joints"]
    d["robot"]["torque_limits"] = real["robot"]["torque_limits"]
    for key in ("plant", "engine", "sensing"):
        d["simulation"][key] = real["simulation"][key]
    path = tmp_path / "stall.yaml"
    path.write_text(yaml.safe_dump(d))
    r = simulate(build(load_spec(path)), duration=6.0)
    # q2 creeps and stays inside the band q2 < pi/15 = 0.209 rad; the x-error stays ~0.6 m
    assert r.q[:, 1].max() < np.pi / 15
    assert np.all(r.diagnostics["r_active"][-1] == 1.0)
    assert np.linalg.norm(r.diagnostics["x"][-1] - r.diagnostics["x_d"][-1]) > 0.5
    assert np.abs(r.tau[r.t >= 1.0]).max() < 1.0
