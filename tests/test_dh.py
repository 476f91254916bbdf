"""Spatial serial chains in standard Denavit-Hartenberg parameters (robot.kind: dh).

The kinematics are checked against homogeneous transforms written here in NumPy, the dynamics
against an independent NumPy model (M from the COM Jacobians, g from the potential energy, C from
the Christoffel symbols of M by finite differences), and a planar arm written as a DH chain
against the planar model.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from regfb_codegen.spec import DHLink, Link, Robot
from regfb_codegen.symbolic import robot as R


# ------------------------------------------------------------------------------ independent model
def _np_dh(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha) as one homogeneous transform."""
    rz = np.eye(4)
    rz[:2, :2] = [[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]]
    tz = np.eye(4)
    tz[2, 3] = d
    tx = np.eye(4)
    tx[0, 3] = a
    rx = np.eye(4)
    rx[1:3, 1:3] = [[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]]
    return rz @ tz @ tx @ rx


def _np_base(base) -> np.ndarray:
    x, y, z, roll, pitch, yaw = base

    def rot(axis: int, ang: float) -> np.ndarray:
        c, s = math.cos(ang), math.sin(ang)
        i, j = (axis + 1) % 3, (axis + 2) % 3  # cyclic: Ry has +s at [0, 2]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m

    T = np.eye(4)
    T[:3, :3] = rot(2, yaw) @ rot(1, pitch) @ rot(0, roll)
    T[:3, 3] = (x, y, z)
    return T


def np_frames(robot: Robot, q: np.ndarray) -> list[np.ndarray]:
    T = _np_base(robot.base)
    out = [T]
    for lk, qi in zip(robot.links, q, strict=True):
        if lk.joint == "revolute":
            T = T @ _np_dh(lk.a, lk.alpha, lk.d, qi + lk.theta_offset)
        else:
            T = T @ _np_dh(lk.a, lk.alpha, lk.d + qi, lk.theta_offset)
        out.append(T)
    return out


def np_mass_matrix(robot: Robot, q: np.ndarray) -> np.ndarray:
    """M = sum m J_c' J_c + J_w' R I_c R' J_w (COM form) with the geometric Jacobians:
    column j of J_c is z_j x (p_c - o_j) (revolute) or z_j (prismatic), z_j, o_j of frame j."""
    n = robot.n
    fr = np_frames(robot, q)
    M = np.zeros((n, n))
    for i, lk in enumerate(robot.links):
        Rw = fr[i + 1][:3, :3]
        pc = Rw @ np.array(lk.com) + fr[i + 1][:3, 3]
        Jc, Jw = np.zeros((3, n)), np.zeros((3, n))
        for j in range(i + 1):
            z, o = fr[j][:3, 2], fr[j][:3, 3]
            if robot.links[j].joint == "revolute":
                Jc[:, j], Jw[:, j] = np.cross(z, pc - o), z
            else:
                Jc[:, j] = z
        ixx, iyy, izz, ixy, ixz, iyz = lk.inertia
        Ic = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        M += lk.mass * Jc.T @ Jc + Jw.T @ Rw @ Ic @ Rw.T @ Jw
    return M


def np_gravity(robot: Robot, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    def U(qq: np.ndarray) -> float:
        out = 0.0
        for i, lk in enumerate(robot.links):
            T = np_frames(robot, qq)[i + 1]
            out -= lk.mass * float(np.dot(robot.gravity, T[:3, :3] @ np.array(lk.com) + T[:3, 3]))
        return out

    return np.array([(U(q + eps * e) - U(q - eps * e)) / (2 * eps) for e in np.eye(robot.n)])


def np_coriolis(robot: Robot, q: np.ndarray, qd: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """Christoffel C_kj = 1/2 sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i."""
    n = robot.n
    dM = [(np_mass_matrix(robot, q + eps * e) - np_mass_matrix(robot, q - eps * e)) / (2 * eps)
          for e in np.eye(n)]
    C = np.zeros((n, n))
    for k in range(n):
        for j in range(n):
            C[k, j] = 0.5 * sum((dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i]
                                for i in range(n))
    return C


# ------------------------------------------------------------------------------ fixtures
def random_dh_robot(rng: np.random.Generator, n: int, prismatic: tuple[int, ...] = ()) -> Robot:
    links = []
    for i in range(n):
        A = rng.normal(size=(3, 3))
        Ic = A @ A.T + 0.2 * np.eye(3)  # positive definite, triangle inequality holds
        links.append(DHLink(
            a=rng.uniform(-0.5, 0.5), alpha=rng.uniform(-math.pi, math.pi),
            d=rng.uniform(-0.3, 0.3), theta_offset=rng.uniform(-1, 1),
            joint="prismatic" if i in prismatic else "revolute", mass=rng.uniform(0.5, 3.0),
            com=tuple(rng.uniform(-0.2, 0.2, 3)),
            inertia=(Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2])))
    return Robot(kind="dh", links=tuple(links), gravity=tuple(rng.normal(0, 5, 3)),
                 base=tuple(rng.uniform(-1, 1, 6)))


UR5_DH = [  # a, alpha, d
    (0.0, math.pi / 2, 0.089159), (-0.425, 0.0, 0.0), (-0.39225, 0.0, 0.0),
    (0.0, math.pi / 2, 0.10915), (0.0, -math.pi / 2, 0.09465), (0.0, 0.0, 0.0823)]


def ur5_robot() -> Robot:
    links = tuple(DHLink(a=a, alpha=al, d=d, theta_offset=0.0, joint="revolute", mass=1.0 + i,
                         com=(0.01 * i, -0.02, 0.03), inertia=(0.01, 0.012, 0.011, 0.001, 0, 0))
                  for i, (a, al, d) in enumerate(UR5_DH))
    return Robot(kind="dh", links=links, gravity=(0.0, 0.0, -9.81))


@pytest.fixture(params=["rnea", "jacobian"])
def formulation(request: pytest.FixtureRequest) -> str:
    return request.param


def _functions(dyn: R.Dynamics) -> dict[str, ca.Function]:
    return {
        "M": ca.Function("M", [dyn.q, dyn.pi], [dyn.M]),
        "C": ca.Function("C", [dyn.q, dyn.qd, dyn.pi], [dyn.C]),
        "g": ca.Function("g", [dyn.q, dyn.pi], [dyn.g]),
        "Y": ca.Function("Y", [dyn.q, dyn.qd, dyn.qd_r, dyn.qdd_r], [dyn.Y]),
    }


# ------------------------------------------------------------------------------ kinematics
@pytest.mark.parametrize("prismatic", [(), (1,), (0, 2)])
def test_dh_frames_match_numpy(prismatic: tuple[int, ...]) -> None:
    rng = np.random.default_rng(10 + len(prismatic))
    rob = random_dh_robot(rng, 4, prismatic)
    q = ca.SX.sym("q", rob.n)
    f = ca.Function("T", [q], R.dh_frames(rob, q))
    tool = tuple(rng.uniform(-0.1, 0.1, 3))
    ftool = ca.Function("p", [q], [R.dh_tool_position(rob, q, tool)])
    for _ in range(10):
        qv = rng.uniform(-math.pi, math.pi, rob.n)
        got = [np.array(T) for T in f(qv)]
        want = np_frames(rob, qv)
        assert len(got) == rob.n + 1
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
        np.testing.assert_allclose(np.array(ftool(qv)).ravel(),
                                   want[-1][:3, :3] @ np.array(tool) + want[-1][:3, 3], atol=1e-12)


def test_ur5_home_pose() -> None:
    """The UR5 DH table at q = 0: the tool flange at (a2 + a3, -(d4 + d6), d1 - d5)."""
    rob = ur5_robot()
    q = ca.SX.sym("q", 6)
    p = np.array(ca.Function("p", [q], [R.dh_tool_position(rob, q)])(np.zeros(6))).ravel()
    np.testing.assert_allclose(p, [-0.425 - 0.39225, -(0.10915 + 0.0823), 0.089159 - 0.09465],
                               atol=1e-12)


def test_jx_against_finite_differences() -> None:
    from regfb_codegen.spec import FeaturePoint as S_FeaturePoint
    from regfb_codegen.spec import TaskVariable
    from regfb_codegen.symbolic.taskspace import task_dimension, task_map

    rng = np.random.default_rng(3)
    rob = random_dh_robot(rng, 6, (4,))
    tv = TaskVariable(kind="cartesian", points=(S_FeaturePoint(link=6, tool=(0.02, -0.03, 0.05)),))
    assert task_dimension(rob, tv) == 3
    q = ca.SX.sym("q", 6)
    x, J = task_map(rob, tv, q)
    assert J.shape == (3, 6)
    fx, fJ = ca.Function("x", [q], [x]), ca.Function("J", [q], [J])
    eps = 1e-6
    for _ in range(5):
        qv = rng.uniform(-math.pi, math.pi, 6)
        fd = np.column_stack([(np.array(fx(qv + eps * e)) - np.array(fx(qv - eps * e))).ravel()
                              / (2 * eps) for e in np.eye(6)])
        np.testing.assert_allclose(np.array(fJ(qv)), fd, atol=1e-8)


# ------------------------------------------------------------------------------ dynamics
@pytest.mark.parametrize("n, prismatic", [(3, (1,)), (6, ())])
def test_dynamics_match_independent_model(formulation: str, n: int, prismatic) -> None:
    rng = np.random.default_rng(20 + n)
    rob = random_dh_robot(rng, n, prismatic)
    f = _functions(R.dh_dynamics(rob, formulation))
    pi = R.dh_standard_parameters(rob.links)
    for _ in range(3):
        q, qd = rng.uniform(-math.pi, math.pi, n), rng.normal(size=n)
        np.testing.assert_allclose(np.array(f["M"](q, pi)), np_mass_matrix(rob, q), atol=1e-8)
        np.testing.assert_allclose(np.array(f["g"](q, pi)).ravel(), np_gravity(rob, q),
                                   atol=1e-7)
        np.testing.assert_allclose(np.array(f["C"](q, qd, pi)), np_coriolis(rob, q, qd),
                                   atol=1e-6)


@pytest.mark.parametrize("n", [3, 6])
def test_regressor_identity_with_gravity(formulation: str, n: int) -> None:
    """Y(q, qd, qd_r, qdd_r) pi = M qdd_r + C(q, qd) qd_r + g, for pi and for the base
    parameters theta = K pi with Y[:, keep]."""
    rng = np.random.default_rng(30 + n)
    rob = random_dh_robot(rng, n, (2,) if n == 3 else ())
    dyn = R.dh_dynamics(rob, formulation)
    f = _functions(dyn)
    keep, K, _ = R.base_parameters(dyn, R.dh_standard_parameter_names(n))
    assert len(keep) < 10 * n  # a fixed base makes some standard parameters unidentifiable
    pi = R.dh_standard_parameters(rob.links)
    theta = K @ pi
    for _ in range(10):
        q, qd, qdr, qddr = (rng.uniform(-math.pi, math.pi, n), *rng.normal(size=(3, n)))
        Y = np.array(f["Y"](q, qd, qdr, qddr))
        want = (np.array(f["M"](q, pi)) @ qddr + np.array(f["C"](q, qd, pi)) @ qdr
                + np.array(f["g"](q, pi)).ravel())
        np.testing.assert_allclose(Y @ pi, want, atol=1e-9)
        np.testing.assert_allclose(Y[:, keep] @ theta, want, atol=1e-8)
        # and against the independent model
        indep = np_mass_matrix(rob, q) @ qddr + np_coriolis(rob, q, qd) @ qdr + np_gravity(rob, q)
        np.testing.assert_allclose(Y @ pi, indep, atol=1e-6)


@pytest.mark.parametrize("n", [3, 6])
def test_mdot_minus_2c_skew_symmetric(formulation: str, n: int) -> None:
    rng = np.random.default_rng(40 + n)
    rob = random_dh_robot(rng, n, (1,) if n == 3 else ())
    dyn = R.dh_dynamics(rob, formulation)
    Mdot = ca.Function("Mdot", [dyn.q, dyn.qd, dyn.pi], [ca.jtimes(dyn.M, dyn.q, dyn.qd)])
    f = _functions(dyn)
    pi = R.dh_standard_parameters(rob.links)
    for _ in range(10):
        q, qd = rng.uniform(-math.pi, math.pi, n), rng.normal(size=n)
        S = np.array(Mdot(q, qd, pi)) - 2 * np.array(f["C"](q, qd, pi))
        np.testing.assert_allclose(S + S.T, 0, atol=1e-10)
        assert np.abs(S).max() > 1e-3  # not trivially zero


def test_formulations_agree() -> None:
    rng = np.random.default_rng(5)
    rob = random_dh_robot(rng, 5, (3,))
    fa, fb = (_functions(R.dh_dynamics(rob, f))["Y"] for f in R.DH_FORMULATIONS)
    for _ in range(5):
        args = (rng.uniform(-math.pi, math.pi, 5), *rng.normal(size=(3, 5)))
        np.testing.assert_allclose(np.array(fa(*args)), np.array(fb(*args)), atol=1e-10)


@pytest.mark.parametrize("gravity", [(0.0, 0.0), (3.0, -9.81)])
def test_planar_arm_as_dh_matches_planar_model(formulation: str, gravity) -> None:
    """A planar 3R chain written as DH (alpha = 0, d = 0, a = l): same M, C, g as the planar
    model. The planar link frame has its origin at joint i, the DH frame i at joint i+1, so the
    COM moves by -l along x; Ixx and Iyy do not act in planar motion."""
    pl = (Link(0.4, 2.0, (0.2, 0.01), 0.05), Link(0.3, 1.2, (0.12, -0.02), 0.02),
          Link(0.25, 0.7, (0.1, 0.0), 0.01))
    planar = Robot(kind="planar", links=pl, gravity=gravity)
    dh = Robot(kind="dh", gravity=(*gravity, 0.0), links=tuple(
        DHLink(a=lk.length, alpha=0.0, d=0.0, theta_offset=0.0, joint="revolute", mass=lk.mass,
               com=(lk.com[0] - lk.length, lk.com[1], 0.0),
               inertia=(0.3 * lk.inertia, 0.7 * lk.inertia, lk.inertia, 0.0, 0.0, 0.0))
        for lk in pl))
    dp, dd = R.planar_dynamics(planar), R.dh_dynamics(dh, formulation)
    fp, fd = _functions(dp), _functions(dd)
    pip, pid = R.standard_parameters(pl), R.dh_standard_parameters(dh.links)
    rng = np.random.default_rng(6)
    for _ in range(10):
        q, qd = rng.uniform(-math.pi, math.pi, 3), rng.normal(size=3)
        np.testing.assert_allclose(np.array(fd["M"](q, pid)), np.array(fp["M"](q, pip)),
                                   atol=1e-12)
        np.testing.assert_allclose(np.array(fd["C"](q, qd, pid)),
                                   np.array(fp["C"](q, qd, pip)), atol=1e-12)
        np.testing.assert_allclose(np.array(fd["g"](q, pid)), np.array(fp["g"](q, pip)),
                                   atol=1e-12)
    q = ca.SX.sym("q", 3)
    pd = ca.Function("p", [q], [R.dh_tool_position(dh, q)[:2]])
    pp = ca.Function("p", [q], [R.tip_position(planar, q)])
    qv = rng.uniform(-math.pi, math.pi, 3)
    np.testing.assert_allclose(np.array(pd(qv)), np.array(pp(qv)), atol=1e-12)


def test_standard_parameters_parallel_axis() -> None:
    lk = DHLink(a=0.1, alpha=0.0, d=0.0, theta_offset=0.0, joint="revolute", mass=2.0,
                com=(0.1, -0.2, 0.3), inertia=(0.01, 0.02, 0.03, 0.001, 0.002, 0.003))
    pi = R.dh_standard_parameters((lk,))
    c = np.array(lk.com)
    np.testing.assert_allclose(pi[:4], [2.0, 0.2, -0.4, 0.6])
    io = np.array([[0.01, 0.001, 0.002], [0.001, 0.02, 0.003], [0.002, 0.003, 0.03]])
    io = io + 2.0 * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(pi[4:], [io[0, 0], io[1, 1], io[2, 2], io[0, 1], io[0, 2],
                                        io[1, 2]])


# ------------------------------------------------------------------------------ spec and controller
DH_SPEC = "specs/dh_6dof_cartesian.yaml"


def _dh_data() -> dict:
    import yaml

    with open(DH_SPEC, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _load(tmp_path, data: dict):
    import yaml

    from regfb_codegen import load_spec

    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return load_spec(str(path))


def test_dh_spec_loads() -> None:
    from regfb_codegen import load_spec

    spec = load_spec(DH_SPEC)
    assert spec.robot.kind == "dh" and spec.robot.n == 6
    assert spec.robot.gravity == (0.0, 0.0, -9.81)
    assert spec.robot.links[0].alpha == pytest.approx(math.pi / 2)
    assert spec.x.kind == "cartesian" and spec.x.tool == (0.0, 0.0, 0.0)
    ft = spec.features[0]
    assert len(ft.external.center) == 3 and len(ft.task.lower) == 3
    assert len(ft.trajectory.varying) == 3
    assert all(len(p.inertia) == 6 for p in spec.simulation.plant)


@pytest.mark.parametrize("key, value, where, text", [
    (("regions", "desired", "external", 0, "center"), [0.0, 0.0],
     "regions.desired.external[0].center", "3-D point"),
    (("regions", "desired", "task", "lower"), [-1, -1], "regions.desired.task.lower", "3-D point"),
    (("trajectory", "varying"), ["0", "0"], "trajectory.varying", "3-D point"),
    (("robot", "gravity"), [0, -9.81], "robot.gravity", "world frame"),
    (("robot", "links", 1, "com"), [0.1, 0], "robot.links[1].com", "link frame"),
    (("robot", "links", 1, "inertia"), [1, 1, 1], "robot.links[1].inertia", "Ixx"),
    (("robot", "links", 1, "inertia"), [1, 1, 3, 0, 0, 0], "robot.links[1].inertia",
     "triangle"),
    (("robot", "links", 1, "joint"), "ball", "robot.links[1].joint", "revolute"),
    (("simulation", "plant", 0, "com"), [0, 0], "simulation.plant[0].com", "link frame"),
    (("task", "x", "tool"), [0, 0], "task.x.tool", "last DH frame"),
])
def test_dh_spec_dimension_errors(tmp_path, key, value, where, text) -> None:
    from regfb_codegen.errors import SpecError

    data = _dh_data()
    node = data
    for k in key[:-1]:
        node = node[k]
    node[key[-1]] = value
    with pytest.raises(SpecError) as exc:
        _load(tmp_path, data)
    assert exc.value.key == where and text in exc.value.message


def test_dh_base_and_prismatic_accepted(tmp_path) -> None:
    data = _dh_data()
    data["robot"]["base"] = {"xyz": [0.1, 0, 0.5], "rpy": [0, 0, "pi/2"]}
    data["robot"]["links"][5]["joint"] = "prismatic"
    data["task"]["x"]["tool"] = [0, 0, 0.05]
    spec = _load(tmp_path, data)
    assert spec.robot.base == pytest.approx((0.1, 0, 0.5, 0, 0, math.pi / 2))
    assert spec.robot.links[5].joint == "prismatic" and spec.x.tool == (0, 0, 0.05)


@pytest.fixture(scope="module")
def dh_model():
    from regfb_codegen import load_spec
    from regfb_codegen.model.build import build

    return build(load_spec(DH_SPEC))


def test_dh_model_shapes_and_pseudo_inverse(dh_model) -> None:
    m = dh_model
    assert (m.n, m.nx, m.nr, m.p) == (6, 3, 6, len(m.theta_names))
    assert len(m.pi_names) == 60 and m.p < 60
    kin = m["kinematics"]
    rng = np.random.default_rng(0)
    q = np.array(m.spec.simulation.q0) + rng.normal(0, 0.3, 6)
    x, J, r, Jr = (np.array(v) for v in kin(q))
    assert J.shape == (3, 6) and np.allclose(Jr, np.eye(6)) and np.allclose(r.ravel(), q)
    rob = m.spec.robot
    np.testing.assert_allclose(x.ravel(), np_frames(rob, q)[-1][:3, 3], atol=1e-12)
    # the controller's J_x^+ is the Moore-Penrose pseudo-inverse: check it through qd_r = J_x^+
    # xd_f where only the feed-forward acts is not separable, so check the building block
    from regfb_codegen.model.build import small_inverse

    Js = ca.SX.sym("J", 3, 6)
    Jp = ca.Function("Jp", [Js], [ca.mtimes(Js.T, small_inverse(ca.mtimes(Js, Js.T)))])
    np.testing.assert_allclose(np.array(Jp(J)), np.linalg.pinv(J), atol=1e-10)


def test_dh_controller_finite_and_matches_dynamics(dh_model) -> None:
    m = dh_model
    rng = np.random.default_rng(1)
    ctl, diag = m["controller"], m["diagnostics"]
    for _ in range(20):
        q = np.array(m.spec.simulation.q0) + rng.normal(0, 1.0, 6)
        qd, t = rng.normal(0, 0.5, 6), rng.uniform(0, 20)
        tau, thd = (np.array(v).ravel() for v in ctl(q, qd, t, m.theta_hat0))
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(thd))
        out = dict(zip(diag.name_out(), diag(q, qd, t, m.theta_hat0, m.theta_true), strict=True))
        assert np.isfinite(float(out["det_B"]))
    # regressor with base parameters reproduces the standard-parameter dynamics (true plant)
    K = np.array(m.base_matrix)
    pi = np.array(m.pi_true)
    q, qd, qdr, qddr = rng.normal(size=(4, 6))
    M, C, g = (np.array(v) for v in m["dynamics"](q, qd, pi))
    Y = np.array(m["regressor"](q, qd, qdr, qddr))
    np.testing.assert_allclose(Y @ (K @ pi), M @ qddr + C @ qdr + g.ravel(), atol=1e-9)


def test_dh_short_closed_loop(dh_model) -> None:
    """2 s sampled at 1 kHz from the start next to the elbow singularity: the arm leaves the
    elbow band on joint feedback and the tool error drops from 0.55 m to centimetres."""
    from regfb_codegen.run.simulation import simulate

    res = simulate(dh_model, backend="symbolic", mode="sampled", duration=2.0)
    d = res.diagnostics
    err = np.linalg.norm(d["x"] - d["x_d"], axis=1)
    assert err[0] > 0.5 and err[-1] < 0.03
    assert np.ravel(d["r_active"])[0] == 1.0 and np.ravel(d["r_active"])[-1] == 0.0
