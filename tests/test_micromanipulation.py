"""Micromanipulation with two cameras (Sec. 3.1.3, Eqs. 16-17) on the committed spec.

x is the image of the tool point in a microscope (Eq. 16, an affine camera: telecentric optics),
r its image in a wide-field camera (Eq. 17, a pinhole camera). The camera maps, the matching of
the wide-camera region to the microscope's field and the start are checked against formulas
written out here from the camera definitions (not regfb's ``taskspace``); the closed loop runs
with the generated C controller, sampled at 1 kHz, fed by true cameras that differ from the
model's, with pixel noise (``simulation.sensors``). A noise-free run of the same spec shows the
intrinsic smoothness of the switch from wide-camera to microscope feedback.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import yaml

from regfb_codegen import build, load_backend, load_spec
from regfb_codegen.checks.lint import lint
from regfb_codegen.core.expr import parse_expression
from regfb_codegen.run.simulation import simulate
from regfb_codegen.testing import compare_with_symbolic, sample_inputs

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC = os.path.join(ROOT, "specs", "micromanipulation.yaml")
GEN = os.path.join(ROOT, "generated", "micromanipulation")
Q_STAR = (0.4, math.pi / 2)  # the work configuration the cameras are placed around
WIDE_SENSOR = (1024, 768)  # px, the wide camera's sensor (principal point at its centre)
MICRO_SENSOR = (640, 480)  # px


# ---- hand formulas --------------------------------------------------------------------------
def _fk(spec, q):
    """Tool point of the planar 2-link arm: l1 (cos q1, sin q1) + l2 (cos q12, sin q12)."""
    l1, l2 = (lk.length for lk in spec.robot.links)
    return np.array([l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
                     l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1])])


def _ik(spec, p):
    """The elbow-left (q2 > 0) configuration with the tool at p."""
    l1, l2 = (lk.length for lk in spec.robot.links)
    c2 = (p[0] ** 2 + p[1] ** 2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = math.acos(c2)
    return np.array([math.atan2(p[1], p[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2)),
                     q2])


def _affine(cam, p):
    """Microscope: u = s_u (cos th p_x - sin th p_y) + o_u, v = s_v (sin th p_x + cos th p_y) + o_v."""
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    return np.array([cam.scale[0] * (c * p[0] - s * p[1]) + cam.offset[0],
                     cam.scale[1] * (s * p[0] + c * p[1]) + cam.offset[1]])


def _affine_inverse(cam, x):
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    a, b = (x[0] - cam.offset[0]) / cam.scale[0], (x[1] - cam.offset[1]) / cam.scale[1]
    return np.array([c * a + s * b, -s * a + c * b])


def _rot(roll, pitch, yaw):
    """Rz(yaw) Ry(pitch) Rx(roll), written out."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _pinhole(cam, p):
    """Wide camera: p_c = R' (p - o) for p in the plane z = 0, u = f_x X/Z + c_x, v = f_y Y/Z + c_y."""
    pc = _rot(*cam.rpy).T @ (np.array([p[0], p[1], 0.0]) - np.array(cam.position))
    return np.array([cam.focal[0] * pc[0] / pc[2] + cam.principal[0],
                     cam.focal[1] * pc[1] / pc[2] + cam.principal[1]])


def _pinhole_inverse(cam, x):
    """The point of the plane z = 0 seen at pixel x: the viewing ray meets the plane."""
    ray = _rot(*cam.rpy) @ np.array([(x[0] - cam.principal[0]) / cam.focal[0],
                                     (x[1] - cam.principal[1]) / cam.focal[1], 1.0])
    o = np.array(cam.position)
    return (o - o[2] / ray[2] * ray)[:2]


def _rho(ext, x):
    """Normalised radius in the microscope's field: sqrt(f_E + 1) of Eq. (22) (order 2)."""
    return math.hypot((x[0] - ext.center[0]) / ext.semi_axes[0],
                      (x[1] - ext.center[1]) / ext.semi_axes[1])


def _h(spec):
    """The wide-camera region function h(r) of the spec (r-feedback where h >= 0)."""
    e = parse_expression(spec.reaching[0].expression, ["r1", "r2"])
    return lambda r: e.evaluate({"r1": float(r[0]), "r2": float(r[1])})


def _jump_ratio(d, k, span=20):
    """|tau_{k+1} - tau_k| at sample k over the median of the same on either side (k +- span)."""
    return d[k] / np.median(np.r_[d[k - span:k - 1], d[k + 2:k + span]])


# ---- fixtures -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def spec():
    return load_spec(SPEC)


@pytest.fixture(scope="module")
def model(spec):
    return build(spec)


@pytest.fixture(scope="module")
def run(model):
    """The spec as committed: generated C, sampled at 1 kHz, true cameras, 0.1 px noise."""
    return simulate(model, backend="c", mode="sampled", generated_dir=GEN)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The same with noise-free sensors, through the switch and onto the circle (12 s)."""
    with open(SPEC) as fh:
        data = yaml.safe_load(fh)
    for sym in ("x", "r"):
        data["simulation"]["sensors"][sym]["noise"] = 0.0
    data["simulation"]["duration"] = 12.0
    path = tmp_path_factory.mktemp("micro") / "clean.yaml"
    path.write_text(yaml.safe_dump(data))
    return simulate(build(load_spec(str(path))), backend="symbolic", mode="sampled")


def _switch(res):
    """(first sample with x-feedback, first sample after which r-feedback stays off)."""
    k_on = int(np.flatnonzero(res.x_active > 0.5)[0])
    k_off = int(np.flatnonzero(res.r_active > 0.5)[-1]) + 1
    return k_on, k_off


# ---- cameras --------------------------------------------------------------------------------
def test_camera_maps_are_the_hand_formulas(spec, model):
    """x(q), r(q) of the model equal the microscope and wide-camera formulas at random q, and
    J_x, J_r equal central differences of those formulas."""
    rng = np.random.default_rng(3)
    kin = model.functions["kinematics"]
    qs = np.vstack([np.array(Q_STAR) + rng.uniform(-0.3, 0.3, (40, 2)),
                    rng.uniform(-math.pi, math.pi, (40, 2))])
    h = 1e-7
    for q in qs:
        x, J_x, r, J_r = (np.array(v) for v in kin(q))
        p = _fk(spec, q)
        np.testing.assert_allclose(x.ravel(), _affine(spec.x.camera, p), rtol=1e-12, atol=1e-8)
        np.testing.assert_allclose(r.ravel(), _pinhole(spec.r.camera, p), rtol=1e-12, atol=1e-9)
        for J, cam_map in ((J_x, lambda qq: _affine(spec.x.camera, _fk(spec, qq))),
                           (J_r, lambda qq: _pinhole(spec.r.camera, _fk(spec, qq)))):
            fd = np.column_stack([(cam_map(q + h * e) - cam_map(q - h * e)) / (2 * h)
                                  for e in np.eye(2)])
            np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_camera_scales(spec):
    """2 um/px microscope and 0.05 mm/px wide camera at the work point: ratio 25; fields
    1.28 x 0.96 mm and 51 x 38 mm."""
    p = _fk(spec, Q_STAR)
    d = 1e-6
    for cam, f, um_per_px in ((spec.x.camera, _affine, 2.0), (spec.r.camera, _pinhole, 50.0)):
        J = np.column_stack([(f(cam, p + d * e) - f(cam, p - d * e)) / (2 * d) for e in np.eye(2)])
        sv = np.linalg.svd(J, compute_uv=False)  # px per metre
        np.testing.assert_allclose(1e6 / sv, um_per_px, rtol=3e-3)
    np.testing.assert_allclose(_affine(spec.x.camera, p), [320, 240], atol=1e-2)  # P* centred


def test_wide_region_is_matched_to_the_microscope_field(spec):
    """Remark 2 through the nominal maps: the boundary h = 0 of the wide-camera region is, in
    the microscope image, 0.6 of the field (so the field's edge has r-feedback and the interior
    is inside the field), and the weight region lies inside the no-r-feedback interior (B.6).
    With the true cameras of the sensors the interior spans 0.54..0.68 of the true field and
    still contains the weight region."""
    h = _h(spec)
    ext = spec.features[0].external
    wide, micro = spec.r.camera, spec.x.camera
    c_r = _pinhole(wide, _fk(spec, Q_STAR))
    angles = np.linspace(0, 2 * math.pi, 181)[:-1]
    # points of h = 0: bisection along rays from the centre of the interior
    bnd = []
    for a in angles:
        u = np.array([math.cos(a), math.sin(a)])
        lo, hi = 0.0, 20.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if h(c_r + mid * u) < 0 else (lo, mid)
        bnd.append(c_r + lo * u)
    rho = np.array([_rho(ext, _affine(micro, _pinhole_inverse(wide, r))) for r in bnd])
    np.testing.assert_allclose(rho, 0.6, rtol=2e-3)
    # the field's edge and the weight region's edge, mapped into the wide image
    ell = np.column_stack([np.cos(angles), np.sin(angles)])
    edge = ext.center + ell * ext.semi_axes
    wedge = ext.center + ell * ext.weight.semi_axes
    assert min(h(_pinhole(wide, _affine_inverse(micro, x))) for x in edge) > 0.5  # log(1/0.6)
    assert max(h(_pinhole(wide, _affine_inverse(micro, x))) for x in wedge) < -0.1
    # the true cameras
    tw, tm = spec.simulation.sensor_r.camera, spec.simulation.sensor_x.camera
    true_rho = []
    for r in bnd:  # the measured r is on the boundary where the true wide camera sees it there
        true_rho.append(_rho(ext, _affine(tm, _pinhole_inverse(tw, r))))
    assert 0.53 < min(true_rho) and max(true_rho) < 0.69
    assert max(h(_pinhole(tw, _affine_inverse(tm, x))) for x in wedge) < 0


def test_task_region_lies_inside_the_field(spec):
    """The boundary f_T = 0 of Eq. (27) around x_d(t) on the circle (w = 1): per quadrant a
    quarter ellipse with semi-axes |x_b - x_d|; inside the field at every t (so no x-feedback
    outside the field, even for the model's prediction), measured max rho 0.885."""
    task, ext = spec.features[0].task, spec.features[0].external
    worst = 0.0
    for t in np.linspace(0, 10, 41):
        x_d = np.array([320 + 30 * math.cos(2 * math.pi * t / 10),
                        240 + 30 * math.sin(2 * math.pi * t / 10)])
        for a in np.linspace(0, 2 * math.pi, 145):
            u = np.array([math.cos(a), math.sin(a)])
            x_b = np.where(u > 0, task.upper, task.lower)
            worst = max(worst, _rho(ext, x_d + np.abs(x_b - x_d) * u))
    assert worst < 0.9


# ---- the run --------------------------------------------------------------------------------
def test_starts_outside_the_microscope_view(spec, run):
    p0 = _fk(spec, spec.simulation.q0)
    ext = spec.features[0].external
    for cam in (spec.x.camera, spec.simulation.sensor_x.camera):  # model and true microscope
        assert _rho(ext, _affine(cam, p0)) > 5  # 2.5 mm outside a 1.28 x 0.96 mm field
    for cam in (spec.r.camera, spec.simulation.sensor_r.camera):  # inside the wide sensor
        r0 = _pinhole(cam, p0)
        assert 0 < r0[0] < WIDE_SENSOR[0] and 0 < r0[1] < WIDE_SENSOR[1]
    np.testing.assert_allclose(np.linalg.norm(p0 - _fk(spec, Q_STAR)), 4.96e-3, rtol=1e-2)
    assert run.visible[0, 0] == 0 and run.r_active[0] == 1 and run.x_active[0] == 0


def test_visibility_is_the_true_microscope_field(spec, run):
    ext = spec.features[0].external
    cam = spec.simulation.sensor_x.camera
    k = np.arange(0, run.t.size, 20)
    want = [float(_rho(ext, _affine(cam, _fk(spec, q))) <= 1) for q in run.q[k]]
    np.testing.assert_array_equal(run.visible[k, 0], want)
    np.testing.assert_allclose(run.x[k], [_affine(cam, _fk(spec, q)) for q in run.q[k]],
                               rtol=1e-12, atol=1e-8)


def test_r_feedback_only_before_the_switch(run):
    """Until the microscope sees the tool: r-feedback alone, no x-feedback, w = 0, nothing
    measured in x; every sample has at least one feedback; r-feedback ends for good."""
    m = run.metrics
    k_vis = int(np.flatnonzero(run.visible[:, 0] > 0.5)[0])
    assert m["x_used_while_invisible"] == 0
    assert np.all(run.r_active[:k_vis] == 1) and np.all(run.x_active[:k_vis] == 0)
    assert np.all(run.w[:k_vis] == 0) and np.all(run.x_meas[:k_vis] == 0)
    assert np.all((run.r_active > 0.5) | (run.x_active > 0.5))
    k_on, k_off = _switch(run)
    assert k_vis <= k_on < k_off and 3.0 < run.t[k_on] < 6.0  # measured 4.554 s, 7.38 s
    assert run.t[k_off] < 10.0 and np.all(run.visible[k_on:, 0] == 1)


def test_converges_to_the_circle(spec, run):
    m = run.metrics
    assert m["success"], m["message"]
    bound = dict(spec.simulation.checks)["tracking_error_max_last_period"]  # 0.5 px
    assert m["tracking_error_max_last_period"] <= bound  # measured 0.131 px
    um_per_px = 1e6 / abs(spec.simulation.sensor_x.camera.scale[0])
    assert m["tracking_error_max_last_period"] * um_per_px <= 1.0  # measured 0.26 um
    last = run.t >= run.t[-1] - spec.features[0].trajectory.period
    assert np.all(run.w[last] == 1)  # x_d on the whole circle
    # the tool, seen by the true microscope, is on the 30 px circle around the field centre
    radius = np.linalg.norm(run.x[last] - np.array([320.0, 240.0]), axis=1)
    assert np.abs(radius - 30).max() < bound


def test_switch_is_smooth(spec, model, run, clean):
    """The torque is continuous across the switch from wide-camera to microscope feedback.

    Noise-free: at the sample where x-feedback starts and where r-feedback ends, the
    per-sample torque change equals that of the neighbouring samples (no step), and over the
    whole overlap it stays below the largest change of the r-only approach (after the start
    transient, 0.2 s), and 1000x below the r-feedback torque a hard switch would drop. With
    noise the switch does not stand out of the noise of the r-only approach."""
    d = np.abs(np.diff(clean.tau, axis=0)).max(axis=1)
    k_on, k_off = _switch(clean)
    for k in (k_on - 1, k_on, k_off - 1, k_off):
        assert 0.5 < _jump_ratio(d, k) < 2.0  # measured 0.96 .. 1.05
    window = d[k_on - 100:k_off + 100].max()  # measured 1.7e-9 N m
    approach = d[200:k_on - 100].max()  # measured 1.8e-8 N m
    assert window < approach
    # the r-feedback part of (54) at the moment x-feedback starts: -(k_p + K_s) alpha_r J_r' de_r
    c = spec.controller
    _, _, _, J_r = (np.array(v) for v in model.functions["kinematics"](clean.q[k_on]))
    de_r = np.array(model.functions["potential_r"](clean.r_meas[k_on])[1]).ravel()
    tau_r = (c.k_p + np.array(c.K_s)) * c.alpha_r * (J_r.T @ de_r)
    assert window < 1e-3 * np.abs(tau_r).max()  # measured tau_r 2.2e-7 N m
    # with noise (the committed spec)
    dn = np.abs(np.diff(run.tau, axis=0)).max(axis=1)
    k_on, k_off = _switch(run)
    assert dn[k_on - 100:k_off + 100].max() <= dn[200:k_on - 100].max()
    assert run.metrics["torque_max_jump"] == pytest.approx(dn[0])  # the largest is the start


# ---- generated code -------------------------------------------------------------------------
def _states(spec, model, count, function, seed):
    """Inputs with the tool spread over the microscope's field, its bands, the weight band and
    the wide-camera band around it (the golden vectors of random q never put it there)."""
    rng = np.random.default_rng(seed)
    ext = spec.features[0].external
    x = ext.center + np.array(ext.semi_axes) * rng.uniform(-1.4, 1.4, (count, 2))
    q = np.array([_ik(spec, _affine_inverse(spec.x.camera, xi)) for xi in x])
    ins = sample_inputs(model, function, count, seed=seed, q=q)
    names = model.functions[function].name_in()
    if "x_meas" in names:  # the image of the tool, pixel noise, visible where it is in the field
        kin = model.functions["kinematics"].map(count)
        x_q, _, r_q, _ = (np.array(v).T for v in kin(q.T))
        ins[names.index("x_meas")] = x_q + 0.1 * rng.standard_normal(x_q.shape)
        ins[names.index("r_meas")] = r_q + 0.1 * rng.standard_normal(r_q.shape)
        ins[names.index("visible")] = np.array([[float(_rho(ext, xi) <= 1)] for xi in x_q])
    return ins


@pytest.mark.parametrize("kind", ["c", "python"])
def test_backends_agree_with_the_symbolic_model(spec, model, kind):
    backend = load_backend(model, kind, generated_dir=GEN)
    for function in ("controller", "controller_measured"):
        ins = _states(spec, model, 400, function, seed=7)
        diag = model.functions["diagnostics"].map(400)
        out = diag(*[ins[0].T, ins[1].T, ins[2].T, ins[3].T,
                     np.tile(np.array(model.theta_true).reshape(-1, 1), 400)])
        names = model.functions["diagnostics"].name_out()
        w, xa, ra = (np.array(out[names.index(k)]).ravel() for k in ("w", "x_active", "r_active"))
        assert (0 < w).sum() > 20 and ((0 < w) & (w < 1)).sum() > 10  # weight band sampled
        assert xa.sum() > 100 and ra.sum() > 100 and (xa * ra).sum() > 20  # and the overlap
        compare_with_symbolic(model, backend, function, inputs=ins).assert_ok(1e-12)


def test_generated_folder_is_fresh(model):
    assert load_backend(model, "c", generated_dir=GEN).stale is False


# ---- lint -----------------------------------------------------------------------------------
def test_lint_findings(model):
    """Over every joint configuration the lint finds J_r singular where r-feedback acts, and an
    equilibrium there: the arm stretched (q2 = 0, tool 14 cm from the base), far outside the
    wide camera's field. Over the joint window of that field every condition holds."""
    full = lint(model, samples=1500, equilibrium_starts=60)
    bad = {f.condition for f in full.findings if f.severity == "violation"}
    assert "conditioning_r" in bad and bad <= {"conditioning_r", "equilibrium"}  # both found
    for f in full.findings:
        if f.severity == "violation":
            q = np.array(f.witness["q"])
            assert abs(math.sin(q[1])) < 1e-3  # a singular J_r
            assert np.linalg.norm(_fk(model.spec, q)) > 0.139
    window = lint(model, samples=1500, equilibrium_starts=60,
                  q_range=[(0.2, 0.95), (0.3, 2.1)])
    assert window.ok, "\n".join(window.lines())
