"""The parameters of the model: the initial estimate ``theta_hat(0)`` of (55) and the plant's.

The standard inertial parameters ``pi`` of the spec's links (nominal) and of the simulated plant
(true) map to base parameters by ``theta = K pi`` (docs/theory.md, deviation 6); ``theta_hat(0)``
is the nominal one unless the spec gives it. With joint effects
(:mod:`~regfb_codegen.model.law.friction`) ``pi`` continues with their entries: the model's
values of ``robot.joints`` (nominal; 0 for an effect only the plant has) and the plant's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from regfb_codegen.core.reproducible import matvec
from regfb_codegen.model.law.dynamics import RobotDynamics
from regfb_codegen.spec.types import Spec
from regfb_codegen.symbolic.robot import dh_standard_parameters, standard_parameters

__all__ = ["Parameters", "parameters"]


@dataclass(frozen=True)
class Parameters:
    """``theta_hat0`` (55), the plant's ``pi_true`` and ``theta_true = K pi_true``, and ``K``."""

    base_matrix: tuple[tuple[float, ...], ...]
    theta_hat0: tuple[float, ...]
    pi_true: tuple[float, ...]
    theta_true: tuple[float, ...]


def parameters(spec: Spec, robot: RobotDynamics) -> Parameters:
    """The initial estimate and the true parameters, in base parameters.

    Parameters
    ----------
    spec : Spec
        A validated spec (links, plant, ``adaptation.theta0``).
    robot : RobotDynamics
        The base-parameter map ``K``.

    Returns
    -------
    Parameters
        ``K``, ``theta_hat(0)``, ``pi_true``, ``theta_true``.

    Raises
    ------
    SpecError
        If ``adaptation.theta0`` is a list of the wrong size.
    """
    K, p = robot.K, robot.p
    std: Callable[[Any], np.ndarray] = (dh_standard_parameters if robot.spatial
                                         else standard_parameters)
    pi_nom = std(spec.robot.links)
    pi_true = std(spec.simulation.plant)
    if robot.joints is not None:
        pi_nom = np.concatenate([pi_nom, np.array(robot.joints.nominal, dtype=float)])
        pi_true = np.concatenate([pi_true, np.array(robot.joints.true, dtype=float)])
    if spec.adaptation.theta0 is None:
        theta0 = matvec(K, pi_nom)
    else:
        theta0 = np.array(spec.adaptation.theta0, dtype=float)
        if theta0.shape != (p,):
            raise spec.error(
                "adaptation.theta0",
                f"expected 'nominal' or {p} numbers (the base parameters {list(robot.theta_names)}), "
                f"found {theta0.size}",
            )
    return Parameters(
        base_matrix=tuple(tuple(float(v) for v in row) for row in K),
        theta_hat0=tuple(float(v) for v in theta0),
        pi_true=tuple(float(v) for v in pi_true),
        theta_true=tuple(float(v) for v in matvec(K, pi_true)),
    )
