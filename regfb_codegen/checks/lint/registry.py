"""The lint's checks in the order they run.

The order is part of the result: the main-stream checks draw, one after the other, from the one
random stream ``LintContext.rng`` that the sampling started, so moving a check changes the
samples of every later one. The camera-stream checks come last (:mod:`.context`).
"""

from __future__ import annotations

from regfb_codegen.checks.lint.conditions import (
    camera_depth,
    conditioning,
    coverage,
    det_b,
    equilibria,
    overlap,
    periodicity,
    sampled_loop,
    task_inside_external,
    task_region,
    weight_region,
)
from regfb_codegen.checks.lint.context import Check

__all__ = ["CHECKS"]

CHECKS: tuple[Check, ...] = (
    coverage.CHECK,
    overlap.CHECK,
    conditioning.CHECK,
    task_region.CHECK,
    weight_region.CHECK,
    det_b.CHECK,
    equilibria.CHECK,
    sampled_loop.CHECK,  # draws nothing: before the camera stream, changes no sample
    task_inside_external.CHECK,
    camera_depth.CHECK,
    periodicity.CHECK,
)
