"""Robot kinematics and dynamics, Eqs. (1)-(4).

A planar serial chain of revolute joints: joint i rotates about z, link i has length ``l_i``.
The dynamics follow from the Lagrangian written *linearly* in the standard inertial parameters
of each link, ``pi_i = [m_i, m_i c_xi, m_i c_yi, I_Oi]`` (mass, first moments in the link frame,
moment of inertia about the joint axis, ``I_Oi = I_ci + m_i |c_i|^2``), so that the regressor of
Eq. (2) is obtained exactly as a Jacobian with respect to ``pi``. Base parameters are then found
numerically (independent columns of the regressor sampled at random states) so that ``theta_d``
contains only identifiable combinations.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .spec import Link, PlantLink, Robot

__all__ = [
    "Dynamics",
    "standard_parameters",
    "standard_parameter_names", "planar_dynamics", "base_parameters", "tip_position"]


def standard_parameters(links: tuple[Link, ...] | tuple[PlantLink, ...]) -> np.ndarray:
    """Standard parameter vector ``pi`` (4 per link) from per-link mass, COM and COM inertia."""
    out: list[float] = []
    for lk in links:
        cx, cy = lk.com
        out += [lk.mass, lk.mass * cx, lk.mass * cy, lk.inertia + lk.mass * (cx * cx + cy * cy)]
    return np.array(out, dtype=float)


def standard_parameter_names(n: int) -> tuple[str, ...]:
    """Names of the entries of ``pi``: ``m1, m1*cx1, m1*cy1, IO1, m2, ...``."""
    names: list[str] = []
    for i in range(1, n + 1):
        names += [f"m{i}", f"m{i}*cx{i}", f"m{i}*cy{i}", f"IO{i}"]
    return tuple(names)


def _rot(phi: ca.SX) -> ca.SX:
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def tip_position(robot: Robot, q: ca.SX, tool: tuple[float, float] = (0.0, 0.0)) -> ca.SX:
    """Forward kinematics of the tool point (tip of the last link plus ``tool`` in its frame)."""
    p = ca.SX.zeros(2, 1)
    phi = ca.SX(0)
    for i, lk in enumerate(robot.links):
        phi = phi + q[i]
        p = p + lk.length * ca.vertcat(ca.cos(phi), ca.sin(phi))
    if tool != (0.0, 0.0):
        p = p + ca.mtimes(_rot(phi), ca.DM(list(tool)))
    return p


@dataclass(frozen=True)
class Dynamics:
    """Symbolic dynamics of Eq. (1) in the standard parameters ``pi``.

    ``M``, ``C`` (Christoffel form, so ``Mdot - 2C`` is skew-symmetric) and ``g`` are SX
    expressions of ``q``, ``qd`` and ``pi``; ``Y`` is the regressor of Eq. (2) evaluated at
    reference signals: ``Y(q, qd, qd_r, qdd_r) pi = M qdd_r + C(q, qd) qd_r + g``.
    """

    q: ca.SX
    qd: ca.SX
    qd_r: ca.SX
    qdd_r: ca.SX
    pi: ca.SX
    M: ca.SX
    C: ca.SX
    g: ca.SX
    Y: ca.SX


def planar_dynamics(robot: Robot) -> Dynamics:
    """Lagrangian dynamics of a planar chain (Eq. 1) and its regressor (Eq. 2) by AD."""
    n = robot.n
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    qd_r, qdd_r = ca.SX.sym("qd_r", n), ca.SX.sym("qdd_r", n)
    pi = ca.SX.sym("pi", 4 * n)
    grav = ca.DM(list(robot.gravity))
    kinetic = ca.SX(0)
    potential = ca.SX(0)
    p_o = ca.SX.zeros(2, 1)  # position of the origin of link i (joint i)
    v_o = ca.SX.zeros(2, 1)
    phi = ca.SX(0)
    omega = ca.SX(0)
    for i, lk in enumerate(robot.links):
        m, mcx, mcy, i_o = pi[4 * i], pi[4 * i + 1], pi[4 * i + 2], pi[4 * i + 3]
        phi = phi + q[i]
        omega = omega + qd[i]
        mc = ca.mtimes(_rot(phi), ca.vertcat(mcx, mcy))  # m * (R c), linear in pi
        # T = 1/2 m |v_o|^2 + m v_o . (omega x R c) + 1/2 I_O omega^2
        kinetic += 0.5 * m * ca.dot(v_o, v_o) + omega * (v_o[1] * mc[0] - v_o[0] * mc[1])
        kinetic += 0.5 * i_o * omega**2
        potential += -ca.dot(grav, m * p_o + mc)
        axis = ca.vertcat(ca.cos(phi), ca.sin(phi))
        v_o = v_o + lk.length * omega * ca.vertcat(-ca.sin(phi), ca.cos(phi))
        p_o = p_o + lk.length * axis
    M = ca.hessian(kinetic, qd)[0]
    M = ca.simplify(M)
    # Coriolis matrix from the Christoffel symbols of the first kind.
    dM = [ca.jacobian(M[:, :], q[k]) for k in range(n)]  # each n*n x 1 (column-major)
    dMk = [ca.reshape(d, n, n) for d in dM]
    C = ca.SX.zeros(n, n)
    for k in range(n):
        for j in range(n):
            c = ca.SX(0)
            for i in range(n):
                c += 0.5 * (dMk[i][k, j] + dMk[j][k, i] - dMk[k][i, j]) * qd[i]
            C[k, j] = c
    g = ca.gradient(potential, q)
    tau_ref = ca.mtimes(M, qdd_r) + ca.mtimes(C, qd_r) + g
    Y = ca.jacobian(tau_ref, pi)
    return Dynamics(q=q, qd=qd, qd_r=qd_r, qdd_r=qdd_r, pi=pi, M=M, C=C, g=g, Y=Y)


def _round_sig(v: float, digits: int = 12) -> float:
    """Round to ``digits`` significant digits; |v| < 1e-10 (least-squares noise) becomes 0."""
    if abs(v) < 1e-10 or not np.isfinite(v):
        return 0.0
    return float(f"{v:.{digits}g}")


def base_parameters(
    dyn: Dynamics, pi_names: tuple[str, ...], samples: int = 40, seed: int = 0
) -> tuple[list[int], np.ndarray, tuple[str, ...]]:
    """Reduce the standard parameters to base parameters.

    The regressor is sampled at random states; columns are kept greedily in their natural order
    when they raise the rank (so the choice is deterministic), the others are expressed in them by
    least squares, rounded to 12 significant digits: ``theta = K pi`` with ``Y pi = Y[:, keep] theta``.

    Returns
    -------
    keep : list of int
        Columns of ``Y`` kept (the base regressor is ``Y[:, keep]``).
    K : ndarray, shape (p, ns)
        ``theta = K @ pi``.
    names : tuple of str
        Human-readable meaning of each entry of theta.
    """
    n = dyn.q.shape[0]
    ns = dyn.pi.shape[0]
    fY = ca.Function("Y", [dyn.q, dyn.qd, dyn.qd_r, dyn.qdd_r], [dyn.Y])
    rng = np.random.default_rng(seed)
    W = np.vstack(
        [
            np.array(fY(*(rng.uniform(-np.pi, np.pi, n) for _ in range(4)))).reshape(n, ns)
            for _ in range(samples)
        ]
    )
    scale = max(1.0, float(np.abs(W).max()))
    tol = 1e-9 * scale * W.shape[0]
    keep: list[int] = []
    for j in range(ns):
        cand = keep + [j]
        if np.linalg.matrix_rank(W[:, cand], tol=tol) == len(cand):
            keep.append(j)
    K = np.zeros((len(keep), ns))
    for a, j in enumerate(keep):
        K[a, j] = 1.0
    drop = [j for j in range(ns) if j not in keep]
    if drop:
        coef, *_ = np.linalg.lstsq(W[:, keep], W[:, drop], rcond=None)
        for b, j in enumerate(drop):
            for a in range(len(keep)):
                K[a, j] = _round_sig(float(coef[a, b]))
    names = []
    for a in range(len(keep)):
        terms = []
        for j in range(ns):
            c = K[a, j]
            if c == 0.0:
                continue
            terms.append(pi_names[j] if c == 1.0 else f"{c:.12g}*{pi_names[j]}")
        names.append(" + ".join(terms).replace("+ -", "- "))
    return keep, K, tuple(names)
