"""Self-checks of the independent SymPy reference (tests/reference_sympy.py).

These do not touch regfb_codegen: they check the reference against itself by other routes —
hand-written gradients against SymPy differentiation, derivatives against central finite
differences, the closed-form dynamics against a Lagrangian derived from the kinetic energy, and
the Remark 6 reduction against the general formula.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reference_sympy import SPEC_PATH, Reference, fd_grad, q_strata, x_strata, xd_samples  # noqa: E402

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def ref():
    return Reference()


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20240607)


def _all(d):
    return np.concatenate(list(d.values()), axis=0)


def _close(a, b, rtol, atol=0.0, what=""):
    a, b = np.asarray(a, float), np.asarray(b, float)
    err = np.abs(a - b)
    tol = rtol * np.maximum(np.abs(a), np.abs(b)) + atol
    bad = err > tol
    if bad.any():
        i = np.unravel_index(np.argmax(err - tol), err.shape)
        raise AssertionError(f"{what}: {bad.sum()} entries off; worst at {i}: {a[i]!r} vs {b[i]!r}")



def test_explicit_gradients_42_45_equal_sympy_diff(ref, rng):
    x = _all(x_strata(ref, rng, 300))
    xd = xd_samples(ref, rng, x.shape[0])
    _, de_ad = ref.potential_x(x, xd)
    de_ex = ref.potential_x_explicit_gradient(x, xd)
    scale = np.abs(de_ad).max(axis=1, keepdims=True)
    _close(de_ex, de_ad, 1e-12, 1e-14 * scale, "explicit (41)-(45) vs sympy diff")
    assert np.count_nonzero(np.abs(de_ad).max(axis=1) > 0) > 0.3 * x.shape[0]


def test_de_r_explicit_equals_sympy_diff(ref, rng):
    q = _all(q_strata(ref, rng, 200))
    _, de = ref.potential_r(q)
    _close(de, ref.potential_r_by_diff(q), 1e-12, 0.0, "(33) vs diff of (32)")
    assert np.count_nonzero(de) > 50


def test_gradients_vs_finite_differences(ref, rng):
    xs = x_strata(ref, rng, 200)
    x = _all(xs)
    xd = xd_samples(ref, rng, x.shape[0])
    h = 1e-6
    P, de = ref.potential_x(x, xd)
    fd = fd_grad(lambda z: ref.potential_x(z, xd)[0], x, h) / float(ref.k_p * ref.alpha_x)
    # rounding error of central differences ~ eps |P| / h; truncation ~ h^2 |P'''|
    _close(fd, de, 1e-6, 10 * EPS * np.abs(P)[:, None] / h + 1e-9 * np.abs(de).max(), "de_x FD")
    w, dw = ref.weight(x)
    fdw = fd_grad(lambda z: ref.weight(z)[0], x, h)
    _close(fdw, dw, 1e-6, 10 * EPS / h, "dw FD")
    q = _all(q_strata(ref, rng, 200))
    xq, J = ref.kinematics(q)
    _close(fd_grad(lambda z: ref.kinematics(z)[0], q, h), J, 1e-7, 10 * EPS / h, "J_x FD")
    P_R, de_r = ref.potential_r(q)
    fdr = fd_grad(lambda z: ref.potential_r(z)[0], q, h) / float(ref.k_p * ref.alpha_r)
    _close(fdr, de_r, 1e-6, 10 * EPS * np.abs(P_R)[:, None] / h, "de_r FD")


def test_A_and_xf_reproduce_50(ref, rng):
    """x_a of (50) with x_d-dot by finite differences equals A x-dot + x_f (51)."""
    x = _all(x_strata(ref, rng, 150))
    S = x.shape[0]
    t = rng.uniform(0, 30, S)
    xdot = rng.normal(size=(S, 2)) * 0.3
    h = 1e-6
    x_d, _, A, x_f = ref.desired(x, t)
    xdp = ref.desired(x + h * xdot, t + h)[0]
    xdm = ref.desired(x - h * xdot, t - h)[0]
    xd_dot = (xdp - xdm) / (2 * h)
    lo = np.array([float(v) for v in ref.task["lower"]])
    up = np.array([float(v) for v in ref.task["upper"]])
    xb = np.where(x <= x_d, lo, up)
    xa50 = xd_dot * (xb - x) / (xb - x_d)
    xa51 = np.einsum("sij,sj->si", A, xdot) + x_f
    _close(xa50, xa51, 1e-6, 1e-9, "(50) vs (51)")


def test_qdd_ref_vs_finite_differences(ref, rng):
    q = _all(q_strata(ref, rng, 120, avoid_singular=0.05))
    S = q.shape[0]
    t = rng.uniform(0, 30, S)
    qd = rng.normal(size=(S, 2))
    T = ref.terms(q, qd, t)
    ok = np.linalg.cond(T["B"]) <= 100  # away from the pole det(I - A) = 0 of (53)
    q, qd, t = q[ok], qd[ok], t[ok]
    qdd = T["qdd_r"][ok]
    h = 1e-6
    c1, c2 = (
        (ref.qd_ref(q + hh * qd, t + hh) - ref.qd_ref(q - hh * qd, t - hh)) / (2 * hh)
        for hh in (h, h / 2)
    )
    fd = (4 * c2 - c1) / 3  # Richardson: truncation O(h^4)
    atol = 100 * EPS * ref.qd_ref_rounding_scale(q, t)[:, None] / h
    _close(fd, qdd, 1e-6, atol, "qdd_r FD")


def test_remark6_matches_general_where_w_is_zero(ref, rng):
    q = _all(q_strata(ref, rng, 150, avoid_singular=0.02))
    x, _ = ref.kinematics(q)
    w, _ = ref.weight(x)
    S = q.shape[0]
    t = rng.uniform(0, 30, S)
    qd = rng.normal(size=(S, 2))
    zero = w == 0
    # (w must vanish on a neighbourhood for the derivatives to agree; all samples with w = 0 are
    # at least a rounding distance inside the closed w = 0 set, which is enough for (53))
    assert zero.sum() > 200
    pi = ref.pi_plant
    tau_g, Tg = ref.tau(q[zero], qd[zero], t[zero], pi)
    tau_6, T6 = ref.tau(q[zero], qd[zero], t[zero], pi, remark6=True)
    for k in ("qd_r", "qdd_r", "s"):
        _close(Tg[k], T6[k], 1e-9, 1e-13, k)
    _close(tau_g, tau_6, 1e-9, 1e-13, "tau")


# ----------------------------------------------------------------------------- dynamics
def _lagrangian_model(links, gravity):
    """M, C (Christoffel), g of the planar 2R arm derived from the kinetic and potential energy
    with sympy, with physical parameters (mass, 2-D COM offset, inertia about the COM)."""
    q = sp.symbols("q1 q2", real=True)
    qd = sp.symbols("qd1 qd2", real=True)
    l1 = sp.nsimplify(links[0]["length"])
    ang = [q[0], q[0] + q[1]]
    om = [qd[0], qd[0] + qd[1]]
    origin = [sp.Matrix([0, 0]), sp.Matrix([l1 * sp.cos(q[0]), l1 * sp.sin(q[0])])]
    T = 0
    U = 0
    for i, lk in enumerate(links):
        cx, cy = (sp.nsimplify(v) for v in lk["com"])
        m, Ic = sp.nsimplify(lk["mass"]), sp.nsimplify(lk["inertia"])
        Rm = sp.Matrix([[sp.cos(ang[i]), -sp.sin(ang[i])], [sp.sin(ang[i]), sp.cos(ang[i])]])
        p = origin[i] + Rm * sp.Matrix([cx, cy])
        v = p.jacobian(q) * sp.Matrix(qd)
        T += sp.Rational(1, 2) * m * (v.T * v)[0] + sp.Rational(1, 2) * Ic * om[i] ** 2
        U += -m * (sp.nsimplify(gravity[0]) * p[0] + sp.nsimplify(gravity[1]) * p[1])
    M = sp.hessian(T, qd)
    C = sp.zeros(2, 2)
    for k in range(2):
        for j in range(2):
            C[k, j] = sum(
                sp.Rational(1, 2)
                * (M[k, j].diff(q[i]) + M[k, i].diff(q[j]) - M[i, j].diff(q[k]))
                * qd[i]
                for i in range(2)
            )
    g = sp.Matrix([U.diff(v) for v in q])
    return sp.lambdify([*q, *qd], [M, C, g], "numpy")


@pytest.mark.parametrize("gravity", [None, [0.0, -9.81], [3.0, 1.5]])
def test_dynamics_closed_form_vs_lagrangian(ref, rng, tmp_path, gravity):
    if gravity is not None:  # the spec has a horizontal plane; check g with a tilted copy
        raw = yaml.safe_load(Path(SPEC_PATH).read_text())
        raw["robot"]["gravity"] = gravity
        p = tmp_path / "tilted.yaml"
        p.write_text(yaml.safe_dump(raw))
        r = Reference(p)
    else:
        r, gravity = ref, ref.raw["robot"]["gravity"]
    for links in (r.links, r.plant_links):
        lag = _lagrangian_model([dict(lk, length=float(r.l1)) for lk in links], gravity)
        pi = r.pi_from_physical(links)
        q = rng.uniform(-np.pi, np.pi, size=(60, 2))
        qd = rng.normal(size=(60, 2))
        M, C, g = r.dynamics(q, qd, pi)
        for s in range(q.shape[0]):
            Ml, Cl, gl = (np.array(a, dtype=float) for a in lag(*q[s], *qd[s]))
            _close(M[s], Ml, 1e-12, 1e-15, "M")
            _close(C[s], Cl, 1e-12, 1e-15, "C")
            _close(g[s], gl.ravel(), 1e-12, 1e-13, "g")


def test_skew_and_regressor(ref, rng):
    q = rng.uniform(-np.pi, np.pi, size=(200, 2))
    qd = rng.normal(size=(200, 2))
    pi = ref.pi_plant * rng.uniform(0.5, 1.5, size=(200, 8))
    M, C, g = ref.dynamics(q, qd, pi)
    h = 1e-6
    Mdot = (ref.dynamics(q + h * qd, qd, pi)[0] - ref.dynamics(q - h * qd, qd, pi)[0]) / (2 * h)
    K = Mdot - 2 * C
    _close(K + K.transpose(0, 2, 1), 0 * K, 0, 1e-8, "Mdot - 2C skew")
    qdr, qddr = rng.normal(size=(200, 2)), rng.normal(size=(200, 2))
    Y = ref.regressor(q, qd, qdr, qddr)
    lhs = np.einsum("sij,sj->si", Y, pi)
    rhs = np.einsum("sij,sj->si", M, qddr) + np.einsum("sij,sj->si", C, qdr) + g
    _close(lhs, rhs, 1e-12, 1e-14, "Y pi")
