"""Image task variables (Eq. 13) and several feature points (Eqs. 20-27, 40, 52).

Independent sources: hand-written forward kinematics (planar chain; standard DH with the base
pose), hand-written cameras (``x = diag(s) Rot(theta) p + o``; ``p_c = R^T (p - o)``,
``u = f X/Z + c``), central differences (Richardson, steps 1e-5 and 5e-6) and the closed-form
interaction matrix ``L(p_c) = [[f_x/Z, 0, -f_x X/Z^2], [0, f_y/Z, -f_y Y/Z^2]]``
(:func:`~regfb_codegen.symbolic.taskspace.pinhole_interaction_matrix`) composed with the point Jacobian
rotated into the camera frame, ``J_x = L(p_c) R^T J_p``. For several points, single-point models
built from the same regions are the second implementation: the blocks of x_d, A (Eq. 52),
xd_f, w and Delta eps_x must equal theirs, and P_D of Eq. (40) is their sum.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.spec import Camera, FeaturePoint, Link, Robot, TaskVariable
from regfb_codegen.symbolic.taskspace import (
    camera_project,
    camera_unproject_plane,
    pinhole_interaction_matrix,
    task_map,
)

ROOT = Path(__file__).resolve().parent.parent


# ----------------------------------------------------------------------------- hand-written models
def rpy(r: float, p: float, y: float) -> np.ndarray:
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return Rz @ Ry @ Rx


def planar_point(lengths, q, link: int, tool) -> np.ndarray:
    """End of link ``link`` plus ``tool`` in its frame (x along the link)."""
    p, phi = np.zeros(2), 0.0
    for k in range(link):
        phi += q[k]
        p = p + lengths[k] * np.array([math.cos(phi), math.sin(phi)])
    c, s = math.cos(phi), math.sin(phi)
    return p + np.array([[c, -s], [s, c]]) @ np.asarray(tool)


def planar_point_jacobian(lengths, q, link: int, tool) -> np.ndarray:
    """d p / dq by hand: joint k turns everything beyond it, d p/d q_k = e_z x (p - o_k)."""
    p = planar_point(lengths, q, link, tool)
    J = np.zeros((2, len(q)))
    o, phi = np.zeros(2), 0.0
    for k in range(link):
        d = p - o
        J[:, k] = [-d[1], d[0]]
        phi += q[k]
        o = o + lengths[k] * np.array([math.cos(phi), math.sin(phi)])
    return J


def dh_point(robot: Robot, q, link: int, tool) -> np.ndarray:
    """Standard DH: T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), base pose first."""
    x, y, z, r, p, yw = robot.base
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rpy(r, p, yw), [x, y, z]
    for k in range(link):
        lk = robot.links[k]
        th = q[k] + lk.theta_offset if lk.joint == "revolute" else lk.theta_offset
        d = lk.d if lk.joint == "revolute" else lk.d + q[k]
        ct, st, ca_, sa = math.cos(th), math.sin(th), math.cos(lk.alpha), math.sin(lk.alpha)
        T = T @ np.array([[ct, -st * ca_, st * sa, lk.a * ct], [st, ct * ca_, -ct * sa, lk.a * st],
                          [0, sa, ca_, d], [0, 0, 0, 1]])
    return T[:3, :3] @ np.asarray(tool) + T[:3, 3]


def pinhole(cam: Camera, p) -> tuple[np.ndarray, np.ndarray]:
    p3 = np.append(p, 0.0) if len(p) == 2 else np.asarray(p)
    pc = rpy(*cam.rpy).T @ (p3 - np.array(cam.position))
    return np.array([cam.focal[0] * pc[0] / pc[2] + cam.principal[0],
                     cam.focal[1] * pc[1] / pc[2] + cam.principal[1]]), pc


def affine(cam: Camera, p) -> np.ndarray:
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    return np.diag(cam.scale) @ np.array([[c, -s], [s, c]]) @ np.asarray(p)[:2] + np.array(cam.offset)


def fd(f, q: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """Central differences, Richardson-extrapolated from h and h/2 (truncation O(h^4))."""
    def central(hh):
        cols = []
        for k in range(q.size):
            e = np.zeros_like(q)
            e[k] = hh
            cols.append((f(q + e) - f(q - e)) / (2 * hh))
        return np.stack(cols, axis=1)

    return (4 * central(h / 2) - central(h)) / 3


def kinematics(robot: Robot, tv: TaskVariable) -> ca.Function:
    q = ca.SX.sym("q", robot.n)
    x, J = task_map(robot, tv, q)
    return ca.Function("k", [q], [x, J])


def _num(f, q):
    x, J = f(q)
    return np.array(x).ravel(), np.array(J)


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1e-300, np.max(np.abs(b))))


PLANAR = Robot(kind="planar", gravity=(0.0, 0.0), links=(
    Link(0.4, 1.0, (0.2, 0.0), 0.01), Link(0.3, 1.0, (0.15, 0.0), 0.01),
    Link(0.2, 0.5, (0.1, 0.0), 0.005)))
TILTED = Camera(model="pinhole", focal=(820.0, 790.0), principal=(321.0, 243.0),
                position=(0.15, -0.1, 1.6), rpy=(math.pi - 0.25, 0.2, 0.4))


# ----------------------------------------------------------------------------- pinhole, planar robot
def test_pinhole_image_jacobian_of_a_planar_robot():
    """x of a tool point of link 2 of a 3-link arm, seen by a tilted pinhole camera: the value
    against the hand projection, J_x against central differences and against L(p_c) R^T J_p."""
    tool = (0.05, -0.03)
    tv = TaskVariable(kind="image", points=(FeaturePoint(link=2, tool=tool),), camera=TILTED)
    f = kinematics(PLANAR, tv)
    lengths = [lk.length for lk in PLANAR.links]
    R = rpy(*TILTED.rpy)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, (25, 3)):
        x, J = _num(f, q)
        want, pc = pinhole(TILTED, planar_point(lengths, q, 2, tool))
        assert pc[2] > 0
        assert _rel(x, want) < 1e-13
        assert _rel(J, fd(lambda v: _num(f, v)[0], q)) < 1e-8
        Jp = np.vstack([planar_point_jacobian(lengths, q, 2, tool), np.zeros((1, 3))])
        closed = pinhole_interaction_matrix(TILTED, pc) @ R.T @ Jp
        assert _rel(J, closed) < 1e-12
        assert np.all(J[:, 2] == 0)  # a point of link 2 does not move with q3


# ----------------------------------------------------------------------------- pinhole, DH robot
def test_pinhole_image_jacobian_of_a_dh_robot():
    """The UR5-like arm of specs/dh_6dof_cartesian.yaml (with a base pose), a tool point of link 6
    and the origin of frame 4, seen by a camera 1.6 m in front looking back at the arm."""
    robot = load_spec(str(ROOT / "specs" / "dh_6dof_cartesian.yaml")).robot
    robot = dataclasses.replace(robot, base=(0.05, -0.02, 0.1, 0.02, -0.03, 0.3))
    cam = Camera(model="pinhole", focal=(900.0, 880.0), principal=(320.0, 240.0),
                 position=(1.6, 0.1, 0.4), rpy=(-math.pi / 2 + 0.1, 0.05, math.pi / 2 - 0.1))
    R = rpy(*cam.rpy)
    rng = np.random.default_rng(4)
    for link, tool in ((6, (0.02, -0.03, 0.05)), (4, (0.0, 0.0, 0.0))):
        tv = TaskVariable(kind="image", points=(FeaturePoint(link=link, tool=tool),), camera=cam)
        f = kinematics(robot, tv)
        for q in rng.uniform(-math.pi, math.pi, (15, 6)):
            x, J = _num(f, q)
            p = dh_point(robot, q, link, tool)
            want, pc = pinhole(cam, p)
            assert pc[2] > 0.5
            assert _rel(x, want) < 1e-12
            assert _rel(J, fd(lambda v, f=f: _num(f, v)[0], q)) < 1e-7
            Jp = fd(lambda v, link=link, tool=tool: dh_point(robot, v, link, tool), q)
            assert _rel(J, pinhole_interaction_matrix(cam, pc) @ R.T @ Jp) < 1e-7
            assert np.all(J[:, link:] == 0)


# ----------------------------------------------------------------------------- affine camera
def test_affine_camera_against_its_formula():
    """x = diag(s) Rot(theta) p + o and J_x = diag(s) Rot(theta) J_p, with a flipped axis."""
    cam = Camera(model="affine", scale=(25.0, -31.0), rotation=0.37, offset=(10.2, -3.1), units="V")
    tool = (0.04, 0.02)
    tv = TaskVariable(kind="image", points=(FeaturePoint(link=3, tool=tool),), camera=cam)
    f = kinematics(PLANAR, tv)
    lengths = [lk.length for lk in PLANAR.links]
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    K = np.diag(cam.scale) @ np.array([[c, -s], [s, c]])
    for q in np.random.default_rng(5).uniform(-math.pi, math.pi, (25, 3)):
        x, J = _num(f, q)
        assert _rel(x, affine(cam, planar_point(lengths, q, 3, tool))) < 1e-14
        assert _rel(J, K @ planar_point_jacobian(lengths, q, 3, tool)) < 1e-13
    assert tv.units == "V"


# ----------------------------------------------------------------------------- unprojection
@pytest.mark.parametrize("cam", [
    Camera(model="affine", scale=(25.0, -31.0), rotation=0.37, offset=(10.2, -3.1)),
    TILTED,
], ids=["affine", "pinhole"])
def test_unproject_inverts_project(cam):
    rng = np.random.default_rng(6)
    for p in rng.uniform(-0.8, 0.8, (50, 2)):
        x = np.array(ca.evalf(camera_project(cam, p))).ravel()
        back = camera_unproject_plane(cam, x)
        np.testing.assert_allclose(back[:2], p, atol=1e-12)
        if cam.model == "pinhole":
            assert back.shape == (3,) and abs(back[2]) < 1e-12
            np.testing.assert_allclose(x, pinhole(cam, p)[0], rtol=1e-13)
        else:
            np.testing.assert_allclose(x, affine(cam, p), rtol=1e-13)
    if cam.model == "pinhole":  # another plane: the returned point is on it and images at x
        for x in rng.uniform([50, 50], [600, 450], (20, 2)):
            p = camera_unproject_plane(cam, x, z=0.3)
            assert p[2] == pytest.approx(0.3, abs=1e-12)
            np.testing.assert_allclose(pinhole(cam, p)[0], x, rtol=1e-12)


# ----------------------------------------------------------------------------- several feature points
TWO_POINTS = """name: cam_two_points
robot:
  kind: planar
  gravity: [0.0, -9.81]
  links:
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
task:
  r: {kind: joint}
  x:
    kind: image
    camera: {model: pinhole, focal: [800, 780], principal: [320, 240], position: [0.1, -0.2, 1.5],
             rpy: [3.0, 0.15, 0.3]}
    points: [{link: 2, tool: [0.02, 0.01]}, {link: 4, tool: [0.05, -0.02]}]
potential: {order: 4}
regions:
  reaching:
    external:
      - {kind: joint, joint: 2, center: 0, half_width: 0.3, k_r: 100}
  desired:
    - external:
        - {center: [300, 250], semi_axes: [200, 150], order: 4, kappa: 0.8, k_x: 2,
           weight: {semi_axes: [140, 110], kappa: 0.7}}
      internal:
        - {center: [330, 260], semi_axes: [30, 20], order: 2, kappa: 1.5, k_x: 5, k_c: 0.5,
           weight: {semi_axes: [60, 40], kappa: 0.8}}
      task: {lower: [100, 80], upper: [520, 430], k_T: 1}
    - external:
        - {center: [320, 240], semi_axes: [300, 220], order: 2, kappa: 0.7, k_x: 3,
           weight: {semi_axes: [200, 150], kappa: 0.8}}
      task: {lower: [0, 0], upper: [640, 480], k_T: 2}
trajectory:
  - {constant: [280, 230], varying: ["20*cos(0.5*t)", "20*sin(0.5*t)"], period: 4*pi}
  - {constant: [350, 260], varying: ["40*cos(0.5*t)", "30*sin(0.5*t)"], period: 4*pi}
controller: {k_p: 1.5, alpha_x: 0.7, alpha_r: 1, K_s: [0.01, 0.01, 0.01, 0.01]}
adaptation: {L_d: [0.01]}
simulation: {q0: [0.5, 1.0, 0.5, 0.5], duration: 1, rate_hz: 1000}
"""


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    path = tmp_path_factory.mktemp("cam") / "two.yaml"
    path.write_text(TWO_POINTS)
    spec = load_spec(str(path))
    model = build(spec)
    singles = [build(dataclasses.replace(
        spec, x=dataclasses.replace(spec.x, points=(pt,)), features=(ft,)))
        for pt, ft in zip(spec.x.points, spec.features, strict=True)]
    return spec, model, singles


def _x_samples(spec, count: int, rng) -> np.ndarray:
    """x in and around each feature's regions: uniform over 1.3 times its external region's box,
    plus points near its internal regions."""
    cols = []
    for ft in spec.features:
        c, a = np.array(ft.external.center), np.array(ft.external.semi_axes)
        X = c + 1.3 * a * rng.uniform(-1, 1, (count, 2))
        for k, reg in enumerate(ft.internal):
            X[k::5] = np.array(reg.center) + 1.6 * np.array(reg.semi_axes) * rng.uniform(
                -1, 1, (len(X[k::5]), 2))
        cols.append(X)
    return np.hstack(cols)


def test_the_jacobian_rows_of_a_point_depend_only_on_that_point(two):
    spec, model, singles = two
    kin = model["kinematics"]
    lengths = [lk.length for lk in spec.robot.links]
    R = rpy(*spec.x.camera.rpy)
    for q in np.random.default_rng(7).uniform(-math.pi, math.pi, (20, 4)):
        x, J = np.array(kin(q)[0]).ravel(), np.array(kin(q)[1])
        assert np.all(J[0:2, 2:4] == 0)  # the point of link 2 does not move with q3, q4
        for i, (pt, single) in enumerate(zip(spec.x.points, singles, strict=True)):
            blk = slice(2 * i, 2 * i + 2)
            np.testing.assert_array_equal(J[blk], np.array(single["kinematics"](q)[1]))
            img, pc = pinhole(spec.x.camera, planar_point(lengths, q, pt.link, pt.tool))
            assert _rel(x[blk], img) < 1e-12
            Jp = np.vstack([planar_point_jacobian(lengths, q, pt.link, pt.tool), np.zeros((1, 4))])
            assert _rel(J[blk], pinhole_interaction_matrix(spec.x.camera, pc) @ R.T @ Jp) < 1e-12


def test_desired_and_A_are_block_diagonal_eq_52(two):
    """x_d (49), A and xd_f (51)-(52): the blocks are the single-point models' values and A has
    no coupling between points."""
    spec, model, singles = two
    rng = np.random.default_rng(8)
    X = _x_samples(spec, 300, rng)
    T = rng.uniform(0, 4 * math.pi, 300)
    f = model["desired"]
    nonzero = 0
    for x, t in zip(X, T, strict=True):
        xd, xdn, A, xdf = (np.array(v) for v in f(x, t))
        assert np.all(A[0:2, 2:4] == 0) and np.all(A[2:4, 0:2] == 0)
        for i, single in enumerate(singles):
            blk = slice(2 * i, 2 * i + 2)
            sd, sdn, sA, sdf = (np.array(v) for v in single["desired"](x[blk], t))
            np.testing.assert_array_equal(xd[blk], sd)
            np.testing.assert_array_equal(xdn[blk], sdn)
            np.testing.assert_array_equal(A[blk, blk], sA)
            np.testing.assert_array_equal(xdf[blk], sdf)
            nonzero += int(np.any(sA != 0))
        w = np.array(model["weight"](x)[0]).ravel()
        assert list(w) == [float(np.array(s["weight"](x[2 * i:2 * i + 2])[0])[0, 0])
                           for i, s in enumerate(singles)]
    assert nonzero > 20  # the samples do reach the weight bands


def test_the_potential_of_eq_40_is_the_sum_over_points(two):
    spec, model, singles = two
    rng = np.random.default_rng(9)
    X = _x_samples(spec, 300, rng)
    XD = np.hstack([np.array(ft.trajectory.constant) + rng.uniform(-40, 40, (300, 2))
                    for ft in spec.features])
    for x, xd in zip(X, XD, strict=True):
        P, de = model["potential_x"](x, xd)
        parts = [s["potential_x"](x[2 * i:2 * i + 2], xd[2 * i:2 * i + 2])
                 for i, s in enumerate(singles)]
        assert float(P) == pytest.approx(sum(float(p[0]) for p in parts), rel=1e-13, abs=1e-300)
        np.testing.assert_allclose(np.array(de).ravel(),
                                   np.concatenate([np.array(p[1]).ravel() for p in parts]),
                                   rtol=1e-13, atol=0)
    # and the gradient is Eq. (41): central differences of P_D in x (x_d held), at the samples
    # with the largest regional error of each point
    for i in range(2):
        k = int(np.argmax([np.linalg.norm(np.array(model["potential_x"](a, b)[1]).ravel()
                                          [2 * i:2 * i + 2]) for a, b in zip(X, XD, strict=True)]))
        _check_gradient(model, spec, X[k], XD[k])


def _check_gradient(model, spec, x, xd):
    g = fd(lambda v: np.array([float(model["potential_x"](v, xd)[0])]), x, h=1e-3)[0]
    de = np.array(model["potential_x"](x, xd)[1]).ravel()
    kp, ax = spec.controller.k_p, spec.controller.alpha_x
    assert np.abs(g).max() > 0
    np.testing.assert_allclose(g, kp * ax * de, rtol=1e-6, atol=1e-9 * np.abs(g).max())
