"""Simulated sensors of the task variables (measured task variables, docs/theory.md).

A :class:`SensorModel` turns the true joint state into what the controller is given: the
measurement of x by the *true* camera (whose parameters may differ from the model's), a
visibility flag per feature point decided by the true field of view and occlusions evaluated on
the true image, optional white noise, and the measurement of r (e.g. a wide-angle camera).
A feature point that is not visible is passed to the controller as zeros with ``visible = 0``,
so the controller never sees x while the feature is invisible (the generated
``controller_measured`` then uses neither its x-feedback nor its weight).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from regfb_codegen.core.numeric import FastFunction
from regfb_codegen.model.model import Model
from regfb_codegen.spec.types import Sensor, SensorRegion, TaskVariable
from regfb_codegen.symbolic.regions import superellipse_value
from regfb_codegen.symbolic.taskspace import block_dimensions, task_map

__all__ = ["SensorModel", "sensor_model"]


def _true_variable(tv: TaskVariable, sensor: Sensor | None) -> TaskVariable:
    if sensor is None or sensor.camera is None:
        return tv
    return TaskVariable(kind=tv.kind, points=tv.points, camera=sensor.camera)


@dataclass
class SensorModel:
    """Measurement of x (and r) from the true state; see the module docstring.

    ``true_x(q)`` / ``true_r(q)`` are CasADi functions of the true sensor maps; ``fov[i]`` and
    ``occlusions[i]`` the regions (in image / task units) deciding the visibility of feature
    point ``i``; ``measure_r`` tells whether the controller gets a measured r.
    """

    true_x: ca.Function
    true_r: ca.Function
    blocks: tuple[slice, ...]
    fov: tuple[SensorRegion | None, ...]
    occlusions: tuple[tuple[SensorRegion, ...], ...]
    visibility: bool
    noise_x: float
    noise_r: float
    measure_r: bool
    rng_x: np.random.Generator
    rng_r: np.random.Generator

    def visible(self, x_true: np.ndarray) -> np.ndarray:
        """Visibility flag (1.0 / 0.0) per feature point from its true image."""
        out = np.ones(len(self.blocks))
        if not self.visibility:
            return out
        for i, b in enumerate(self.blocks):
            xi = x_true[b]
            reg = self.fov[i]
            if reg is not None and _f(xi, reg) > 0:
                out[i] = 0.0
                continue
            if any(_f(xi, o) < 0 for o in self.occlusions[i]):
                out[i] = 0.0
        return out

    def __post_init__(self) -> None:
        self._fx, self._fr = FastFunction(self.true_x), FastFunction(self.true_r)

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(x_meas, visible, r_meas)`` at the true configuration ``q`` (``r_meas`` is ``None``
        when r is the joint vector)."""
        x = self._fx(q)[0].copy()
        vis = self.visible(x)
        if self.noise_x > 0:
            x = x + self.noise_x * self.rng_x.standard_normal(x.size)
        for i, b in enumerate(self.blocks):
            if vis[i] == 0.0:
                x[b] = 0.0  # nothing is measured: the controller must not see x
        r_meas = None
        if self.measure_r:
            r_meas = self._fr(q)[0].copy()
            if self.noise_r > 0:
                r_meas = r_meas + self.noise_r * self.rng_r.standard_normal(r_meas.size)
        return x, vis, r_meas


def _f(x: np.ndarray, reg: SensorRegion) -> float:
    return float(superellipse_value(x, reg.center, reg.semi_axes, reg.order))


def sensor_model(model: Model) -> SensorModel | None:
    """The sensor model of ``model.spec.simulation.sensors`` (``None`` without sensors: the
    controller then uses the model's prediction from q)."""
    spec = model.spec
    sim = spec.simulation
    sx, sr = sim.sensor_x, sim.sensor_r
    if sx is None and sr is None:
        return None
    robot = spec.robot
    q = ca.SX.sym("q", robot.n)
    xt, _ = task_map(robot, _true_variable(spec.x, sx), q)
    rt, _ = task_map(robot, _true_variable(spec.r, sr), q)
    dims = block_dimensions(robot, spec.x)
    offs = np.cumsum((0, *dims))
    blocks = tuple(slice(int(offs[i]), int(offs[i + 1])) for i in range(len(dims)))
    feats = spec.features
    if sx is not None and sx.field_of_view is not None:
        fov = tuple(sx.field_of_view for _ in feats)
    else:
        fov = tuple(SensorRegion(ft.external.center, ft.external.semi_axes, ft.external.order)
                    for ft in feats)
    if sx is not None and sx.occlusions is not None:
        occl = tuple(sx.occlusions for _ in feats)
    else:
        occl = tuple(tuple(SensorRegion(r.center, r.semi_axes, r.order) for r in ft.internal)
                     for ft in feats)
    return SensorModel(
        true_x=ca.Function("sensor_x", [q], [xt], ["q"], ["x"]),
        true_r=ca.Function("sensor_r", [q], [rt], ["q"], ["r"]),
        blocks=blocks,
        fov=fov,
        occlusions=occl,
        visibility=bool(sx.visibility) if sx is not None else False,
        noise_x=float(sx.noise) if sx is not None else 0.0,
        noise_r=float(sr.noise) if sr is not None else 0.0,
        measure_r=spec.r.kind == "image",
        rng_x=np.random.default_rng(sx.seed if sx is not None else 0),
        rng_r=np.random.default_rng(sr.seed if sr is not None else 0),
    )


