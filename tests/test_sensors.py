"""The simulated sensors (docs/theory.md): true camera, visibility, noise, and a controller
that never sees x while a feature point is invisible.

Built on the 5.1 spec with x the image of the tip through an affine camera of unit scale (so the
printed regions keep their meaning in metres) and a true camera 2 % off in scale with an offset.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import yaml

from regfb_codegen import build, load_spec
from regfb_codegen.run.simulation import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC = os.path.join(ROOT, "specs", "paper_5_1_singularity.yaml")
L = 0.3609  # link lengths of the 5.1 spec
SCALE, OFFSET, ROT, SIGMA = (0.98, 1.02), (0.001, -0.002), 0.01, 2e-5


def _fk(q):
    return np.array([L * math.cos(q[0]) + L * math.cos(q[0] + q[1]),
                     L * math.sin(q[0]) + L * math.sin(q[0] + q[1])])


def _true_image(p):
    c, s = math.cos(ROT), math.sin(ROT)
    return np.diag(SCALE) @ np.array([[c, -s], [s, c]]) @ p + np.array(OFFSET)


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory):
    with open(SPEC) as fh:
        data = yaml.safe_load(fh)
    data["name"] = "p51_image_sensor"
    data["codegen"] = {"prefix": "p51_img"}
    data["task"]["x"] = {"kind": "image", "camera": {"model": "affine", "scale": [1, 1],
                                                       "units": "m"}}
    data["simulation"]["sensors"] = {"x": {
        "camera": {"model": "affine", "scale": list(SCALE), "offset": list(OFFSET),
                   "rotation": ROT, "units": "m"},
        "noise": SIGMA, "seed": 4}}
    data["simulation"]["duration"] = 3.0
    path = tmp_path_factory.mktemp("sensor") / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def model(spec_path):
    return build(load_spec(spec_path))


@pytest.fixture(scope="module")
def run(model):
    return simulate(model, backend="symbolic", mode="sampled")


def test_visibility_follows_the_true_field_of_view(run):
    """Visible exactly where the true image lies in the external region |x| <= 0.718 (Eq. 24),
    computed here from the hand forward kinematics and the true camera formula."""
    ext = 0.718
    want = np.array([float(np.linalg.norm(_true_image(_fk(q))) <= ext) for q in run.q])
    np.testing.assert_array_equal(run.visible[:, 0], want)
    assert want[0] == 0.0 and want[-1] == 1.0  # starts outside the view, ends inside it


def test_measurements_are_the_true_camera_plus_noise(run):
    vis = run.visible[:, 0] > 0.5
    truth = np.array([_true_image(_fk(q)) for q in run.q])
    np.testing.assert_allclose(run.x, truth, atol=1e-12)  # x of the diagnostics: true reading
    resid = run.x_meas[vis] - truth[vis]
    assert abs(resid.std() / SIGMA - 1) < 0.05 and abs(resid.mean()) < 5 * SIGMA / math.sqrt(
        resid.size)
    assert np.all(run.x_meas[~vis] == 0)  # nothing is measured while invisible


def test_controller_never_uses_invisible_x(model, run):
    """At every invisible sample the torque is the same whatever x is passed."""
    assert run.metrics["x_used_while_invisible"] == 0
    f = model.functions["controller_measured"]
    hid = np.flatnonzero(run.visible[:, 0] < 0.5)
    assert hid.size > 100
    for k in hid[:: max(1, hid.size // 50)]:
        args = (run.q[k], run.qd[k], run.t[k], run.theta_hat[k])
        a = np.array(f(*args, np.zeros(2), 0.0)[0]).ravel()
        b = np.array(f(*args, _true_image(_fk(run.q[k])), 0.0)[0]).ravel()
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, run.tau[k])
    assert np.all(run.x_active[hid] == 0) and np.all(run.w[hid] == 0)


def test_prediction_equals_a_perfect_sensor(spec_path):
    """A sensor equal to the model's camera, without noise and with visibility off, gives the
    run of the predicted controller."""
    with open(spec_path) as fh:
        data = yaml.safe_load(fh)
    data["simulation"]["sensors"] = {"x": {"visibility": False}}
    data["simulation"]["duration"] = 1.0
    p = os.path.join(os.path.dirname(spec_path), "perfect.yaml")
    with open(p, "w") as fh:
        yaml.safe_dump(data, fh)
    m2 = build(load_spec(p))
    a = simulate(m2, backend="symbolic", mode="sampled")
    data["simulation"].pop("sensors")
    with open(p, "w") as fh:
        yaml.safe_dump(data, fh)
    c = simulate(build(load_spec(p)), backend="symbolic", mode="sampled")
    np.testing.assert_allclose(a.tau, c.tau, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.q, c.q, rtol=1e-9, atol=1e-12)


def test_visibility_metrics(run):
    """The visibility metrics against the flags recorded in the run."""
    m, vis, t = run.metrics, run.visible[:, 0] > 0.5, run.t
    k = int(np.argmax(vis))
    assert m["time_first_visible"] == t[k]
    assert m["visibility_switches"] == int(np.count_nonzero(vis[1:] != vis[:-1]))
    assert m["time_invisible"] == pytest.approx(np.count_nonzero(~vis) / 1000.0)
    assert m["time_hidden_after_first_visible"] == pytest.approx(
        np.count_nonzero(~vis[k:]) / 1000.0, abs=1e-12)
    # the largest per-sample torque change within 50 samples of any switch, from the torques
    dtau = np.max(np.abs(np.diff(run.tau, axis=0)), axis=1)
    near = [j for j in range(dtau.size)
            if any(abs(j - sw) <= 50 for sw in np.flatnonzero(vis[1:] != vis[:-1]))]
    assert m["torque_max_jump_at_visibility_switch"] == dtau[near].max()
