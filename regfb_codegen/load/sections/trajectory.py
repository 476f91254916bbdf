"""Section ``trajectory``: the desired trajectory x_d(t) = x_c + w x_v(t), Eqs. (48)-(49)
(docs/spec.md, ``trajectory``).

One mapping per feature point of x (a list when x has several): the constant part x_c, one
expression of t per axis for x_v, and the period. Both x_c and x_c + x_v(t) must lie strictly
inside the feature point's task region (then the whole segment w in [0, 1] does), checked at
:data:`TRAJECTORY_SAMPLES` times per period, and x_v must repeat with its period (and with the
period of feature point 0, modulo which the firmware evaluates t). Reads
``state.task_regions``; appends every period to ``state.periods``.
"""

from __future__ import annotations

import math
from typing import Any

from regfb_codegen.core.expr import Expression, parse_expression
from regfb_codegen.errors import ExpressionError
from regfb_codegen.load.checker import Checker
from regfb_codegen.load.messages import describe, fmt
from regfb_codegen.load.state import LoadState
from regfb_codegen.spec.types import TaskRegion, Trajectory

__all__ = ["KEY", "read", "TRAJECTORY_SAMPLES", "PERIODIC_TOLERANCE"]

#: The top-level key this module reads.
KEY = "trajectory"

#: Samples per trajectory period used to check that x_d(t) stays inside the task region (read
#: at call time, so a test may lower it).
TRAJECTORY_SAMPLES = 2000

#: Tolerance of the periodicity check ``|x_v(t + period) - x_v(t)|``, relative to the widest
#: axis of the task region (rounding of t + period in the expression is ~1e-15 of it).
PERIODIC_TOLERANCE = 1e-9


def read(value: Any, chk: Checker, state: LoadState) -> list[Trajectory]:
    """Read ``trajectory``: one mapping (one feature point) or a list, one per feature point.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``trajectory``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Gives ``m``, ``dim_x``, ``why_x`` and ``task_regions``; receives ``periods``.

    Returns
    -------
    list of Trajectory
        One per feature point of x.

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    tasks = state.task_regions
    if isinstance(value, list):
        items = c.list_(value, "trajectory", what="trajectory mappings", length=state.m,
                        why=f" (one per feature point of x: {state.m})")
        first = _trajectory(chk, state, items[0], tasks[0], "trajectory[0]")
        return [first] + [_trajectory(chk, state, item, task, f"trajectory[{i}]", first.period)
                          for i, (item, task) in enumerate(zip(items, tasks, strict=True))
                          if i > 0]
    if state.m != 1:
        raise c.error("trajectory", f"expected a list of {state.m} trajectory mappings (one "
                      f"per feature point of x), found {describe(value)}")
    return [_trajectory(chk, state, value, tasks[0], "trajectory")]


def _trajectory(chk: Checker, state: LoadState, value: Any, task: TaskRegion,
                tp: str = "trajectory", common_period: float | None = None) -> Trajectory:
    """One trajectory mapping; ``common_period``: the period of point 0, with which a later
    point's x_v must repeat as well (the firmware evaluates t modulo it)."""
    c = chk
    m = c.mapping(value, tp, ("constant", "varying", "period"))
    constant = c.vector(
        m["constant"], f"{tp}.constant", "constant", length=state.dim_x, why=state.why_x
    )
    items = c.list_(
        m["varying"],
        f"{tp}.varying",
        what="expressions of t",
        length=state.dim_x,
        why=state.why_x,
    )
    exprs = []
    for k, item in enumerate(items):
        p = f"{tp}.varying[{k}]"
        if isinstance(item, bool) or not isinstance(item, (str, int, float)):
            raise c.error(p, f"expected an expression of t (a string), found {describe(item)}")
        if isinstance(item, float) and not math.isfinite(item):
            raise c.error(p, f"expected a finite number or an expression of t, found {item}")
        try:
            exprs.append(parse_expression(str(item), ("t",)))
        except ExpressionError as exc:
            raise c.expr_error(p, exc) from None
    period = c.number(m["period"], f"{tp}.period", "period", gt=0)
    state.periods.append((f"{tp}.period", period))
    _stays_inside(chk, tp, task, constant, exprs, period)
    _repeats(chk, tp, task, exprs, period, common_period)
    return Trajectory(constant=constant, varying=tuple(e.text for e in exprs), period=period)


def _stays_inside(chk: Checker, tp: str, task: TaskRegion, constant: tuple[float, ...],
                  exprs: list[Expression], period: float) -> None:
    """x_d = x_c + w x_v(t) with 0 <= w <= 1 (Eq. 49): both x_c and x_c + x_v(t) must lie
    strictly inside the task region (then the whole segment does)."""
    c = chk
    lo, hi = task.lower, task.upper
    for k in range(len(constant)):
        if not lo[k] < constant[k] < hi[k]:
            raise c.error(
                f"{tp}.constant[{k}]",
                f"expected lower[{k}] = {fmt(lo[k])} < constant[{k}] < upper[{k}] = "
                f"{fmt(hi[k])} (x_d = x_c where w = 0 must lie inside the task region "
                f"regions.desired.task), found {fmt(constant[k])}",
            )
    for k, expr in enumerate(exprs):
        p = f"{tp}.varying[{k}]"
        for j in range(TRAJECTORY_SAMPLES):
            t = period * j / TRAJECTORY_SAMPLES
            try:
                v = expr.evaluate({"t": t})
            except ExpressionError as exc:
                raise c.expr_error(p, exc) from None
            xd = constant[k] + v
            if not math.isfinite(v):
                raise c.error(p, f"expected a finite value, found {fmt(v)} at t = {t:.6g} s")
            if not lo[k] < xd < hi[k]:
                raise c.error(
                    p,
                    f"the desired trajectory leaves the task region: x_d[{k}](t) = "
                    f"{fmt(constant[k])} + ({expr.text}) = {fmt(xd)} at t = {t:.6g} s is "
                    f"not strictly between lower[{k}] = {fmt(lo[k])} and upper[{k}] = "
                    f"{fmt(hi[k])} (the task region)",
                )


def _repeats(chk: Checker, tp: str, task: TaskRegion, exprs: list[Expression], period: float,
             common_period: float | None) -> None:
    """x_v must repeat with its period: the metrics use the last period of a run and the
    firmware evaluates the law at t modulo the period (time resolution of long runs)."""
    c = chk
    lo, hi = task.lower, task.upper
    scale = max(hi[k] - lo[k] for k in range(len(lo)))
    checks = [(period, f"{tp}.period", "its period")]
    if common_period is not None and common_period != period:
        checks.append((common_period, f"{tp}.period",
                       f"the period of feature point 0, trajectory[0].period = "
                       f"{fmt(common_period)} (every point's trajectory must repeat with it)"))
    for per, path, what in checks:
        for k, expr in enumerate(exprs):
            for j in range(TRAJECTORY_SAMPLES):
                t = period * j / TRAJECTORY_SAMPLES
                try:
                    a, b = expr.evaluate({"t": t}), expr.evaluate({"t": t + per})
                except ExpressionError as exc:
                    raise c.expr_error(f"{tp}.varying[{k}]", exc) from None
                if not abs(b - a) <= PERIODIC_TOLERANCE * scale:
                    raise c.error(
                        path,
                        f"the trajectory does not repeat with {what}: x_v[{k}](t) = "
                        f"{expr.text} is {fmt(a)} at t = {t:.6g} s and {fmt(b)} at "
                        f"t + {fmt(per)} s (expected x_v(t + period) = x_v(t))",
                    )
