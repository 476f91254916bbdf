"""The task variables and their Jacobians as functions of the joints, Eqs. (3)-(6), (13)-(17).

``x(q)``, ``J_x(q)`` (3) and ``r(q)``, ``J_r(q)`` (4) from
:func:`~regfb_codegen.symbolic.taskspace.task_map`: joint space (6), Cartesian points (5),
images (13), (16), (17). The model function ``kinematics``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.spec.types import Spec
from regfb_codegen.symbolic.taskspace import task_map

__all__ = ["Kinematics", "kinematics"]


@dataclass(frozen=True)
class Kinematics:
    """``x(q)``, ``J_x(q)``, ``r(q)``, ``J_r(q)`` and the model function ``kinematics``."""

    x: ca.SX
    J_x: ca.SX
    r: ca.SX
    J_r: ca.SX
    function: ca.Function


def kinematics(spec: Spec, sym: Symbols) -> Kinematics:
    """The kinematics of Eqs. (3)-(4) in the law's joint symbols.

    Parameters
    ----------
    spec : Spec
        A validated spec.
    sym : Symbols
        The law's symbols.

    Returns
    -------
    Kinematics
        The task variables, their Jacobians (by automatic differentiation) and ``kinematics``.
    """
    robot = spec.robot
    q = sym.q
    x_q, Jx_q = task_map(robot, spec.x, q)
    r_q, Jr_q = task_map(robot, spec.r, q)
    f_kin = ca.Function(
        "kinematics", [q], [x_q, Jx_q, r_q, Jr_q], ["q"], ["x", "J_x", "r", "J_r"]
    )
    return Kinematics(x=x_q, J_x=Jx_q, r=r_q, J_r=Jr_q, function=f_kin)
