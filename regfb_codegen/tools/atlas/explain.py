"""Explain the runs that do not converge by the lint's findings (:mod:`regfb_codegen.checks.lint`).

A finding explains a run when its condition can stop or break the closed loop and its witness
is where the run ended:

* a run (diverged or not) whose own ``det(I - J_x^+ A J_x)`` fell to the lint's ``det_margin``
  or below (``det_B_min``: on the diagnostics grid and on every one of the last samples before a
  stop), where the lint found that determinant <= its margin: the ``det_B`` finding with the
  smallest determinant (the matrix inverted in Eq. 53 is singular or nearly so). A diverged run
  whose determinant stayed above the margin is not explained by it, even when it stopped inside
  a weight band (``weight_band_end``): a loop that blows up flies through the bands in its last
  samples, so where it stops says nothing of why;
* a diverged run whose determinant stayed above the margin, whose ``rho_end`` (the largest
  ``T rho(dq_r/dq)`` at its start and its last samples before the stop, the measure of the
  lint's ``sampled_loop``) exceeds the threshold of a ``sampled_loop`` violation: an instability
  of the sampled loop there (on Sec. 5.1 the same starts converge in the continuous-time loop,
  README);
* ``stalled``, ``unsettled`` and ``converged_late``: the ``equilibrium`` (an unstable equilibrium,
  the saddle of Remark 5(iv)) or ``plateau`` (a flat band) finding whose witness is nearest to the
  run's end, in joint space (the difference of a continuous joint's angles wrapped into
  ``(-pi, pi]``) within ``q_radius``, else in task space within ``x_radius``; for a plateau
  the distance is to its box of joint intervals (its ``measured.intervals``, the flat band's
  extent), 0 inside;
* ``limits_exceeded``: the limit itself (no lint finding).

Anything else is reported as unexplained.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["explain", "EXPLAINING"]

#: Conditions of the lint that can explain a run that does not converge.
EXPLAINING: tuple[str, ...] = ("det_B", "sampled_loop", "equilibrium", "plateau")


def _qdist(a: np.ndarray, b: np.ndarray, continuous: tuple[bool, ...]) -> float:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    for j, c in enumerate(continuous):
        if c:
            d[j] = math.remainder(float(d[j]), 2 * math.pi)
    return float(np.linalg.norm(d))


def _det_value(f: Any) -> float:
    for key in ("det_B", "det_min"):
        v = f.measured.get(key) if isinstance(f.measured, dict) else None
        if isinstance(v, (int, float)):
            return float(v)
    return 0.0


def _box_distance(q: np.ndarray, intervals: Any, continuous: tuple[bool, ...]) -> float:
    """Joint-space distance of ``q`` to a plateau's box of joint intervals (0 inside; a
    continuous joint's angle compared modulo 2 pi); infinite without a box."""
    if not isinstance(intervals, (list, tuple)) or len(intervals) != q.size:
        return math.inf
    d2 = 0.0
    for j, ivs in enumerate(intervals):
        v = float(q[j])
        best = math.inf
        for lo, hi in ivs:
            if continuous[j]:
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                off = abs(math.remainder(v - mid, 2 * math.pi))
                best = min(best, max(0.0, off - half))
            else:
                best = min(best, max(0.0, lo - v, v - hi))
        d2 += best * best
    return math.sqrt(d2)


def explain(model: Any, findings: list[Any], outcome: str, row: dict[str, Any], *,
            q_radius: float = 0.3, x_radius: float | None = None) -> dict[str, Any]:
    """The lint finding that explains one run, or why none does.

    Parameters
    ----------
    model : Model
        The built model (which joints are continuous).
    findings : list of Finding
        The lint's findings (:func:`regfb_codegen.checks.lint.lint`).
    outcome : str
        The run's class (:mod:`regfb_codegen.tools.atlas.classify`).
    row : dict
        ``q_end``, ``x_end`` (arrays), ``det_B_min`` and (diverged runs) ``rho_end`` of the run.
    q_radius : float
        Joint-space distance [rad] within which a witness explains a stop.
    x_radius : float, optional
        Task-space distance, default 5 % of the largest side of the task region (Eq. 27).

    Returns
    -------
    dict
        ``explanation`` (``"lint: <condition>: <message>"``, ``"limit"``, ``"unexplained"`` or
        ``""`` for a run that converges, late or not), ``explained_by`` (the condition or ``""``) and
        ``witness_distance`` (NaN when not a witness).
    """
    if outcome in ("converged", "converged_late"):
        return {"explanation": "", "explained_by": "", "witness_distance": float("nan")}
    if outcome == "limits_exceeded":
        return {"explanation": "limit", "explained_by": "limit", "witness_distance": float("nan")}
    if x_radius is None:
        sides = [float(u - lo) for ft in model.spec.features
                 for lo, u in zip(ft.task.lower, ft.task.upper, strict=True)]
        x_radius = 0.05 * max(sides)
    det_min = row.get("det_B_min")
    det_b = [f for f in findings if f.condition == "det_B" and f.severity != "info"]
    margin = max((float(f.measured.get("threshold", 0.0)) for f in det_b), default=0.0)
    low = det_min is not None and math.isfinite(det_min) and det_min <= margin
    if det_b and low:
        f = min(det_b, key=_det_value)
        return {"explanation": f"lint: det_B: {f.message}", "explained_by": "det_B",
                "witness_distance": float("nan")}
    rho_end = row.get("rho_end")
    sampled = [f for f in findings if f.condition == "sampled_loop" and f.severity != "info"]
    if outcome == "diverged" and sampled and rho_end is not None and math.isfinite(rho_end):
        f = sampled[0]
        limit = float(f.measured.get("threshold", math.inf))
        if rho_end > limit:
            return {"explanation": f"lint: sampled_loop: T rho = {rho_end:.3g} > {limit:g} on "
                                   f"this run; {f.message}",
                    "explained_by": "sampled_loop", "witness_distance": float("nan")}
    if outcome == "diverged":
        return {"explanation": "unexplained", "explained_by": "",
                "witness_distance": float("nan")}
    cont = model.spec.robot.continuous
    q_end = np.asarray(row.get("q_end"), dtype=float)
    x_end = np.asarray(row.get("x_end"), dtype=float)
    best: tuple[float, Any, str] | None = None
    for f in findings:
        if f.condition not in ("equilibrium", "plateau"):
            continue
        wq, wx = f.witness.get("q"), f.witness.get("x")
        dq = math.inf
        if f.condition == "plateau" and np.all(np.isfinite(q_end)):
            dq = _box_distance(q_end, f.measured.get("intervals"), cont)
        if wq is not None and np.all(np.isfinite(q_end)):
            dq = min(dq, _qdist(q_end, np.asarray(wq, dtype=float), cont))
        if dq <= q_radius and (best is None or best[2] == "x" or dq < best[0]):
            best = (dq, f, "q")  # a joint-space match beats any task-space one
        elif wx is not None and np.all(np.isfinite(x_end)) and len(wx) == x_end.size:
            dx = float(np.linalg.norm(x_end - np.asarray(wx, dtype=float)))
            if dx <= x_radius and (best is None or (best[2] == "x" and dx < best[0])):
                best = (dx, f, "x")
    if best is None:
        return {"explanation": "unexplained", "explained_by": "",
                "witness_distance": float("nan")}
    d, f, space = best
    return {"explanation": f"lint: {f.condition}: {f.message} (witness {d:.3g} away in {space})",
            "explained_by": f.condition, "witness_distance": d}
