"""Joint friction and armature (docs/theory.md, "Friction and armature"; docs/spec.md,
``robot.joints`` and ``simulation.plant.joints``).

The regressor with friction columns against a hand computation of the two-link planar
dynamics, the armature ``gear^2 J_rotor`` on the diagonal of ``M`` recovered from the plant by
finite differences, the plant's exact Coulomb ``sign(qd)`` (``sign(0) = 0``), and the key
property: with the friction of the model's form in both plant and regressor, the continuous-time
Lyapunov function (58) of a Sec. 5.1 run never rises and the right side of (59) with the
friction terms matches its rate. Specs without the keys build exactly as before.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from regfb_codegen import build, load_spec
from regfb_codegen.errors import SpecError
from regfb_codegen.run.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "specs" / "paper_5_1_singularity.yaml"

VISCOUS, COULOMB, SMOOTH = 0.1, 0.3, 0.05   # N m s/rad, N m, rad/s
ROTOR, GEAR = 1.0e-5, 50.0                 # kg m^2, ratio: armature 0.025 kg m^2
PLANT_ARMATURE = (0.03, 0.02)              # kg m^2 (the plant's, differs from the model)


def _base() -> dict:
    return yaml.safe_load(BASE.read_text(encoding="utf-8"))


def _write(tmp_path: Path, d: dict, name: str = "friction.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    return p


def friction_spec(*, plant_smooth: bool = True, gravity: tuple[float, float] = (0.0, 0.0)) -> dict:
    """The Sec. 5.1 spec with modelled viscous and (smooth) Coulomb friction and armature on
    both joints; the plant has the same friction, of the same smooth form when
    ``plant_smooth`` (else the exact sign), and its own armature."""
    d = _base()
    d["robot"]["gravity"] = list(gravity)
    d["robot"]["joints"] = [{"viscous": VISCOUS, "coulomb": COULOMB, "coulomb_smoothing": SMOOTH,
                             "rotor_inertia": ROTOR, "gear": GEAR} for _ in range(2)]
    joints = []
    for a in PLANT_ARMATURE:
        j = {"viscous": VISCOUS, "coulomb": COULOMB, "armature": a}
        if plant_smooth:
            j["coulomb_smoothing"] = SMOOTH
        joints.append(j)
    d["simulation"]["plant"] = {"links": d["simulation"]["plant"], "joints": joints}
    return d


@pytest.fixture(scope="module")
def gravity_model(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("friction")
    return build(load_spec(_write(tmp, friction_spec(plant_smooth=False, gravity=(0.0, -9.81)))))


def _hand(pi: dict[str, float], l1: float, q: np.ndarray, qd: np.ndarray, grav: float):
    """M (with armature), C (Christoffel form) and g of the two-link planar arm by hand."""
    a = pi["m2*cx2"] * np.cos(q[1]) - pi["m2*cy2"] * np.sin(q[1])
    h = l1 * (pi["m2*cx2"] * np.sin(q[1]) + pi["m2*cy2"] * np.cos(q[1]))
    M = np.array([
        [pi["IO1"] + pi["IO2"] + pi["m2"] * l1**2 + 2 * l1 * a + pi["armature1"],
         pi["IO2"] + l1 * a],
        [pi["IO2"] + l1 * a, pi["IO2"] + pi["armature2"]],
    ])
    C = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    q12 = q[0] + q[1]
    g2 = grav * (pi["m2*cx2"] * np.cos(q12) - pi["m2*cy2"] * np.sin(q12))
    g1 = grav * (pi["m1*cx1"] * np.cos(q[0]) - pi["m1*cy1"] * np.sin(q[0])
                 + pi["m2"] * l1 * np.cos(q[0])) + g2
    return M, C, np.array([g1, g2])


def _pi(model, which: str) -> dict[str, float]:
    vals = model.pi_true if which == "true" else None
    assert vals is not None
    return dict(zip(model.pi_names, vals, strict=True))


def test_regressor_identity(gravity_model) -> None:
    """``Y(q, qd, qd_r, qdd_r) theta = M qdd_r + C qd_r + g + F_v qd_r + F_c tanh(qd_r / v_s)``."""
    m = gravity_model
    theta = np.array(m.theta_true)
    pi = _pi(m, "true")
    l1 = m.spec.robot.planar_links[0].length
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, qd, qd_r, qdd_r = (rng.uniform(-2, 2, 2) for _ in range(4))
        Y = np.array(m["regressor"](q, qd, qd_r, qdd_r))
        M, C, g = _hand(pi, l1, q, qd, 9.81)
        fric = np.array([pi[f"viscous{i + 1}"] * qd_r[i]
                         + pi[f"coulomb{i + 1}"] * np.tanh(qd_r[i] / SMOOTH) for i in range(2)])
        want = M @ qdd_r + C @ qd_r + g + fric
        np.testing.assert_allclose(Y @ theta, want, rtol=1e-12, atol=1e-12)
    # the friction parameters are base parameters of their own, adapted by (55)
    for name in ("viscous1", "viscous2", "coulomb1", "coulomb2"):
        assert name in m.theta_names
    # theta_hat(0): the model's nominal values (armature gear^2 J_rotor, friction of robot.joints)
    th0 = dict(zip(m.theta_names, m.theta_hat0, strict=True))
    assert th0["viscous1"] == VISCOUS and th0["coulomb2"] == COULOMB
    assert th0["armature2"] == pytest.approx(GEAR**2 * ROTOR, rel=1e-15)


def test_armature_on_the_diagonal_of_M(gravity_model) -> None:
    """The plant's ``M``, from finite differences of ``qdd(tau)``, is the rigid ``M`` plus
    ``diag(armature)``, and the model's ``dynamics`` adds ``gear^2 J_rotor``."""
    m = gravity_model
    pi_true = np.array(m.pi_true)
    pi = _pi(m, "true")
    assert (pi["armature1"], pi["armature2"]) == PLANT_ARMATURE
    l1 = m.spec.robot.planar_links[0].length
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, qd = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        tau = rng.uniform(-1, 1, 2)
        f0 = np.array(m["plant"](q, qd, tau, pi_true)).ravel()
        h = 1e-3  # qdd is affine in tau: the difference quotient is exact up to rounding
        Minv = np.column_stack([
            (np.array(m["plant"](q, qd, tau + h * e, pi_true)).ravel() - f0) / h
            for e in np.eye(2)])
        M_hand, _, _ = _hand(pi, l1, q, qd, 9.81)
        np.testing.assert_allclose(np.linalg.inv(Minv), M_hand, rtol=1e-9)
        pi_rigid = dict(pi, armature1=0.0, armature2=0.0)
        np.testing.assert_allclose(
            M_hand - _hand(pi_rigid, l1, q, qd, 9.81)[0], np.diag(PLANT_ARMATURE), atol=1e-15)
    # the model's armature: gear^2 J_rotor at the nominal parameters
    pi_nom = np.array(m.pi_true)
    names = list(m.pi_names)
    pi_nom[names.index("armature1")] = pi_nom[names.index("armature2")] = 0.0
    q, qd = np.array([0.3, -1.1]), np.array([0.2, 0.4])
    M0 = np.array(m["dynamics"](q, qd, pi_nom)[0])
    pi_nom[names.index("armature1")] = pi_nom[names.index("armature2")] = GEAR**2 * ROTOR
    M1 = np.array(m["dynamics"](q, qd, pi_nom)[0])
    np.testing.assert_allclose(M1 - M0, np.diag([GEAR**2 * ROTOR] * 2), atol=1e-15)


def test_plant_exact_coulomb(gravity_model) -> None:
    """The plant's friction is ``F_v qd + F_c sign(qd)``, the exact sign with ``sign(0) = 0``."""
    m = gravity_model
    pi_true = np.array(m.pi_true)
    pi = _pi(m, "true")
    l1 = m.spec.robot.planar_links[0].length
    rng = np.random.default_rng(11)
    cases = [rng.uniform(-2, 2, 2) for _ in range(20)]
    cases += [np.array([0.0, 0.7]), np.array([-1e-9, 0.0]), np.zeros(2)]
    for qd in cases:
        q, tau = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        M, C, g = _hand(pi, l1, q, qd, 9.81)
        fric = VISCOUS * qd + COULOMB * np.sign(qd)
        want = np.linalg.solve(M, tau - C @ qd - g - fric)
        got = np.array(m["plant"](q, qd, tau, pi_true)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def friction_run(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("friction_run")
    model = build(load_spec(_write(tmp, friction_spec(plant_smooth=True))))
    return model, simulate(model, backend="symbolic", mode="continuous")


def test_lyapunov_never_rises_with_friction(friction_run) -> None:
    """With the model's friction form in the plant, ``V`` (58) never rises over the Sec. 5.1
    run (continuous time) and its rate is the right side of (59) with the friction terms."""
    model, res = friction_run
    mt = res.metrics
    assert mt["success"], mt["message"]
    assert mt["duration"] == pytest.approx(model.spec.simulation.duration)
    V = np.asarray(res.diagnostics["V"]).ravel()
    assert mt["lyapunov_max_increase"] <= 1e-6
    assert mt["vdot_max"] <= 0.0
    # the friction terms of Vdot matter here: without them the rate would not match
    assert mt["lyapunov_rate_mismatch"] <= 1e-6 * V[0]
    # measured for the report (gains tuned for a frictionless plant: poor tracking)
    print(f"\nfriction run: V {V[0]:.6g} -> {V[-1]:.6g}, max rel rise "
          f"{mt['lyapunov_max_increase']:.3g}, rate mismatch {mt['lyapunov_rate_mismatch']:.3g}, "
          f"tracking error final {mt['tracking_error_final']:.4g} m")


def test_vdot_friction_terms_needed(friction_run) -> None:
    """The right side of (59) without the friction terms misses the rate of ``V`` by far more
    than with them (so the diagnostic's friction terms are checked, not decorative)."""
    model, res = friction_run
    t = res.t
    V = np.asarray(res.diagnostics["V"]).ravel()
    Vdot = np.asarray(res.diagnostics["Vdot"]).ravel()
    s = np.asarray(res.diagnostics["s"])
    qd = res.qd
    qd_r = qd - s
    th = dict(zip(model.theta_names, model.theta_true, strict=True))
    fric = sum(th[f"viscous{i + 1}"] * s[:, i] ** 2 + th[f"coulomb{i + 1}"] * s[:, i]
               * (np.tanh(qd[:, i] / SMOOTH) - np.tanh(qd_r[:, i] / SMOOTH)) for i in range(2))
    assert np.all(fric >= -1e-15)
    dV = np.diff(V)
    with_terms = np.abs(dV - np.diff(t) * 0.5 * (Vdot[1:] + Vdot[:-1])).max()
    Vdot0 = Vdot + fric
    without = np.abs(dV - np.diff(t) * 0.5 * (Vdot0[1:] + Vdot0[:-1])).max()
    assert without > 30 * with_terms, (with_terms, without)  # measured: 2.2e-5 vs 1.6e-7


def test_off_by_default_builds_the_same(tmp_path: Path) -> None:
    """Empty joint entries declare nothing: the model is that of the spec without the keys."""
    d = _base()
    d["robot"]["joints"] = [{}, {}]
    d["simulation"]["plant"] = {"links": d["simulation"]["plant"], "joints": [{}, {}]}
    a = build(load_spec(BASE))
    b = build(load_spec(_write(tmp_path, d)))
    assert a.spec.robot.joints is None and a.spec.simulation.plant_joints is None
    assert a.pi_names == b.pi_names and a.theta_hat0 == b.theta_hat0
    for name in ("controller", "plant", "diagnostics", "regressor"):
        assert str(a[name]) == str(b[name])
        assert a[name].n_instructions() == b[name].n_instructions()


def test_plant_joints_default_to_the_model(tmp_path: Path) -> None:
    """Without ``simulation.plant.joints`` the plant has the model's friction and armature,
    with the exact sign; unmodelled plant friction has no regressor column."""
    d = friction_spec()
    d["simulation"]["plant"] = d["simulation"]["plant"]["links"]
    spec = load_spec(_write(tmp_path, d))
    assert spec.simulation.plant_joints is not None
    for j in spec.simulation.plant_joints:
        assert (j.viscous, j.coulomb, j.coulomb_smoothing) == (VISCOUS, COULOMB, None)
        assert j.armature == pytest.approx(GEAR**2 * ROTOR, rel=1e-15)
    d = _base()
    d["simulation"]["plant"] = {"links": d["simulation"]["plant"],
                                "joints": [{"viscous": 0.2, "coulomb": 0.1}] * 2}
    m = build(load_spec(_write(tmp_path, d, "unmodelled.yaml")))
    assert m.pi_names[-4:] == ("viscous1", "viscous2", "coulomb1", "coulomb2")
    assert m.theta_names == build(load_spec(BASE)).theta_names
    assert m.pi_true[-4:] == (0.2, 0.2, 0.1, 0.1)


@pytest.mark.parametrize(("joint", "key", "message"), [
    ({"coulomb": 0.3}, "robot.joints[0].coulomb", "needs 'coulomb_smoothing'"),
    ({"viscous": -0.1}, "robot.joints[0].viscous", "viscous >= 0, found -0.1"),
    ({"armature": 0.01, "gear": 10}, "robot.joints[0].gear", "not both"),
    ({"rotor_inertia": 1e-5}, "robot.joints[0].rotor_inertia", "needs 'gear'"),
    ({"coulomb_smoothing": 0.1}, "robot.joints[0].coulomb_smoothing", "needs 'coulomb'"),
    ({"stiction": 0.1}, "robot.joints[0].stiction", "unknown key 'stiction'"),
])
def test_joint_errors(tmp_path: Path, joint: dict, key: str, message: str) -> None:
    d = _base()
    d["robot"]["joints"] = [copy.deepcopy(joint), {}]
    with pytest.raises(SpecError) as exc:
        load_spec(_write(tmp_path, d))
    assert exc.value.key == key and message in str(exc.value), str(exc.value)


def test_dh_chain_friction_columns(tmp_path: Path) -> None:
    """A DH chain (the 3-DOF elbow): the regressor gains the friction and armature terms, and
    the controller's Newton-Euler product ``Y_d theta_hat`` (law.newton_euler_products, no
    formed ``Y_d``) includes them: ``tau(theta_hat) - tau(0) = Y_d(q, qd, qd_r, qdd_r) theta_hat``
    and ``dtheta_hat/dt = -L_d Y_d^T s``."""
    d = yaml.safe_load((ROOT / "specs" / "elbow_3dof_singularity.yaml").read_text(encoding="utf-8"))
    d["robot"]["joints"] = [{"viscous": 0.1 * (i + 1), "coulomb": 0.2, "coulomb_smoothing": SMOOTH,
                             "armature": 0.01 * (i + 1)} for i in range(3)]
    m = build(load_spec(_write(tmp_path, d, "elbow.yaml")))
    names = list(m.pi_names)
    pi = np.array(m.pi_true)
    fv = np.array([pi[names.index(f"viscous{i + 1}")] for i in range(3)])
    fc = np.array([pi[names.index(f"coulomb{i + 1}")] for i in range(3)])
    arm = np.array([pi[names.index(f"armature{i + 1}")] for i in range(3)])
    np.testing.assert_array_equal(fv, [0.1, 0.2, 0.1 * 3])
    theta = np.array(m.theta_true)
    rng = np.random.default_rng(5)
    L_d = np.diag(np.broadcast_to(np.array(m.spec.adaptation.L_d, dtype=float), theta.shape))
    for _ in range(10):
        q, qd, qd_r, qdd_r = (rng.uniform(-1, 1, 3) for _ in range(4))
        Y = np.array(m["regressor"](q, qd, qd_r, qdd_r))
        M, C, g = (np.array(v) for v in m["dynamics"](q, qd, pi))
        pi_rigid = pi.copy()
        pi_rigid[[names.index(f"armature{i + 1}") for i in range(3)]] = 0.0
        M0 = np.array(m["dynamics"](q, qd, pi_rigid)[0])
        np.testing.assert_allclose(M - M0, np.diag(arm), atol=1e-14)
        want = M @ qdd_r + C @ qd_r + g.ravel() + fv * qd_r + fc * np.tanh(qd_r / SMOOTH)
        np.testing.assert_allclose(Y @ theta, want, rtol=1e-10, atol=1e-11)
        # the controller's Newton-Euler products at the law's own qd_r, qdd_r
        t = float(rng.uniform(0, 10))
        qr = np.array(m["qd_ref"](q, t)).ravel()
        qrr = np.array(m["qdd_ref"](q, qd, t)).ravel()
        Yl = np.array(m["regressor"](q, qd, qr, qrr))
        th_hat = theta * rng.uniform(0.5, 1.5, theta.size)
        tau1, thd1 = (np.array(v).ravel() for v in m["controller"](q, qd, t, th_hat))
        tau0, _ = (np.array(v).ravel() for v in m["controller"](q, qd, t, 0 * th_hat))
        np.testing.assert_allclose(tau1 - tau0, Yl @ th_hat, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(thd1, -L_d @ Yl.T @ (qd - qr), rtol=1e-9, atol=1e-12)


def test_mjcf_export_carries_the_plants_joints(gravity_model) -> None:
    """The MuJoCo export of the plant has its viscous friction as ``damping``, its Coulomb
    friction as ``frictionloss`` and its armature in MuJoCo's joint-space inertia, which then
    equals regfb's ``M`` at ``pi_true`` (armature included)."""
    mujoco = pytest.importorskip("mujoco")
    from regfb_codegen.emit.mjcf import spec_to_mjcf

    m = gravity_model
    mj = mujoco.MjModel.from_xml_string(spec_to_mjcf(m.spec))
    np.testing.assert_array_equal(mj.dof_damping, [VISCOUS, VISCOUS])
    np.testing.assert_array_equal(mj.dof_frictionloss, [COULOMB, COULOMB])
    np.testing.assert_array_equal(mj.dof_armature, PLANT_ARMATURE)
    data = mujoco.MjData(mj)
    Mm = np.zeros((2, 2))
    pi = np.array(m.pi_true)
    for q in (np.array([0.3, -1.1]), np.array([2.0, 0.4])):
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        mujoco.mj_fullM(mj, data, Mm)
        M = np.array(m["dynamics"](q, np.zeros(2), pi)[0])
        np.testing.assert_allclose(Mm, M, rtol=1e-12, atol=1e-14)
