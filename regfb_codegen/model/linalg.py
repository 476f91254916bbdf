"""Small symbolic linear algebra for the law: the inverse of a small SX matrix.

The regional feedback law inverts ``J_x J_x^T`` (the pseudo-inverse of Eq. 53), the matrix
``I_n - J_x^+ A J_x`` of (53) and, in the plant, the inertia matrix ``M(q)`` of (1). For the small
sizes of a robot arm the adjugate is a few products, far smaller than a symbolic LU.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["small_inverse"]


def small_inverse(a: ca.SX) -> ca.SX:
    """Inverse of a small square SX matrix by the adjugate (n <= 3) or symbolic LU (n > 3).

    Parameters
    ----------
    a : casadi.SX
        A square matrix.

    Returns
    -------
    casadi.SX
        ``a^{-1}``: the adjugate divided by the determinant for n <= 3, ``ca.solve(a, I)`` beyond.
    """
    n = a.shape[0]
    if n == 1:
        return 1 / a
    if n == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        adj = ca.vertcat(ca.horzcat(a[1, 1], -a[0, 1]), ca.horzcat(-a[1, 0], a[0, 0]))
        return adj / det
    if n == 3:
        cof = ca.SX.zeros(3, 3)
        for i in range(3):
            for j in range(3):
                r = [k for k in range(3) if k != i]
                c = [k for k in range(3) if k != j]
                minor = a[r[0], c[0]] * a[r[1], c[1]] - a[r[0], c[1]] * a[r[1], c[0]]
                cof[i, j] = (-1) ** (i + j) * minor
        det = a[0, 0] * cof[0, 0] + a[0, 1] * cof[0, 1] + a[0, 2] * cof[0, 2]
        return cof.T / det
    return ca.solve(a, ca.SX.eye(n))
