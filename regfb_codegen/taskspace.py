"""Task variables r and x and their Jacobians, Eqs. (3)-(6).

The Jacobians are obtained by automatic differentiation of the forward maps.
"""

from __future__ import annotations

import casadi as ca

from .robot import dh_tool_position, tip_position
from .spec import Robot, TaskVariable

__all__ = ["task_map", "task_dimension"]


def task_dimension(robot: Robot, tv: TaskVariable) -> int:
    """Dimension of a task variable: n for ``joint``, 2 for a planar ``cartesian`` point, 3 for
    the ``cartesian`` tool point of a DH robot."""
    if tv.kind == "joint":
        return robot.n
    return 3 if robot.kind == "dh" else 2


def task_map(robot: Robot, tv: TaskVariable, q: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return the task variable and its Jacobian, e.g. ``x(q)`` and ``J_x = dx/dq`` (Eq. 3).

    ``joint``: ``r = q``, ``J_r = I`` (Eq. 6). ``cartesian``: the tool point, Eq. (5) (3-D world
    position for a DH robot, J_x is 3 x n).
    """
    if tv.kind == "joint":
        return q, ca.SX.eye(robot.n)
    if robot.kind == "dh":
        p = dh_tool_position(robot, q, tv.tool)
        return p, ca.jacobian(p, q)
    p = tip_position(robot, q, tv.tool)
    return p, ca.jacobian(p, q)
