"""The pieces of the reference velocity, Eq. (53): ``J_x^+``, ``B = I_n - J_x^+ A J_x``, ``B^{-1}``.

``qd_r = B^{-1} [J_x^+ xd_f - alpha_x J_x^T Delta epsilon_x - alpha_r J_r^T Delta epsilon_r]``
(53) is formed by :func:`regfb_codegen.model.law.law.law`, once per set of gains, from these.

Deviation from the paper's formula at singular configurations (Remark 6; docs/theory.md,
deviation 1): Eq. (53) contains ``J_x^+ = J_x^T (J_x J_x^T)^{-1}``, which does not exist where
``J_x`` is singular (``q2 = 0`` or ``pi`` for the 2-link arm). The paper's weight region keeps
``w = 0`` there, and where ``w = 0`` both ``A = u (dw/dx)^T`` and ``xd_f = w (...)`` vanish, so the
law reduces to the form of Remark 6 without ``J_x^+``. Evaluated literally, the formula would still
form ``0 * inf``. We therefore use ``G = J_x J_x^T`` only where some ``w_i > 0`` and the identity
elsewhere: ``J_x^+ := J_x^T [w > 0 ? G : I]^{-1}``. Where ``w > 0`` this is exactly the paper's
``J_x^+``; where ``w = 0`` it multiplies only zeros (``A = 0``, ``xd_f = 0``), so ``q_r``, ``tau``
and ``dtheta/dt`` equal the paper's values wherever the paper's formula is defined, and are finite
(no NaN or inf in any intermediate) at the singular configurations. The test suite checks both.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.model.law.kinematics import Kinematics
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.task import FeatureBlocks
from regfb_codegen.model.law.visibility import Visible
from regfb_codegen.model.linalg import small_inverse

__all__ = ["Reference", "reference_velocity"]


@dataclass(frozen=True)
class Reference:
    """The matrices of (53) and the direction of its time derivative.

    ``J_pinv``: the guarded ``J_x^+``; ``B``: ``I_n - J_x^+ A J_x``; ``B_inv``: its inverse;
    ``det_B``: ``det B`` for a DH chain (the product of the Sherman-Morrison blocks), ``None`` for
    a planar chain (:mod:`~regfb_codegen.model.law.diagnostics` forms it there); ``wrt`` and
    ``direction``: the variables ``(q, x, r, t)`` of ``qd_r`` and their rates along the motion,
    ``(qd, J_x qd, J_r qd, 1)``, for ``qdd_r`` as one directional derivative.
    """

    J_pinv: ca.SX
    B: ca.SX
    B_inv: ca.SX
    det_B: ca.SX | None
    wrt: ca.SX
    direction: ca.SX


def reference_velocity(sym: Symbols, kin: Kinematics, blocks: FeatureBlocks, vis: Visible,
                       robot: RobotDynamics) -> Reference:
    """``J_x^+`` with the guard of Remark 6 (module docstring), ``B`` and ``B^{-1}`` of Eq. (53).

    A planar chain inverts ``B`` by the adjugate
    (:func:`~regfb_codegen.model.linalg.small_inverse`); a DH chain by the Woodbury identity,
    ``B^{-1} = I_n + J_x^+ (I - A)^{-1} A J_x``, with ``(I - A)^{-1}`` blockwise by
    Sherman-Morrison (exact, since ``A J_x J_x^+ = A``).

    Parameters
    ----------
    sym : Symbols
        The law's symbols.
    kin : Kinematics
        ``J_x(q)``, ``J_r(q)``.
    blocks : FeatureBlocks
        The feature-point blocks.
    vis : Visible
        The weight and ``A`` with visibility.
    robot : RobotDynamics
        The robot (planar or DH).

    Returns
    -------
    Reference
        ``J_x^+``, ``B``, ``B^{-1}``, ``det B`` (DH chains) and the direction of ``qdd_r``.
    """
    n = sym.q.shape[0]
    nx = sym.x.shape[0]
    Jx_q, A_v = kin.J_x, vis.terms.A
    active = ca.mmax(vis.w) > 0
    G = ca.mtimes(Jx_q, Jx_q.T)
    G_safe = ca.if_else(active, G, ca.SX.eye(nx))
    Jp = ca.mtimes(Jx_q.T, small_inverse(G_safe))
    B = ca.SX.eye(n) - ca.mtimes([Jp, A_v, Jx_q])
    det_B: ca.SX | None = None
    if robot.spatial:
        # Woodbury: (I_n - U V)^-1 = I_n + U (I_nx - V U)^-1 V with U = J_x^+, V = A J_x: an
        # nx x nx inverse instead of n x n (exact; det(I_n - U V) = det(I_nx - V U)). Here
        # V U = A J_x J_x^+ = A: where some w > 0, J_x J_x^+ = G G^-1 = I; elsewhere A = 0 (the
        # module docstring). A is block diagonal (52) with rank-one blocks A_i = u_i dw_i' (51),
        # so (I - A)^-1 is blockwise Sherman-Morrison, I + A_i / (1 - tr A_i), and
        # det(I_n - J_x^+ A J_x) = prod_i (1 - dw_i' u_i). Measured: 6-DOF controller 7,997 ->
        # 7,644 operations; 8-link arm with 4 image points 31,987 -> 23,039.
        AJ = ca.mtimes(A_v, Jx_q)
        small_inv = ca.SX.zeros(nx, nx)
        det_B = ca.SX(1)
        for i, b in enumerate(blocks.slices):
            A_i = A_v[b, b]
            small_inv[b, b] = ca.SX.eye(blocks.dims[i]) + A_i / (1 - ca.trace(A_i))
            det_B = det_B * (1 - ca.trace(A_i))
        B_inv = ca.SX.eye(n) + ca.mtimes([Jp, small_inv, AJ])
    else:
        B_inv = small_inverse(B)
    # q_r depends on q, t and the task variables the law uses; along the motion x and r move
    # with the model Jacobians (Eqs. 3-4), so qdd_r = dq_r/dq qd + dq_r/dx J_x qd
    # + dq_r/dr J_r qd + dq_r/dt, one forward directional derivative (no joint acceleration;
    # docs/theory.md, deviation 3).
    wrt = ca.vertcat(sym.q, sym.x, sym.r, sym.t)
    direction = ca.vertcat(sym.qd, ca.mtimes(Jx_q, sym.qd), ca.mtimes(kin.J_r, sym.qd), 1)
    return Reference(J_pinv=Jp, B=B, B_inv=B_inv, det_B=det_B, wrt=wrt, direction=direction)
