"""The sizes of the law and every SX symbol it is built on, created once, in a fixed order.

The law is built with respect to task-space symbols (``x``, ``x_d``, ``r``) first, wrapped in
named functions, and then composed with the kinematics ``x(q)``, ``r(q)`` (Eqs. 3-4) or with
measurements. The symbols are created here, in one place and one order, so that every step uses
the same ones and the CasADi expression graphs, and so the generated code, do not change with
the way the steps are written.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.gains import gain_names
from regfb_codegen.spec.types import Spec
from regfb_codegen.symbolic.taskspace import task_dimension

__all__ = ["Sizes", "Symbols", "make_symbols", "task_sizes"]


@dataclass(frozen=True)
class Sizes:
    """``n`` joints, ``nx = dim x``, ``nr = dim r`` and ``m`` feature points."""

    n: int
    nx: int
    nr: int
    m: int


def task_sizes(spec: Spec) -> Sizes:
    """The sizes of the law's vectors.

    Parameters
    ----------
    spec : Spec
        A validated spec.

    Returns
    -------
    Sizes
        ``n``, ``nx``, ``nr``, ``m``.

    Raises
    ------
    SpecError
        If ``dim x`` exceeds the number of joints (``J_x J_x^T`` of (53) would be singular).
    """
    robot = spec.robot
    n = robot.n
    nx, nr = task_dimension(robot, spec.x), task_dimension(robot, spec.r)
    if nx > n:
        raise spec.error("task.x", f"dim x = {nx} exceeds the number of joints {n}")
    return Sizes(n=n, nx=nx, nr=nr, m=len(spec.features))


@dataclass(frozen=True)
class Symbols:
    """Every SX symbol of the law.

    ``q``, ``qd``, ``t``: joint angles, velocities, time; ``x``, ``x_d``, ``r``: the task variables
    as the law uses them (the model's prediction ``x(q)``, ``r(q)`` or a measurement) and the
    desired ``x_d`` of the potential (41); ``visible``: one visibility flag per feature point;
    ``theta_hat``: the estimate of (55); ``gains``: the runtime gain vector (``k_p``,
    ``alpha_x``, ``alpha_r``, ``K_s``, ``L_d``); ``theta``: the true base parameters of (58);
    ``a``: a joint acceleration (to read ``M(q)`` off the regressor).
    """

    q: ca.SX
    qd: ca.SX
    t: ca.SX
    x: ca.SX
    x_d: ca.SX
    r: ca.SX
    visible: ca.SX
    theta_hat: ca.SX
    gains: ca.SX
    theta: ca.SX
    a: ca.SX


def make_symbols(sizes: Sizes, p: int) -> Symbols:
    """Create the law's symbols, always in the same order.

    Parameters
    ----------
    sizes : Sizes
        The law's sizes (:func:`task_sizes`).
    p : int
        Number of base parameters.

    Returns
    -------
    Symbols
        The symbols, named as the model functions' inputs.
    """
    n = sizes.n
    q = ca.SX.sym("q", n)
    qd = ca.SX.sym("qd", n)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", sizes.nx)
    x_d = ca.SX.sym("x_d", sizes.nx)
    r = ca.SX.sym("r", sizes.nr)
    visible = ca.SX.sym("visible", sizes.m)
    theta_hat = ca.SX.sym("theta_hat", p)
    gains = ca.SX.sym("gains", len(gain_names(n, p)))
    theta = ca.SX.sym("theta", p)
    a = ca.SX.sym("a", n)
    return Symbols(q=q, qd=qd, t=t, x=x, x_d=x_d, r=r, visible=visible, theta_hat=theta_hat,
                   gains=gains, theta=theta, a=a)
