"""Sec. 5.2 on a realistic plant (specs/paper_5_2_realistic.yaml, README "Realistic plant").

The plant of specs/paper_5_1_realistic.yaml (Coulomb 0.3 N m with the exact sign and viscous
0.1 N m s/rad per joint, 0.02 kg m^2 rotor inertia, 20 N m limits, 2^17-count encoders with the
velocity from filtered differences, one sample of delay, links 20 % heavier than the model) under
the field-of-view experiment, MuJoCo as the plant and the generated C at 1 kHz. The first 2.5 s
are checked here (the 60 s numbers are in the README): the arm, outside the camera's view at the
start, comes into it on Cartesian feedback, passes the occlusion heading down towards the circle
and leaves it below, and the torque stays inside the limits while it does. The shipped 5.2 law on
the same plant is the contrast: it creeps against the friction and never sees the view. The camera
is the model's (the paper takes J_x as known); the weight band the arm crosses below the
occlusion keeps the matrix inverted in Eq. (53) invertible for every phase of the circle.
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
SPEC = ROOT / "specs" / "paper_5_2_realistic.yaml"
PAPER = ROOT / "specs" / "paper_5_2_field_of_view.yaml"
DURATION = 2.5
COULOMB = 0.3           # N m, the least Coulomb friction per joint (README, Realistic plant)
VISCOUS = 0.1           # N m s/rad, the least viscous friction per joint


@cache
def _run():
    model = build(load_spec(SPEC))
    return model, simulate(model, duration=DURATION)


def test_the_plant_is_the_realistic_one() -> None:
    spec = load_spec(SPEC)
    sim = spec.simulation
    assert sim.engine == "mujoco" and sim.mode == "sampled" and sim.backend == "c"
    assert sim.rate_hz == 1000.0
    assert sim.sensing is not None and sim.sensing.delay_samples == 1
    assert np.all(np.asarray(sim.sensing.encoder_counts) == 2 ** 17)
    assert sim.sensing.velocity_filter_hz is not None
    for j in sim.plant_joints:
        assert j.coulomb >= COULOMB and j.coulomb_smoothing is None   # the exact sign
        assert j.viscous >= VISCOUS and j.armature > 0
    assert spec.robot.torque_limits is not None
    # the camera is calibrated (the model's; Li and Cheah take J_x as known), read with noise
    assert sim.sensor_x is not None and sim.sensor_x.camera is None and sim.sensor_x.noise > 0
    # the model 20 % off in mass: plant links / model links (1.92 / 1.6, 0.96 / 0.8)
    model_mass = yaml.safe_load(SPEC.read_text())["robot"]["links"]
    plant_mass = yaml.safe_load(SPEC.read_text())["simulation"]["plant"]["links"]
    for m, p in zip(model_mass, plant_mass, strict=True):
        assert p["mass"] == pytest.approx(1.2 * m["mass"])


def test_no_weight_where_J_x_is_singular() -> None:
    """w = 0 wherever J_x is singular (q2 = 0, pi), so J_x^+ of Eq. (53) is never needed there.

    The regional feedback of Remark 6 switches the x-feedback off where J_x is singular; the
    generated C's test-fenv traps a 0/0 in J_x^+ wherever w > 0 at a singular J_x. The singular
    configurations come from the hand formula det(J_p) = l1 l2 sin(q2) of the 2-link arm, not
    from the law.
    """
    model = build(load_spec(SPEC))
    kin, weight = model.functions["kinematics"], model.functions["weight"]
    links = yaml.safe_load(SPEC.read_text())["robot"]["links"]
    l1, l2 = links[0]["length"], links[1]["length"]
    for q2 in (0.0, np.pi):
        assert abs(l1 * l2 * np.sin(q2)) < 1e-15          # J_p, hence J_x = K J_p, singular
        for q1 in np.linspace(-np.pi, np.pi, 3601):
            x, J_x, _, _ = kin([q1, q2])
            assert abs(float(np.linalg.det(np.asarray(J_x)))) < 1e-12
            assert float(weight(x)[0]) == 0.0
    # and the image circle itself is tracked with the full weight (w = 1 within kappa_w c)
    for phase in np.linspace(0.0, 2 * np.pi, 73):
        x_d = [-0.22 + 0.7 * np.cos(phase), 0.55 + 0.7 * np.sin(phase)]
        assert float(weight(x_d)[0]) == 1.0


def test_reaches_the_view_and_heads_through_the_occlusion() -> None:
    model, r = _run()
    D = r.diagnostics
    assert r.metrics["engine"] == "mujoco"
    visible = D["visible"][:, 0] > 0.5
    t_vis = r.t[np.argmax(visible)]
    # outside the view at the start, in it within 0.5 s on Cartesian feedback (measured 0.143 s)
    assert not visible[0] and t_vis < 0.5
    # then hidden by the occlusion, and out of it below by 2.5 s (measured 2.327 s), heading
    # down in the image: the vertical image coordinate falls from 2.64 V to below the
    # occlusion (the ellipse of centre (-0.22, 1.75) V, semi-axes (1.12, 0.2) V) towards the
    # circle (top 1.25 V)
    hidden = np.flatnonzero(visible[:-1] & ~visible[1:])
    assert hidden.size and np.all(visible[r.t >= 2.4])
    x_end, y = D["x"][-1], D["x"][:, 1]
    assert y[0] > 2.5 and y[-1] < 1.75
    assert ((x_end[0] + 0.22) / 1.12) ** 2 + ((x_end[1] - 1.75) / 0.2) ** 2 > 1.0
    # the image distance to the circle's centre keeps shrinking, second by second
    d = np.linalg.norm(D["x"] - np.array([-0.22, 0.55]), axis=1)
    marks = d[np.searchsorted(r.t, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5 - 1e-9])]
    assert np.all(np.diff(marks) < 0)


def test_torque_inside_the_limits_above_the_friction() -> None:
    model, r = _run()
    limits = np.asarray(model.spec.robot.torque_limits)
    tau = np.abs(r.tau)
    assert r.metrics["torque_saturated_samples"] == 0
    assert tau.max() < limits.min()          # measured 14.0 N m at t = 0 (60 s: the same peak)
    # while it creeps through the occlusion the motors hold about the Coulomb friction
    late = r.t >= 2.0
    assert np.all(tau[late].max(axis=0) > 0.8 * COULOMB)


def _least_det_B_below_the_occlusion(spec: dict, tmp_path: Path) -> float:
    """Least det(I - J_x^+ A J_x) = det(I - A) (J_x square, Eq. 53) over a period of the circle,
    where the arm leaves the occlusion (x = 0.1..0.35 V, y = 1.2..1.5 V) and w is in its band."""
    path = tmp_path / f"{spec['name']}.yaml"
    path.write_text(yaml.safe_dump(spec))
    model = build(load_spec(path))
    desired, weight = model.functions["desired"], model.functions["weight"]
    least = np.inf
    for x1 in np.linspace(0.1, 0.35, 6):
        for x2 in np.linspace(1.2, 1.5, 31):
            if not 0.0 < float(weight([x1, x2])[0]) < 1.0:
                continue
            for t in np.linspace(0.0, 2 * np.pi / 0.4, 48, endpoint=False):
                A = np.asarray(desired([x1, x2], t)[2])
                least = min(least, float(np.linalg.det(np.eye(2) - A)))
    return least


def test_eq_53_invertible_where_the_arm_leaves_the_occlusion(tmp_path: Path) -> None:
    """With the task region's upper side 0.25 V above the circle the matrix of (53) keeps
    det > 0 in the weight band below the occlusion at every phase of x_v (measured 0.42); with
    the printed side (2.25 V, paper_5_2_field_of_view.yaml) it falls below 0 there, where a run
    that crosses the band while x_v points down diverges (README "Realistic plant, Sec. 5.2")."""
    spec = yaml.safe_load(SPEC.read_text())
    assert _least_det_B_below_the_occlusion(spec, tmp_path) > 0.3
    spec["name"] = "printed_side"
    spec["regions"]["desired"]["task"]["upper"] = yaml.safe_load(PAPER.read_text())[
        "regions"]["desired"]["task"]["upper"]
    assert _least_det_B_below_the_occlusion(spec, tmp_path) < 0.0


def test_the_paper_5_2_law_creeps_on_this_plant(tmp_path: Path) -> None:
    """The shipped 5.2 law with this plant, sensing and model friction: never in the view."""
    real = yaml.safe_load(SPEC.read_text())
    d = yaml.safe_load(PAPER.read_text())
    d["name"] = "paper_5_2_on_realistic_plant"
    d["codegen"] = {"prefix": "regfb_p52s"}
    d["robot"]["joints"] = real["robot"]["joints"]
    d["robot"]["torque_limits"] = real["robot"]["torque_limits"]
    n_theta = 9                               # five inertial and four friction parameters
    d["adaptation"]["L_d"] = [0.001] * 5 + [1.0] * (n_theta - 5)
    d["simulation"]["plant"] = real["simulation"]["plant"]
    for key in ("engine", "sensing"):
        d["simulation"][key] = real["simulation"][key]
    path = tmp_path / "creep.yaml"
    path.write_text(yaml.safe_dump(d))
    r = simulate(build(load_spec(path)), duration=2.5)
    # never in the view (the realistic spec: at 0.143 s), the torque about the friction
    assert np.all(r.diagnostics["visible"][:, 0] < 0.5)
    assert np.abs(r.tau[r.t >= 1.0]).max() < 1.0
