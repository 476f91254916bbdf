"""Acceptance of the Sec. 5.2 experiment (the paper, Sec. 5.2; README) on the committed spec.

One sampled run at 1 kHz with the generated C controller (``controller_measured``: the true PSD
camera, visibility from the true image, 1 mV noise). The regions are re-evaluated here with the
paper's printed numbers and the images recomputed by hand (planar two-link kinematics, the affine
camera formula), independently of the model's functions.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.run.backends import load_backend
from regfb_codegen.run.simulation import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC = os.path.join(ROOT, "specs", "paper_5_2_field_of_view.yaml")
GEN = os.path.join(ROOT, "generated", "paper_5_2_field_of_view")

# Sec. 5.2 as printed in the paper (docs/theory.md) and the SCARA of Sec. 5.1
L = 0.3609
X_E1, A_E1, N_E1, KAPPA_E1 = np.array([-0.22, 0.55]), 1.85, 10, 0.81
X_I11, B_I11, N_I11 = np.array([-0.22, 1.75]), np.array([1.12, 0.2]), 2
P_R1, P_START = np.array([-0.42, 0.13]), np.array([-0.10, 0.61])
X_C = X_E1
TASK_LO, TASK_UP, K_T1 = np.array([-1.72, -1.45]), np.array([1.78, 2.25]), 0.1
OMEGA, RADIUS = 0.4, 0.7


def tip(q):
    """Tip of the two-link arm, rows of q -> rows of p."""
    q = np.atleast_2d(q)
    return np.column_stack([L * np.cos(q[:, 0]) + L * np.cos(q[:, 0] + q[:, 1]),
                            L * np.sin(q[:, 0]) + L * np.sin(q[:, 0] + q[:, 1])])


def affine(cam, p):
    """x = diag(scale) Rot(rotation) p + offset, rows of p."""
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    K = np.diag(cam.scale) @ np.array([[c, -s], [s, c]])
    return np.atleast_2d(p) @ K.T + np.asarray(cam.offset)


def f_view(x):
    """Eq. (22): the field of view is f_E1 <= 0."""
    return np.sum(((np.atleast_2d(x) - X_E1) / A_E1) ** N_E1, axis=1) - 1


def f_occlusion(x):
    """Eq. (23): the occluded area is f_I11 < 0."""
    return np.sum(((np.atleast_2d(x) - X_I11) / B_I11) ** N_I11, axis=1) - 1


def f_task(x, x_d):
    """Eq. (27) with the printed per-side boundaries."""
    x = np.atleast_2d(x)
    xb = np.where(x <= x_d, TASK_LO, TASK_UP)
    return np.sum((x - x_d) ** 2 / (xb - x_d) ** 2, axis=1) - 1


@pytest.fixture(scope="module")
def model():
    return build(load_spec(SPEC))


@pytest.fixture(scope="module")
def run(model):
    return simulate(model, backend="c", mode="sampled", generated_dir=GEN)


@pytest.fixture(scope="module")
def image(model, run):
    """The true camera's image of the tip at every sample, by hand."""
    return affine(model.spec.simulation.sensor_x.camera, tip(run.q))


def test_camera_choice(model):
    cam = model.spec.x.camera
    np.testing.assert_allclose(affine(cam, P_R1)[0], X_E1, atol=1e-12)  # box centre -> view centre
    for c in (cam, model.spec.simulation.sensor_x.camera):
        assert f_view(affine(c, P_START))[0] > 10  # the start is outside the view
    corners = np.array([[-0.48, 0.06], [-0.36, 0.06], [-0.36, 0.19], [-0.48, 0.19]])
    reference = np.sum(((affine(cam, corners) - X_E1) / (KAPPA_E1 * A_E1)) ** N_E1, axis=1) - 1
    assert np.all(reference < -0.99)  # the box lies deep inside the reference region (34)
    # the image circle is a circle of radius 0.7 V / 5 V/m around p_r1, inside the reach
    r = RADIUS / cam.scale[0]
    assert np.linalg.norm(P_R1) + r < 2 * L and np.linalg.norm(P_R1) - r > 0.25
    # the occlusion lies between the start and the box: its centre on the table is farther up
    # than the box top and below the start
    centre = np.linalg.solve(np.diag(cam.scale) @ np.array(
        [[math.cos(cam.rotation), -math.sin(cam.rotation)],
         [math.sin(cam.rotation), math.cos(cam.rotation)]]), X_I11 - np.asarray(cam.offset))
    assert 0.19 < centre[1] < P_START[1]


def test_starts_outside_the_view(run, image):
    assert run.metrics["success"], run.metrics["message"]
    np.testing.assert_allclose(tip(run.q[0])[0], P_START, atol=1e-12)
    np.testing.assert_allclose(run.x, image, atol=1e-12)  # the harness reads the true camera
    assert f_view(image[0])[0] > 10  # measured 24.5 (true camera)
    assert run.visible[0, 0] == 0.0


def test_r_feedback_only_before_entry(run, image):
    inside = f_view(image) <= 0
    k = int(np.argmax(inside))
    assert 0.2 < run.t[k] < 2.0  # measured 0.522 s
    assert run.metrics["time_first_visible"] == pytest.approx(run.t[k])
    assert np.all(run.r_active[:k] == 1.0)
    assert np.all(run.x_active[:k] == 0.0) and np.all(run.w[:k] == 0.0)
    assert run.x_active[k] == 1.0  # the field-of-view potential (35) acts from the first sample


def test_enters_the_view_smoothly(run, image):
    """P_E1 (Eq. 35) has zero slope on f_E1 = 0 and the entry point lies outside the task region,
    so switching the measurement on does not step the torque."""
    k = int(np.argmax(f_view(image) <= 0))
    assert f_task(image[k], X_C)[0] > 0
    win = (run.t > run.t[k] - 0.1) & (run.t < run.t[k] + 0.1)
    jumps = np.abs(np.diff(run.tau[win], axis=0)).max()
    assert jumps < 0.01  # N m per 1 ms sample; measured 7.0e-4


def test_passes_the_occlusion_on_cartesian_feedback(run, image):
    occluded = f_occlusion(image) < 0
    assert occluded.sum() >= 100  # >= 0.1 s inside; measured 189 samples, f_I11 down to -0.52
    assert f_occlusion(image).min() < -0.3
    assert np.all(f_view(image[occluded]) < 0)  # hidden by the occlusion, not by the view's edge
    assert np.all(run.visible[occluded, 0] == 0.0)
    assert np.all(run.x_active[occluded] == 0.0) and np.all(run.w[occluded] == 0.0)
    assert np.all(run.r_active[occluded] == 1.0)  # the box potential (15) carries it through
    last = np.flatnonzero(occluded)[-1]
    assert run.t[last] < 3.0
    assert np.all(run.visible[last + 1:, 0] == 1.0)  # never hidden again
    assert run.metrics["time_all_visible_from"] == pytest.approx(run.t[last + 1])


def test_tracks_the_image_circle(run, image):
    m = run.metrics
    assert m["tracking_error_max_last_period"] <= 0.005  # the 5 mV acceptance target; measured 2.2 mV
    period = 2 * math.pi / OMEGA
    last = run.t >= run.t[-1] - period - 1e-9
    t = run.t[last]
    x_d = X_C + RADIUS * np.column_stack([np.cos(OMEGA * t), np.sin(OMEGA * t)])  # w = 1
    np.testing.assert_allclose(run.x_d[last], x_d, atol=1e-12)
    err = np.linalg.norm(image[last] - x_d, axis=1)
    assert err.max() == pytest.approx(m["tracking_error_max_last_period"], rel=1e-9)


def test_no_feature_used_while_invisible(run, image):
    assert run.metrics["x_used_while_invisible"] == 0
    visible = (f_view(image) <= 0) & (f_occlusion(image) >= 0)
    np.testing.assert_array_equal(run.visible[:, 0] == 1.0, visible)
    assert np.all(run.de_x[~visible] == 0.0) and np.all(run.w[~visible] == 0.0)


def test_torques_finite_and_bounded(run):
    assert np.all(np.isfinite(run.tau)) and np.all(np.isfinite(run.theta_hat))
    assert np.abs(run.tau).max() < 10.0  # N m; measured 3.5


def test_generated_camera_map_is_the_hand_formula(model):
    rng = np.random.default_rng(52)
    c = load_backend(model, "c", GEN)
    cam = model.spec.x.camera
    th = np.asarray(model.theta_hat0)
    for q in rng.uniform(-math.pi, math.pi, size=(50, 2)):
        x = np.asarray(c.diagnostics(q, np.zeros(2), 0.0, th, th)[0], dtype=float).ravel()
        np.testing.assert_allclose(x, affine(cam, tip(q))[0], atol=1e-12)
    # J_x against central differences of the hand formula
    kin = model["kinematics"]
    for q in rng.uniform(-math.pi, math.pi, size=(5, 2)):
        J = np.asarray(kin(q)[1])
        h = 1e-6
        fd = np.column_stack([(affine(cam, tip(q + h * e)) - affine(cam, tip(q - h * e)))[0] / (2 * h)
                              for e in np.eye(2)])
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_task_region_reaches_beyond_the_view(model):
    """The printed task region is not inside the printed field of view: at x_d = x_c (w = 0 near
    the view's edge) it reaches 0.15 V beyond it on the right and at the bottom, where P_T still
    has a gradient (Eq. 45) that the camera cannot deliver; on the view's edge that gradient is
    tiny, so the visibility flag cuts only a small step."""
    assert f_view(np.array([TASK_UP[0], X_C[1]]))[0] == pytest.approx((2.0 / 1.85) ** 10 - 1)
    assert f_view(np.array([X_C[0], TASK_LO[1]]))[0] > 0
    edge = np.array([X_E1[0] + A_E1, X_E1[1]])  # on f_E1 = 0
    f = f_task(edge, X_C)[0]
    assert f == pytest.approx((1.85 / 2.0) ** 2 - 1)  # -0.144: inside the task region
    grad = -K_T1 * f**3 * np.array([2 * (edge[0] - X_C[0]) / (TASK_UP[0] - X_C[0]) ** 2, 0.0])
    de = np.asarray(model["potential_x"](edge, X_C)[1]).ravel()  # P_I11 = 1 there, dP_E = 0
    np.testing.assert_allclose(de, grad, rtol=1e-9, atol=1e-15)
    assert 1e-4 < np.linalg.norm(de) < 1e-3  # 1/V


def test_figure(model, run, tmp_path):
    from regfb_codegen.tools.plotting import (
        plot_result,
        r_region_curves,
        r_to_x_plane,
        x_to_r_plane,
    )

    png = tmp_path / "fig8.png"
    plot_result(run, model, str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    corners = np.array([[-0.48, 0.06], [-0.36, 0.19]])
    np.testing.assert_allclose(r_to_x_plane(model)(corners), affine(model.spec.x.camera, corners),
                               atol=1e-12)
    np.testing.assert_allclose(x_to_r_plane(model)(r_to_x_plane(model)(corners)), corners,
                               atol=1e-12)
    curves = {lab: pts for lab, pts, _ in r_region_curves(model) if lab}
    view = curves["$f_E=0$ (image in r)"]
    np.testing.assert_allclose(f_view(affine(model.spec.x.camera, view)), 0.0, atol=1e-9)
