"""The lint's options as one frozen value: sample counts, seed, joint window and thresholds.

:func:`regfb_codegen.checks.lint.lint` takes these as keyword arguments (its signature is the
public API) and builds a :class:`LintSettings`; every check reads its thresholds from there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from regfb_codegen.checks.lint.report import SEVERITIES

__all__ = ["LintSettings"]


@dataclass(frozen=True)
class LintSettings:
    """The options of one lint run (the parameters of :func:`regfb_codegen.checks.lint.lint`).

    Parameters
    ----------
    samples : int
        Uniform joint-space samples; the boundary, x-space and search sample counts scale with it.
    seed : int
        Seed of every random choice (the report is deterministic for a given seed).
    q_range : sequence of (lo, hi), optional
        Joint window per joint; None for one turn per joint around the spec's joint bands
        (checked against the robot when the context is built).
    t_samples : int
        Times per trajectory period for the time-dependent checks.
    cond_min : float
        Threshold of ``sigma_min / sigma_max`` of J_x and J_r.
    det_margin : float
        Threshold of ``det(I - J_x^+ A J_x)`` (Eq. 53).
    overlap_min : float
        Smallest accepted overlap margin at r/x boundaries.
    equilibrium_starts : int
        Uniform starts of the equilibrium search.
    plateau_rel : float
        A plateau is where ``|g| < plateau_rel * g_ref``.
    unstable_severity : str
        Severity of an unstable equilibrium that is not the saddle of Remark 5(iv), one of
        :data:`~regfb_codegen.checks.lint.report.SEVERITIES`.
    waivers : bool
        Apply the spec's ``lint.accept`` waivers to the report.
    sampled_rho_max : float
        Threshold of ``T rho(dq_r/dq)`` of the ``sampled_loop`` check (T the control period).
    sampled_severity : str
        Severity of a ``sampled_loop`` finding above the threshold, one of
        :data:`~regfb_codegen.checks.lint.report.SEVERITIES` (default "warning": a property of
        the discrete implementation, not a condition of the continuous-time theorem).

    Raises
    ------
    ValueError
        When ``unstable_severity`` or ``sampled_severity`` is not a severity.
    """

    samples: int = 4000
    seed: int = 0
    q_range: Sequence[tuple[float, float]] | None = None
    t_samples: int = 48
    cond_min: float = 1e-3
    det_margin: float = 0.05
    overlap_min: float = 0.0
    equilibrium_starts: int = 150
    plateau_rel: float = 1e-4
    unstable_severity: str = "warning"
    waivers: bool = True
    sampled_rho_max: float = 0.5
    sampled_severity: str = "warning"

    def __post_init__(self) -> None:
        for name in ("unstable_severity", "sampled_severity"):
            if getattr(self, name) not in SEVERITIES:
                raise ValueError(f"{name} must be one of {SEVERITIES}")
