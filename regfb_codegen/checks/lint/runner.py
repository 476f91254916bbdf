"""Run the registered checks on a model: :func:`lint`, the public entry point of ``regfb lint``.

Builds the :class:`~regfb_codegen.checks.lint.context.LintContext` once, runs every check of
:data:`~regfb_codegen.checks.lint.registry.CHECKS` in order, times each, and collects the
findings and the sampling into a :class:`~regfb_codegen.checks.lint.report.LintReport`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from regfb_codegen.checks.lint.context import Check, LintContext
from regfb_codegen.checks.lint.registry import CHECKS
from regfb_codegen.checks.lint.report import Finding, LintReport
from regfb_codegen.checks.lint.settings import LintSettings
from regfb_codegen.checks.lint.waivers import apply_waivers
from regfb_codegen.model.model import Model

__all__ = ["lint", "run_checks"]


def run_checks(model: Model, settings: LintSettings,
               checks: Sequence[Check] = CHECKS) -> LintReport:
    """Run ``checks`` in order on one context built from ``model`` and ``settings``.

    Parameters
    ----------
    model : Model
        A built model.
    settings : LintSettings
        The options of the run.
    checks : sequence of Check
        The checks, in order (default all, :data:`~regfb_codegen.checks.lint.registry.CHECKS`).

    Returns
    -------
    LintReport
    """
    ctx = LintContext(model, settings)
    timing = {"sampling": ctx.sampling_time}
    findings: list[Finding] = []
    for check in checks:
        t1 = time.perf_counter()
        findings.extend(check.run(ctx))
        timing[check.name] = time.perf_counter() - t1
    elapsed = time.perf_counter() - ctx.started
    geo = ctx.geo
    sampling: dict[str, Any] = {
        "q_range": [tuple(map(float, r)) for r in ctx.q_range],
        "joint_samples": int(ctx.du["q"].shape[0]),
        "boundary_samples": int(ctx.db["q"].shape[0]),
        "boundary_levels": {
            (geo.h_labels[k].name if kind == "h" else geo.f_labels[k].name): int(Q.shape[0])
            for kind, k, Q in ctx.boundaries
        },
        "t_samples": ctx.t_samples,
        "period": ctx.period,
        "equilibrium_starts": ctx.stats.get("equilibrium_starts", 0),
        "g_ref": ctx.stats.get("g_ref"),
        "thresholds": {"cond_min": settings.cond_min, "det_margin": settings.det_margin,
                       "overlap_min": settings.overlap_min, "plateau_rel": settings.plateau_rel,
                       "sampled_rho_max": settings.sampled_rho_max},
        "timing_s": {k: round(v, 3) for k, v in timing.items()},
    }
    report = LintReport(ctx.spec.name, findings, sampling, elapsed)
    return apply_waivers(report, ctx.spec.lint.accept) if settings.waivers else report


def lint(
    model: Model,
    samples: int = 4000,
    seed: int = 0,
    *,
    q_range: Sequence[tuple[float, float]] | None = None,
    t_samples: int = 48,
    cond_min: float = 1e-3,
    det_margin: float = 0.05,
    overlap_min: float = 0.0,
    equilibrium_starts: int = 150,
    plateau_rel: float = 1e-4,
    unstable_severity: str = "warning",
    waivers: bool = True,
    sampled_rho_max: float = 0.5,
    sampled_severity: str = "warning",
) -> LintReport:
    """Check the conditions of the global-convergence theorem on ``model``
    (:mod:`regfb_codegen.checks.lint`).

    Parameters
    ----------
    model : Model
        A built model (:func:`regfb_codegen.build`).
    samples : int
        Uniform joint-space samples; the boundary, x-space and search sample counts scale with it.
    seed : int
        Seed of every random choice (the report is deterministic for a given seed).
    q_range : sequence of (lo, hi), optional
        Joint window per joint; default one turn per joint (module docstring).
    t_samples : int
        Times per trajectory period for the task-region and det_B checks.
    cond_min : float
        Threshold of ``sigma_min / sigma_max`` of J_x and J_r.
    det_margin : float
        Threshold of ``det(I - J_x^+ A J_x)`` (Eq. 53).
    overlap_min : float
        Smallest accepted overlap margin at r/x boundaries (x units at r-boundaries, r units at
        x-boundaries).
    equilibrium_starts : int
        Uniform starts of the equilibrium search (half as many more on region boundaries), each
        at four frozen times.
    plateau_rel : float
        A plateau is where ``|g| < plateau_rel * g_ref``.
    unstable_severity : str
        Severity of an unstable equilibrium that is not the saddle of Remark 5(iv) (default
        "warning": it attracts no motion, but an arm at rest exactly there stays).
    waivers : bool
        Apply the spec's ``lint.accept`` waivers (:mod:`regfb_codegen.checks.lint.waivers`);
        False reports every finding unwaived.
    sampled_rho_max : float
        Threshold of ``T rho(dq_r/dq)`` (``sampled_loop``; T = 1 / ``simulation.rate_hz``).
    sampled_severity : str
        Severity of a ``sampled_loop`` finding above the threshold (default "warning": the
        sampled loop is the implementation's, the theorem is continuous-time).

    Returns
    -------
    LintReport
        ``.findings``, ``.ok`` (no violation that is not waived), ``.as_dict()``, ``.lines()``.

    Raises
    ------
    ValueError
        When ``unstable_severity`` or ``sampled_severity`` is not a severity or ``q_range`` is not one ``(lo, hi)``
        pair with ``lo < hi`` per joint.
    """
    settings = LintSettings(
        samples=samples, seed=seed, q_range=q_range, t_samples=t_samples, cond_min=cond_min,
        det_margin=det_margin, overlap_min=overlap_min, equilibrium_starts=equilibrium_starts,
        plateau_rel=plateau_rel, unstable_severity=unstable_severity, waivers=waivers,
        sampled_rho_max=sampled_rho_max, sampled_severity=sampled_severity,
    )
    return run_checks(model, settings)
