"""`regfb verify`: the generated code against the symbolic model, derivatives against finite
differences, and finiteness at the singular configurations.

Checks (each with its measured worst error, see :mod:`regfb_codegen.testing` for the metric):

- generated Python and generated C equal the symbolic ``controller``, ``diagnostics`` and
  ``plant`` over random states (tolerance ``1e-12``), and at the singular configurations;
- every output of ``controller`` and ``diagnostics`` is finite at the singular configurations;
- ``J_x``, ``J_r`` (Eqs. 3-4), ``de_x`` (41), ``de_r`` (33), ``dw/dx`` (A.1) and ``qdd_r``
  (the time derivative of Eq. 53 along the motion) against central finite differences
  (tolerance ``1e-5``: step 1e-6 gives truncation ~1e-12 and round-off ~1e-10 relative, the rest
  is the margin for potentials with powers up to N^2 = 16).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .model import GENERATED_FUNCTIONS, Model
from .testing import (
    Comparison,
    casadi_callable,
    check_jacobian_fd,
    compare_with_symbolic,
    sample_inputs,
    singular_configurations,
)

__all__ = ["VerifyReport", "verify", "GENERATED_TOL", "FD_TOL"]

GENERATED_TOL = 1e-12
FD_TOL = 1e-5


@dataclass
class VerifyReport:
    """All comparisons of one ``verify`` run and their tolerances."""

    spec: str
    samples: int
    generated: dict[str, Comparison] = field(default_factory=dict)
    singular: dict[str, Comparison] = field(default_factory=dict)
    derivatives: dict[str, Comparison] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return (
            all(c.ok(GENERATED_TOL) for c in self.generated.values())
            and all(c.ok(GENERATED_TOL) for c in self.singular.values())
            and all(c.ok(FD_TOL) for c in self.derivatives.values())
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec,
            "samples": self.samples,
            "passed": self.passed,
            "tolerances": {"generated": GENERATED_TOL, "finite_differences": FD_TOL},
            "generated": {k: v.as_dict() for k, v in self.generated.items()},
            "singular": {k: v.as_dict() for k, v in self.singular.items()},
            "derivatives": {k: v.as_dict() for k, v in self.derivatives.items()},
        }

    def lines(self) -> list[str]:
        out = [f"verify {self.spec}: {self.samples} random samples"]
        for title, group, tol in (
            ("generated vs symbolic", self.generated, GENERATED_TOL),
            ("singular configurations", self.singular, GENERATED_TOL),
            ("derivatives vs finite differences", self.derivatives, FD_TOL),
        ):
            out.append(f"  {title} (tol {tol:.0e}):")
            for k, c in group.items():
                flag = "ok  " if c.ok(tol) else "FAIL"
                extra = f", {c.nonfinite} non-finite" if c.nonfinite else ""
                out.append(f"    {flag} {k:<28} max error {c.worst:.2e} ({c.samples} samples{extra})")
        out.append("PASSED" if self.passed else "FAILED")
        return out


def _fd_checks(model: Model, count: int, seed: int) -> dict[str, Comparison]:
    fns = model.functions
    rng = np.random.default_rng(seed)
    q = sample_inputs(model, "kinematics", count, seed)[0]
    out: dict[str, Comparison] = {}
    kin = fns["kinematics"]
    out["J_x"] = check_jacobian_fd(casadi_callable(kin, "x"), casadi_callable(kin, "J_x"), q, name="J_x")
    out["J_r"] = check_jacobian_fd(casadi_callable(kin, "r"), casadi_callable(kin, "J_r"), q, name="J_r")
    x_pts = np.array([np.array(kin(qi)[0]).ravel() for qi in q])
    r_pts = np.array([np.array(kin(qi)[2]).ravel() for qi in q])
    kp, ax, ar = model.spec.controller.k_p, model.spec.controller.alpha_x, model.spec.controller.alpha_r
    pot_x, pot_r, wgt = fns["potential_x"], fns["potential_r"], fns["weight"]
    des = fns["desired"]
    # de_x against FD of P_D/(k_p alpha_x) in x with x_d held fixed (Eq. 41)
    errs = []
    for xi in x_pts:
        xd = np.array(des(xi, rng.uniform(0, 30))[0]).ravel()
        errs.append(check_jacobian_fd(
            lambda v, xd=xd: np.array(pot_x(v, xd)[0]).ravel() / (kp * ax),
            lambda v, xd=xd: np.array(pot_x(v, xd)[1]).reshape(1, -1), xi, name="de_x"))
    out["de_x"] = _merge("de_x", errs)
    out["de_r"] = check_jacobian_fd(
        lambda v: np.array(pot_r(v)[0]).ravel() / (kp * ar),
        lambda v: np.array(pot_r(v)[1]).reshape(1, -1), r_pts, name="de_r")
    out["dw_dx"] = check_jacobian_fd(casadi_callable(wgt, "w"), casadi_callable(wgt, "dw_dx"), x_pts,
                                     name="dw_dx")
    # qdd_r = d/dt qd_r(q(t), t) along q(t) = q + t qd
    qd_ref, qdd_ref = fns["qd_ref"], fns["qdd_ref"]
    errs = []
    for qi in q:
        qd = rng.uniform(-2, 2, model.n)
        t0 = rng.uniform(0, 30)
        errs.append(check_jacobian_fd(
            lambda s, qi=qi, qd=qd, t0=t0: np.array(qd_ref(qi + s[0] * qd, t0 + s[0])).ravel(),
            lambda s, qi=qi, qd=qd, t0=t0: np.array(qdd_ref(qi, qd, t0)).reshape(-1, 1),
            [0.0], name="qdd_r"))
    out["qdd_r"] = _merge("qdd_r", errs)
    return out


def _merge(name: str, parts: list[Comparison]) -> Comparison:
    c = Comparison(name=name, samples=len(parts))
    c.max_error[name] = max((p.worst for p in parts), default=0.0)
    c.nonfinite = sum(p.nonfinite for p in parts)
    return c


def verify(
    model: Model,
    samples: int = 10_000,
    generated_dir: str | Path | None = None,
    backends: tuple[str, ...] = ("python", "c"),
    fd_samples: int = 300,
    seed: int = 0,
) -> VerifyReport:
    """Run every check of this module and return the report (it does not raise on failure)."""
    from .backends import load_backend

    rep = VerifyReport(spec=model.name, samples=samples)
    qs = singular_configurations(model)
    for kind in backends:
        be = load_backend(model, kind, generated_dir)
        for fname in GENERATED_FUNCTIONS:
            rep.generated[f"{kind}.{fname}"] = compare_with_symbolic(model, be, fname, samples, seed)
        for fname in ("controller", "diagnostics"):
            inputs = sample_inputs(model, fname, len(qs), seed + 1, q=qs)
            rep.singular[f"{kind}.{fname}"] = compare_with_symbolic(model, be, fname, inputs=inputs)
    rep.derivatives = _fd_checks(model, fd_samples, seed)
    return rep
