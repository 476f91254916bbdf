"""The actuators between the controller and the plant: the torque limits ``robot.torque_limits``.

The simulated plant, with regfb's plant or MuJoCo's, receives ``clip(tau, -limit, limit)``, as the
firmware ``step`` clamps its torque (docs/spec.md, ``robot``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["torque_limits", "saturate", "saturated_samples"]


def torque_limits(model: Any) -> np.ndarray | None:
    """The actuator limits ``robot.torque_limits`` [N m] as an array, or ``None`` (no limit).

    Parameters
    ----------
    model : Model
        The built model.

    Returns
    -------
    numpy.ndarray or None
        One limit per joint; the plant receives ``clip(tau, -limit, limit)``, as the firmware
        ``step`` clamps its torque.
    """
    robot = getattr(model.spec, "robot", None)
    limits = getattr(robot, "torque_limits", None)
    return None if limits is None else np.asarray(limits, dtype=float)


def saturate(tau: np.ndarray, limits: np.ndarray | None) -> np.ndarray:
    """``tau`` clamped to ``[-limits, limits]`` (``tau`` itself without limits)."""
    return tau if limits is None else np.clip(tau, -limits, limits)


def saturated_samples(model: Any, tau: np.ndarray) -> dict[str, int]:
    """``{"torque_saturated_samples": count}``, the samples of ``tau`` (time-major) at which some
    joint is at its ``robot.torque_limits``; ``{}`` without limits (the metric is then absent)."""
    limits = torque_limits(model)
    if limits is None:
        return {}
    return {"torque_saturated_samples": int(np.count_nonzero(
        np.any(np.abs(tau) >= limits, axis=1))) if tau.size else 0}
