"""`regfb lint`: check the conditions the global-convergence theorem relies on, by sampling.

The theorem of Sec. 4 (Remarks 2, 5, 6 and Appendix B) needs geometric conditions that neither
the loader nor a simulation checks everywhere. :func:`lint` samples the joint space (uniformly
over a window, plus configurations projected onto every region boundary) and, for the conditions
that live in x-space, the x-space regions themselves and the trajectory over one period. Every
check works on the model's functions (``kinematics``, ``potential_x``, ``potential_r``,
``weight``, ``desired``) and on the spec's region functions (:mod:`regfb_codegen.symbolic.regions`), so it
is independent of how the robot's kinematics are built.

Definitions (``s_k = +1`` for an external r-component, ``-1`` for an internal one)

- **r-feedback acts** at q where some component has ``s_k h_k(r(q)) > 0`` (inside an external
  region, ``h_E > 0``, Eq. 18, or an internal one, ``h_I < 0``, Eq. 19). These are exactly the
  open sets where ``P_R`` (28)-(29) is not constant; the boundary ``h = 0`` is excluded because
  ``Delta eps_r`` of (33) carries the factor ``h^(N-1)`` and vanishes there.
- **x-feedback acts (is feasible)** at q where, for every feature i, ``f_Ei(x_i) < 0`` and every
  ``f_Iij(x_i) > 0`` (Eqs. 20-21), open sets again.
- **Covered**: r-feedback acts or x-feedback acts. Points where a feedback acts but its gradient
  vanishes (the centre of an r-region, a saddle) are not coverage gaps; the equilibrium search
  reports them.
- **Margins** are first-order distances to a boundary, ``g / |grad g|``: in joint space for
  coverage (rad for revolute joints), in x for the overlap at r-boundaries, in r for the overlap
  at x-boundaries.
- ``g(q, t) = k_p (alpha_x J_x' Delta eps_x + alpha_r J_r' Delta eps_r)``, the gradient in q of
  ``U = P_D(x(q); x_d) + P_R(r(q))`` with ``x_d = x_d(x(q), t)`` held (Eq. 41); its square is the
  second term of (59). An **equilibrium** is a zero of g away from x_d (t frozen); ``g_ref`` is the
  median of ``|g|`` over the uniform joint samples (at t = 0), the scale of "tiny".

Conditions (finding ``condition`` names), each finding with a witness ``{q, x, t}``:

``coverage``
    every sampled configuration is covered. Violation: an uncovered sample (the deepest in the gap).
``overlap``
    Remark 2, one finding per boundary: on an r-boundary ``h_k = 0`` not inside another r-region,
    x-feedback acts; on an x-boundary ``f_E = 0`` or ``f_I = 0``, r-feedback acts; the smallest
    margin is reported. Violation: margin <= ``overlap_min``.
``conditioning_x``, ``conditioning_r``
    ``sigma_min/sigma_max`` of J_x where x-feedback acts or w > 0, of J_r where r-feedback acts,
    sampled then minimised locally (SLSQP inside the set). Violation: below ``cond_min``. With
    several feature points also the rows of J_x of each point where that point's x-feedback acts
    or ``w_i > 0`` (measured ``feature``). For an image variable the witness's Jacobian is split
    as ``J = (dx/dp) J_p``, the camera's interaction matrix restricted to the point's coordinates
    times the point Jacobian, each with its ratio (``camera_factor_ratio``,
    ``point_jacobian_ratio``), so that a singular J_x is traced to the camera or to the arm.
``task_region``
    Remark 5(ii): ``f_Ti(x; x_d(x, t)) <= 0`` on the external reference region ``f_Eri <= 0``
    (its boundary and interior) for t over one period. Violation: ``f_T > 0`` at a reachable x
    (a "warning" if no such x is reachable); the message says whether some x is outside the task
    region at every t.
``weight_region``
    Eq. (47) / (B.6): ``w = 0`` wherever ``f_Er > 0`` and wherever ``f_Ir <= 0`` (x-space samples
    of the weight and reference regions and the images of the joint samples), and ``w = 0``
    wherever r-feedback acts (with several feature points every ``w_i``: the cross term
    ``x_a' J_x^+' J_r' Delta eps_r`` of (B.5) couples all points to the one r). Violation, or
    "warning" when the region opts out with
    ``weight.beyond_reference_region: true``, with the measured consequence: the largest
    ``|dP_E/dx|`` of (35) (``|dP_Iij/dx|`` of (38)) where w > 0 outside (inside) the reference
    region, and the largest ``w |dP/dx|``.
``det_B``
    Eq. (53) inverts ``B = I - J_x^+ A J_x``; with ``J_x J_x^+ = I``, ``det B = det(I - A(x, t))``
    (``= 1 - dw/dx' u``), sampled on each weight band (where ``dw/dx != 0``) for t over one
    period, then minimised (Nelder-Mead); one finding per band. Violation: ``det B <=
    det_margin`` at a reachable x. (Where J_x is singular the controller's guarded pseudo-inverse
    differs; ``conditioning_x`` reports those places.)
``equilibrium``
    zeros of g away from x_d, found by Levenberg-Marquardt on g = 0 from many starts (uniform,
    on the boundaries and deepest inside every region; t frozen at 0, T/4, T/2, 3T/4), grouped
    by the sides of the region boundaries they lie on, and classified:
    a non-zero regional error that its own Jacobian maps to zero (``J' Delta eps = 0``, a
    singular J) is a violation; otherwise the Hessian of U decides: negative curvature at the
    saddle of Remark 5(iv) (``f_I >= 0 > f_Ir``) is "info", negative curvature elsewhere (e.g.
    the centre of an r-region where ``grad h = 0``, the tops of the joint potentials (7)-(8): at
    rest there ``tau = Y_d theta_hat``) is an unstable equilibrium, "warning" by default
    (``unstable_severity``); no negative curvature and U rising all around is a spurious local
    minimum, a violation; U level or falling nearby is flat ground (counted under ``plateau``).
    A message says when the r- and x-terms cancel each other rather than both vanish.
``task_inside_external``
    x-feedback only where x is feasible: the task region (``f_Ti < 0``, where ``P_Ti`` of (39)
    has a gradient) must lie inside the external region ``f_Ei <= 0`` of Eq. (20), else the
    controller asks for x-feedback where x is not measured (outside a camera's field of view:
    measured x-feedback would jump to zero at ``f_E = 0``). Samples: the box ``[lower, upper]``
    that contains every task region, a shell just outside ``f_E = 0`` and the images of the joint
    samples, at every sampled t; x-feedback acts where the feature's ``Delta eps_x`` (the model's
    ``potential_x`` with ``x_d(x, t)``) is non-zero. The reach beyond ``f_E = 0`` is measured
    along the ray from the region's centre (bisection). Violation for an image x (a reachable
    witness), "warning" for a Cartesian or joint x (x is computed from q there, but Eq. 20 makes
    ``f_E <= 0`` the feasible part, e.g. away from a singularity of J_x) or when no such x is
    reachable. (Inside an internal region ``f_I <= 0`` the product of Eq. (40) masks ``P_T``.)
``camera_depth``
    a pinhole camera images points behind it too (mirrored): wherever x-feedback of a point acts
    or ``w_i > 0`` (and, for an image r, wherever r-feedback acts) the point must be in front of
    the camera, depth ``Z > 0`` in the camera frame. Violation: a joint or boundary sample with
    ``Z <= 0`` there.
``plateau``
    the uniform samples (t = 0) with ``|g| < plateau_rel * g_ref`` away from x_d, with the search
    end points on flat ground, split into connected pieces of the joint window: "warning" with
    the extent of each piece of at least 3 members (the arm must coast across it; e.g. the band
    after the joint region of the 5.1 spec, where ``P_R`` and ``P_E`` both have zero slope for
    N = 4, or a part of the reference region outside the task region).

Every x-space check is done per feature point i (findings carry ``measured["feature"]``); with
several points the x-space samples put the other points at their external centres (where their
weights are 1 and their blocks of A vanish) and the witness's inverse kinematics targets only
point i (the others go where the arm takes them, :meth:`_Lint.wx`). Region labels are
``desired.external[0].f_E`` for one point and ``desired[i].external[0].f_E`` for several.
Image variables need nothing else: every check works on the model's functions and on the region
functions in image coordinates, and the tolerances in x scale with the size of the x-regions.
The new checks (``task_inside_external``, ``camera_depth``) draw from their own random stream
and run last, so the findings of the other checks do not depend on them.

When a condition holds, an "info" finding reports its tightest sample. ``LintReport.ok`` is
false when any finding is a violation (``regfb lint`` exits 1).

The joint window: every joint is sampled over one turn, ``[c - pi, c + pi]``, with c the
midpoint of the joint bands of the spec on that joint (0 when there are none), so that each
configuration of a revolute joint appears once and a joint region centred at pi is not cut at
+-pi. A robot with prismatic joints or joint limits passes ``q_range``. The r-regions are
evaluated at the sampled (unwrapped) q, as the controller does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from regfb_codegen.model.model import Model
from regfb_codegen.spec.types import JointRegion
from regfb_codegen.symbolic.potentials import external_potential, internal_potential
from regfb_codegen.symbolic.regions import (
    reaching_components,
    superellipse,
    task_function,
    unit_superellipse_points,
)

__all__ = ["Finding", "LintReport", "lint", "SEVERITIES", "CONDITIONS"]

SEVERITIES = ("violation", "warning", "info")
CONDITIONS = (
    "coverage",
    "overlap",
    "conditioning_x",
    "conditioning_r",
    "task_region",
    "weight_region",
    "det_B",
    "equilibrium",
    "plateau",
    "task_inside_external",
    "camera_depth",
)
_EQ_TIMES = (0.0, 0.25, 0.5, 0.75)  # fractions of the period at which t is frozen


# ----------------------------------------------------------------------------- report
@dataclass(frozen=True)
class Finding:
    """One result of the lint: the condition, its severity, a message and a witness.

    ``witness`` is ``{"q": [...] | None, "x": [...] | None, "t": float | None}`` (q is None when
    an x-space witness is not reachable); ``measured`` holds the numbers behind the message.
    """

    condition: str
    severity: str
    message: str
    witness: dict[str, Any]
    measured: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "condition": self.condition,
            "severity": self.severity,
            "message": self.message,
            "witness": _jsonable(self.witness),
            "measured": _jsonable(self.measured),
        }


@dataclass
class LintReport:
    """All findings of one lint run; ``ok`` is false when any finding is a violation."""

    spec: str
    findings: list[Finding]
    sampling: dict[str, Any]
    elapsed: float

    @property
    def ok(self) -> bool:
        return not any(f.severity == "violation" for f in self.findings)

    def by_condition(self, condition: str) -> list[Finding]:
        return [f for f in self.findings if f.condition == condition]

    def violations(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "violation"]

    def counts(self) -> dict[str, int]:
        return {s: sum(f.severity == s for f in self.findings) for s in SEVERITIES}

    def as_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec,
            "ok": self.ok,
            "counts": self.counts(),
            "findings": [f.as_dict() for f in self.findings],
            "sampling": _jsonable(self.sampling),
            "elapsed_s": round(self.elapsed, 3),
        }

    def lines(self) -> list[str]:
        s = self.sampling
        out = [
            f"lint {self.spec}: {s.get('joint_samples')} joint samples + "
            f"{s.get('boundary_samples')} on region boundaries, {s.get('t_samples')} times "
            f"per period, {s.get('equilibrium_starts')} equilibrium starts ({self.elapsed:.1f} s)",
            "  joint window: " + ", ".join(
                f"q{i + 1} in [{lo:.4g}, {hi:.4g}]" for i, (lo, hi) in enumerate(s["q_range"])
            ),
        ]
        order = {sev: k for k, sev in enumerate(SEVERITIES)}
        for f in sorted(self.findings, key=lambda f: order[f.severity]):
            out.append(f"  {f.severity.upper():<9} {f.condition}: {f.message}")
            if any(f.witness.get(k) is not None for k in ("q", "x", "t")):
                out.append(f"            witness {_fmt_witness(f.witness)}")
        c = self.counts()
        verdict = "OK" if self.ok else "VIOLATIONS"
        out.append(f"{verdict}: {c['violation']} violation(s), {c['warning']} warning(s), "
                   f"{c['info']} info")
        return out


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else str(f)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _num(v: float) -> str:
    return f"{round(float(v), 12) + 0.0:.4g}"


def _fmt_vec(v: Any) -> str:
    if v is None:
        return "None"
    return "[" + ", ".join(f"{float(a):.6g}" for a in v) + "]"


def _fmt_witness(w: dict[str, Any]) -> str:
    parts = [f"q={_fmt_vec(w.get('q'))}", f"x={_fmt_vec(w.get('x'))}"]
    if w.get("t") is not None:
        parts.append(f"t={float(w['t']):.6g}")
    return " ".join(parts)


def _witness(q: Any = None, x: Any = None, t: Any = None) -> dict[str, Any]:
    return {
        "q": None if q is None else [float(a) for a in np.ravel(q)],
        "x": None if x is None else [float(a) for a in np.ravel(x)],
        "t": None if t is None else float(t),
    }


# ----------------------------------------------------------------------------- symbolic parts
class _Evaluator:
    """Column-wise evaluation of CasADi functions with ``Function.map`` (maps cached)."""

    def __init__(self) -> None:
        self._maps: dict[tuple[int, int], ca.Function] = {}

    def __call__(self, f: ca.Function, *args: Any) -> list[np.ndarray]:
        """Evaluate ``f`` on N samples: each argument is an (N, k) array (one row per sample)
        or a constant (broadcast). Output j comes back as (N, rows) for column outputs, else
        (N, rows, cols)."""
        arrs = [np.asarray(a, dtype=float) for a in args]
        N = max((a.shape[0] for a in arrs if a.ndim == 2), default=1)
        if N == 0:
            return [np.zeros((0, f.size1_out(j)) if f.size2_out(j) == 1 else
                             (0, f.size1_out(j), f.size2_out(j))) for j in range(f.n_out())]
        cols = []
        for j, a in enumerate(arrs):
            if a.ndim == 2:
                cols.append(ca.DM(a.T))
            else:
                v = np.broadcast_to(np.atleast_1d(a), (f.size1_in(j),))
                cols.append(ca.DM(np.tile(v[:, None], (1, N))))
        key = (id(f), N)
        fm = self._maps.get(key)
        if fm is None:
            fm = f.map(N)
            self._maps[key] = fm
        res = fm(*cols)
        if not isinstance(res, (list, tuple)):
            res = [res]
        out = []
        for j, r in enumerate(res):
            a = np.array(r)
            rows, c2 = f.size1_out(j), f.size2_out(j)
            if c2 == 1:
                out.append(a.T.reshape(N, rows))
            else:
                out.append(a.reshape(rows, N, c2).transpose(1, 0, 2))
        return out


@dataclass(frozen=True)
class _Label:
    """One scalar region function: where it comes from and what its sign means."""

    name: str  # e.g. "reaching.external[0]" or "desired.external[0].f_Er"
    kind: str  # r: "h"; x: "E", "Er", "wE", "wEr", "I", "Ir", "wI", "wIr"
    feature: int = -1
    index: int = -1  # internal region index j (x kinds I*), r component index (h)


class _Geometry:
    """CasADi functions of the region functions, composed with the model's kinematics."""

    def __init__(self, model: Model) -> None:
        spec = model.spec
        fns = model.functions
        n, nx, nr = model.n, model.nx, model.nr
        self.model = model
        q = ca.SX.sym("q", n)
        xs = ca.SX.sym("x", nx)
        rs = ca.SX.sym("r", nr)
        xds = ca.SX.sym("x_d", nx)
        t = ca.SX.sym("t")

        # reaching components, Eqs. (7)-(8), (15), (18)-(19)
        comps = reaching_components(spec.reaching, rs, spec.r.kind == "joint")
        self.h_labels: list[_Label] = []
        counters = {"external": 0, "internal": 0}
        ci = 0
        for reg in spec.reaching:
            side = reg.side
            k0 = counters[side]
            counters[side] += 1
            ncomp = nr if type(reg).__name__ == "BoxRegion" else 1
            for a in range(ncomp):
                suffix = f".axis{a + 1}" if ncomp > 1 else ""
                self.h_labels.append(_Label(f"reaching.{side}[{k0}]{suffix}", "h", index=ci))
                ci += 1
        assert ci == len(comps)
        self.h_sign = np.array([1.0 if c.side == "external" else -1.0 for c in comps])
        H = ca.vertcat(*[c.h for c in comps]) if comps else ca.SX(0, 1)

        # x-region functions per feature, Eqs. (22)-(23), (34), (37), App. A
        dims = [len(ft.external.center) for ft in spec.features]
        offs = np.cumsum([0] + dims)
        self.blocks = [slice(int(offs[i]), int(offs[i + 1])) for i in range(len(dims))]
        fx, self.f_labels = [], []
        dpe, dpi = [], []
        self.internal_flat: dict[tuple[int, int], int] = {}
        N = spec.N
        for i, ft in enumerate(spec.features):
            xb = xs[self.blocks[i]]
            e = ft.external
            multi = len(spec.features) > 1
            p = f"desired[{i}].external[0]" if multi else "desired.external[0]"
            for kind, expr in (
                ("E", superellipse(xb, e.center, e.semi_axes, e.order)),
                ("Er", superellipse(xb, e.center, e.semi_axes, e.order, scale=e.kappa)),
                ("wE", superellipse(xb, e.center, e.weight.semi_axes, e.order)),
                ("wEr", superellipse(xb, e.center, e.weight.semi_axes, e.order,
                                     scale=e.weight.kappa)),
            ):
                fx.append(expr)
                self.f_labels.append(_Label(f"{p}.f_{kind}", kind, feature=i))
            dpe.append(ca.norm_2(ca.gradient(external_potential(xb, e, N), xs)))
            for j, reg in enumerate(ft.internal):
                pj = f"desired[{i}].internal[{j}]" if multi else f"desired.internal[{j}]"
                for kind, expr in (
                    ("I", superellipse(xb, reg.center, reg.semi_axes, reg.order)),
                    ("Ir", superellipse(xb, reg.center, reg.semi_axes, reg.order,
                                        scale=reg.kappa)),
                    ("wI", superellipse(xb, reg.center, reg.weight.semi_axes, reg.order)),
                    ("wIr", superellipse(xb, reg.center, reg.weight.semi_axes, reg.order,
                                         scale=reg.weight.kappa)),
                ):
                    fx.append(expr)
                    self.f_labels.append(_Label(f"{pj}.f_{kind}", kind, feature=i, index=j))
                dpi.append(ca.norm_2(ca.gradient(internal_potential(xb, reg, N), xs)))
                self.internal_flat[(i, j)] = len(dpi) - 1
        Fx = ca.vertcat(*fx)
        w_x, dw_x = fns["weight"](xs)

        kin = fns["kinematics"]
        x_q, Jx_q, r_q, Jr_q = kin(q)
        Hq = ca.substitute(H, rs, r_q) if comps else H
        Fq = ca.substitute(Fx, xs, x_q)
        w_q = fns["weight"](x_q)[0]
        self.f_q = ca.Function(
            "lint_q", [q],
            [x_q, Jx_q, r_q, Jr_q, Hq, ca.jacobian(Hq, q), Fq, ca.jacobian(Fq, q), w_q],
        )
        self.f_x = ca.Function(
            "lint_x", [xs],
            [Fx, ca.jacobian(Fx, xs), w_x, ca.vertcat(*dpe),
             ca.vertcat(*dpi) if dpi else ca.SX(0, 1)],
        )
        self.f_r = ca.Function("lint_r", [rs], [H, ca.jacobian(H, rs)] if comps else [H, H])

        # task region and Eq. (53) in x-space, with x_d = x_d(x, t) of Eq. (49)
        xd_x, _, A_x, _ = fns["desired"](xs, t)
        ft_list = [
            task_function(xs[self.blocks[i]], xds[self.blocks[i]], ft.task)
            for i, ft in enumerate(spec.features)
        ]
        fT = ca.substitute(ca.vertcat(*ft_list), xds, xd_x)
        self.f_xt = ca.Function("lint_xt", [xs, t], [fT, xd_x, A_x, w_x])

        # equilibria: U = P_D(x(q); x_d) + P_R(r(q)), gradient and Hessian with x_d held
        PD, dex = fns["potential_x"](x_q, xds)
        PR, der = fns["potential_r"](r_q)
        U = PD + PR
        g, Hs = ca.gradient(U, q), ca.hessian(U, q)[0]
        xd_q = fns["desired"](x_q, t)[0]
        outs = ca.substitute([U, g, Hs, dex], [xds], [xd_q])
        self.f_eq = ca.Function(
            "lint_eq", [q, t], [outs[0], outs[1], outs[2], x_q, xd_q, outs[3], der, Fq, Hq]
        )
        self.f_xq = ca.Function("lint_xj", [q], [x_q, Jx_q])

        # image variables: per point the factors of J = (dx/dp) J_p and the depth (pinhole)
        self.cam_x = _camera_parts(spec.robot, spec.x, q)
        self.cam_r = _camera_parts(spec.robot, spec.r, q)
        depth_x = [f(q)[2] for f in self.cam_x] if spec.x.kind == "image" else []
        depth_r = [f(q)[2] for f in self.cam_r] if spec.r.kind == "image" else []
        self.depth = ca.Function("lint_depth", [q], [ca.vertcat(ca.SX(0, 1), *depth_x),
                                                     ca.vertcat(ca.SX(0, 1), *depth_r)])

    # -- helpers on the labels
    def f_index(self, kind: str, feature: int | None = None, index: int | None = None) -> list[int]:
        return [
            k for k, lb in enumerate(self.f_labels)
            if lb.kind == kind and (feature is None or lb.feature == feature)
            and (index is None or lb.index == index)
        ]


def _camera_parts(robot: Any, tv: Any, q: ca.SX) -> list[ca.Function]:
    """For an image task variable, one function per point: ``q -> (J_p, dx/dp, Z)``: the point
    Jacobian, the camera Jacobian at the point (the translational interaction matrix for a
    pinhole camera, the constant ``diag(scale) Rot`` for an affine one) and the depth ``Z`` of
    the point in the camera frame (1 for an affine camera). Empty for other variables."""
    from regfb_codegen.symbolic.robot import rpy_matrix
    from regfb_codegen.symbolic.taskspace import camera_project, point_position

    if tv.kind != "image" or tv.camera is None:
        return []
    cam = tv.camera
    out = []
    for pt in tv.points:
        p = point_position(robot, pt, q)
        ps = ca.SX.sym("p", p.shape[0])
        Cp = ca.substitute(ca.jacobian(camera_project(cam, ps), ps), ps, p)
        if cam.model == "pinhole":
            p3 = p if p.shape[0] == 3 else ca.vertcat(p, 0)
            R = rpy_matrix(*cam.rpy)
            Z = ca.mtimes(ca.DM(R[:, 2:3].T), p3 - ca.DM(list(cam.position)))
        else:
            Z = ca.SX(1)
        out.append(ca.Function("lint_cam", [q], [ca.jacobian(p, q), Cp, Z]))
    return out


def _default_q_range(model: Model) -> list[tuple[float, float]]:
    """One turn per joint, centred on the spec's joint bands on that joint (module docstring)."""
    spec = model.spec
    out = []
    for j in range(model.n):
        bands = [
            (reg.center - reg.half_width, reg.center + reg.half_width)
            for reg in spec.reaching
            if isinstance(reg, JointRegion) and reg.joint == j + 1
        ]
        if bands and spec.r.kind == "joint":
            lo = min(b[0] for b in bands)
            hi = max(b[1] for b in bands)
            c = 0.5 * (lo + hi) if hi - lo < 2 * math.pi else 0.0
        else:
            c = 0.0
        out.append((c - math.pi, c + math.pi))
    return out


def _safe_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a / b`` for b >= 0 with ``+-inf`` (sign of a) where b is 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(b > 0, a / np.where(b > 0, b, 1.0), np.sign(a) * np.inf)
    return np.where(np.isnan(out), 0.0, out)


# ----------------------------------------------------------------------------- the lint
class _Lint:
    def __init__(self, model: Model, samples: int, seed: int, q_range: Any, t_samples: int,
                 cond_min: float, det_margin: float, overlap_min: float,
                 equilibrium_starts: int, plateau_rel: float, unstable_severity: str) -> None:
        if unstable_severity not in SEVERITIES:
            raise ValueError(f"unstable_severity must be one of {SEVERITIES}")
        self.unstable_severity = unstable_severity
        self.model = model
        self.spec = model.spec
        self.geo = _Geometry(model)
        self.ev = _Evaluator()
        self.rng = np.random.default_rng(seed)
        # the checks added for cameras draw from their own stream (the others are unchanged)
        self.rng_camera = np.random.default_rng([seed, 1])
        self.n, self.nx, self.nr = model.n, model.nx, model.nr
        self.q_range = np.array(q_range if q_range is not None else _default_q_range(model),
                                dtype=float)
        if self.q_range.shape != (self.n, 2) or not np.all(self.q_range[:, 1] > self.q_range[:, 0]):
            raise ValueError(f"q_range must be {self.n} pairs (lo, hi) with lo < hi")
        self.samples = int(samples)
        self.t_samples = int(t_samples)
        self.cond_min = cond_min
        self.det_margin = det_margin
        self.overlap_min = overlap_min
        self.eq_starts = int(equilibrium_starts)
        self.plateau_rel = plateau_rel
        self.period = float(self.spec.features[0].trajectory.period)
        self.t_grid = self.period * np.arange(self.t_samples) / self.t_samples
        # size of the x-regions (for tolerances in x)
        self.x_scale = max(max(ft.external.semi_axes) for ft in self.spec.features)
        self.findings: list[Finding] = []
        self.timing: dict[str, float] = {}

    # -- sampling ----------------------------------------------------------------------
    def eval_q(self, Q: np.ndarray) -> dict[str, np.ndarray]:
        x, Jx, r, Jr, H, dH, F, dF, w = self.ev(self.geo.f_q, Q)
        if H.ndim == 3:  # no reaching components: shapes (N, 0, n)
            H = H.reshape(Q.shape[0], 0)
        dH = dH.reshape(Q.shape[0], -1, self.n)
        dF = dF.reshape(Q.shape[0], -1, self.n)
        return {"q": Q, "x": x, "J_x": Jx.reshape(-1, self.nx, self.n), "r": r,
                "J_r": Jr.reshape(-1, self.nr, self.n), "h": H, "dh": dH, "f": F, "df": dF,
                "w": w}

    def uniform_q(self, count: int) -> np.ndarray:
        lo, hi = self.q_range[:, 0], self.q_range[:, 1]
        return lo + (hi - lo) * self.rng.random((count, self.n))

    def project(self, kind: str, k: int, count: int) -> np.ndarray:
        """``count`` random configurations moved onto the level set ``g_k(q) = 0`` by Newton
        steps along the gradient (``kind`` "h" or "f"); the ones that converge inside the
        window are returned."""
        Q = self.uniform_q(count)
        lo, hi = self.q_range[:, 0], self.q_range[:, 1]
        step_max = 0.25 * float(np.max(hi - lo))
        for _ in range(40):
            d = self.eval_q(Q)
            v = d[kind][:, k]
            gr = d["dh" if kind == "h" else "df"][:, k, :]
            g2 = np.sum(gr**2, axis=1)
            ok = g2 > 1e-300
            step = np.where(ok[:, None], -(v / np.where(ok, g2, 1.0))[:, None] * gr, 0.0)
            nrm = np.linalg.norm(step, axis=1)
            scale = np.minimum(1.0, step_max / np.maximum(nrm, 1e-300))
            Q = Q + step * scale[:, None]
            if np.all(np.abs(v) < 1e-13):
                break
        d = self.eval_q(Q)
        v = d[kind][:, k]
        keep = (np.abs(v) < 1e-10) & np.all((Q >= lo) & (Q <= hi), axis=1)
        return Q[keep]

    def margins(self, d: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Acting flags and first-order distances (joint space, x-space, r-space)."""
        geo = self.geo
        N = d["q"].shape[0]
        sh = d["h"] * self.geo.h_sign[None, :] if d["h"].size else np.zeros((N, 0))
        r_act = np.any(sh > 0, axis=1) if sh.shape[1] else np.zeros(N, bool)
        dist_r_q = (np.max(_safe_div(sh, np.linalg.norm(d["dh"], axis=2)), axis=1)
                    if sh.shape[1] else np.full(N, -np.inf))
        xs = []  # per feature/region: the value that must be > 0 for x-feedback
        xs_grad_q = []
        for k in geo.f_index("E"):
            xs.append(-d["f"][:, k])
            xs_grad_q.append(np.linalg.norm(d["df"][:, k, :], axis=1))
        for k in geo.f_index("I"):
            xs.append(d["f"][:, k])
            xs_grad_q.append(np.linalg.norm(d["df"][:, k, :], axis=1))
        xv = np.stack(xs, axis=1)
        x_act = np.all(xv > 0, axis=1)
        dist_x_q = np.min(_safe_div(xv, np.stack(xs_grad_q, axis=1)), axis=1)
        return {"r_act": r_act, "x_act": x_act, "dist_r_q": dist_r_q, "dist_x_q": dist_x_q,
                "sh": sh, "xv": xv}

    def x_margin_x(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x-feedback margin in x units (min over regions of the first-order distance inside)
        and the index of the binding region function."""
        F, dF, *_ = self.ev(self.geo.f_x, X)
        dF = dF.reshape(X.shape[0], -1, self.nx)
        ks = self.geo.f_index("E") + self.geo.f_index("I")
        sign = np.array([-1.0] * len(self.geo.f_index("E")) + [1.0] * len(self.geo.f_index("I")))
        vals = F[:, ks] * sign[None, :]
        dist = _safe_div(vals, np.linalg.norm(dF[:, ks, :], axis=2))
        j = np.argmin(dist, axis=1)
        return dist[np.arange(X.shape[0]), j], np.array(ks)[j]

    def r_margin_r(self, R: np.ndarray) -> np.ndarray:
        """r-feedback margin in r units: max over components of ``s_k h_k / |grad_r h_k|``."""
        if not len(self.geo.h_labels):
            return np.full(R.shape[0], -np.inf)
        H, dH = self.ev(self.geo.f_r, R)
        dH = dH.reshape(R.shape[0], -1, self.nr)
        sh = H * self.geo.h_sign[None, :]
        return np.max(_safe_div(sh, np.linalg.norm(dH, axis=2)), axis=1)

    def ik(self, X: np.ndarray, iters: int = 60, block: slice | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
        """Joint configurations reaching the x-targets (damped least squares from the nearest
        uniform samples); returns q and the residual |x(q) - x*|. With ``block`` only that
        feature point's coordinates are targeted (the others go where the arm takes them)."""
        if X.shape[0] == 0:
            return np.zeros((0, self.n)), np.zeros(0)
        blk = block if block is not None else slice(0, self.nx)
        dim = blk.stop - blk.start
        base = self.uniform_q(max(400, 50 * self.n))
        xb = self.ev(self.geo.f_xq, base)[0]
        best_q = np.zeros((X.shape[0], self.n))
        best_e = np.full(X.shape[0], np.inf)
        dists = np.linalg.norm(X[:, None, blk] - xb[None, :, blk], axis=2)
        order = np.argsort(dists, axis=1)[:, :4]
        for s in range(order.shape[1]):
            Q = base[order[:, s]].copy()
            lam = 1e-6 * self.x_scale**2
            for _ in range(iters):
                x, J = self.ev(self.geo.f_xq, Q)
                J = J.reshape(-1, self.nx, self.n)[:, blk, :]
                e = (X - x)[:, blk]
                G = J @ J.transpose(0, 2, 1) + lam * np.eye(dim)[None]
                dq = (J.transpose(0, 2, 1) @ np.linalg.solve(G, e[:, :, None]))[:, :, 0]
                Q = Q + dq
            x = self.ev(self.geo.f_xq, Q)[0]
            err = np.linalg.norm((X - x)[:, blk], axis=1)
            better = err < best_e
            best_q[better], best_e[better] = Q[better], err[better]
        return best_q, best_e

    def reachable_witness(self, X: np.ndarray, order: np.ndarray, limit: int = 24,
                          feature: int | None = None
                          ) -> tuple[int | None, np.ndarray | None, int]:
        """The first candidate (in ``order``) that the arm reaches; returns its index, q and
        how many candidates were tried. With several feature points and ``feature`` given,
        only that point's coordinates must be reached (:meth:`wx` gives the full x)."""
        cand = order[:limit]
        Q, err = self.ik(X[cand], block=self.block(feature))
        tol = 1e-8 * max(1.0, self.x_scale)
        for a, i in enumerate(cand):
            if err[a] <= tol:
                return int(i), Q[a], len(cand)
        return None, None, len(cand)

    def block(self, feature: int | None) -> slice | None:
        """The coordinates of ``feature`` in x when there are several feature points."""
        if feature is None or len(self.spec.features) == 1:
            return None
        return self.geo.blocks[feature]

    def wx(self, q: np.ndarray | None, x: np.ndarray, feature: int | None) -> np.ndarray:
        """The witness x: the target x, with the other feature points' coordinates replaced by
        those of x(q) when only ``feature`` was targeted."""
        blk = self.block(feature)
        if blk is None or q is None:
            return x
        full = self.ev(self.geo.f_xq, np.asarray(q)[None, :])[0][0].copy()
        full[blk] = x[blk]
        return full

    def add(self, condition: str, severity: str, message: str, witness: dict[str, Any],
            **measured: Any) -> None:
        self.findings.append(Finding(condition, severity, message, witness, measured))

    # -- checks -------------------------------------------------------------------------
    def run(self) -> LintReport:
        t0 = time.perf_counter()
        Qu = self.uniform_q(self.samples)
        self.du = self.eval_q(Qu)
        per_level = max(32, self.samples // 20)
        bq = []
        self.boundaries: list[tuple[str, int, np.ndarray]] = []
        for k in range(len(self.geo.h_labels)):
            Qb = self.project("h", k, per_level)
            self.boundaries.append(("h", k, Qb))
            bq.append(Qb)
        for k in range(len(self.geo.f_labels)):
            Qb = self.project("f", k, per_level)
            self.boundaries.append(("f", k, Qb))
            bq.append(Qb)
        Qb_all = np.vstack(bq) if bq else np.zeros((0, self.n))
        self.db = self.eval_q(Qb_all)
        self.dall = self.eval_q(np.vstack([Qu, Qb_all]))
        self.timing["sampling"] = time.perf_counter() - t0
        for name in ("coverage", "overlap", "conditioning", "task_region", "weight_region",
                     "det_B", "equilibria", "task_inside_external", "camera_depth"):
            t1 = time.perf_counter()
            getattr(self, f"check_{name}")()
            self.timing[name] = time.perf_counter() - t1
        elapsed = time.perf_counter() - t0
        sampling = {
            "q_range": [tuple(map(float, r)) for r in self.q_range],
            "joint_samples": int(Qu.shape[0]),
            "boundary_samples": int(Qb_all.shape[0]),
            "boundary_levels": {
                (self.geo.h_labels[k].name if kind == "h" else self.geo.f_labels[k].name):
                int(Q.shape[0]) for kind, k, Q in self.boundaries
            },
            "t_samples": self.t_samples,
            "period": self.period,
            "equilibrium_starts": getattr(self, "n_eq_starts", 0),
            "g_ref": getattr(self, "g_ref", None),
            "thresholds": {"cond_min": self.cond_min, "det_margin": self.det_margin,
                           "overlap_min": self.overlap_min, "plateau_rel": self.plateau_rel},
            "timing_s": {k: round(v, 3) for k, v in self.timing.items()},
        }
        return LintReport(self.spec.name, self.findings, sampling, elapsed)

    # coverage ---------------------------------------------------------------------------
    def check_coverage(self) -> None:
        d = self.dall
        m = self.margins(d)
        covered = m["r_act"] | m["x_act"]
        depth = np.maximum(m["dist_r_q"], m["dist_x_q"])
        N = covered.size
        if not np.all(covered):
            gap = np.flatnonzero(~covered)
            i = gap[np.argmin(depth[gap])]
            self.add(
                "coverage", "violation",
                f"{gap.size} of {N} sampled configurations have no feedback: r-feedback off "
                f"(max s*h = {np.max(m['sh'][i]) if m['sh'].shape[1] else float('nan'):.4g}) and "
                f"x-feedback infeasible (min margin {np.min(m['xv'][i]):.4g}); gap depth "
                f"{-depth[i]:.4g} in joint space",
                _witness(d["q"][i], d["x"][i]),
                uncovered=int(gap.size), samples=N, depth_q=float(-depth[i]),
                h=d["h"][i], f=d["f"][i], f_names=[lb.name for lb in self.geo.f_labels],
            )
        else:
            i = int(np.argmin(depth))
            self.add(
                "coverage", "info",
                f"all {N} sampled configurations are covered; the tightest is "
                f"{depth[i]:.4g} (joint-space distance) inside "
                f"{'the r-region' if m['dist_r_q'][i] >= m['dist_x_q'][i] else 'the x-region'}",
                _witness(d["q"][i], d["x"][i]), samples=N, min_margin_q=float(depth[i]),
            )

    # overlap (Remark 2) -------------------------------------------------------------------
    def check_overlap(self) -> None:
        geo = self.geo
        for kind, k, Q in self.boundaries:
            if kind == "h":
                label = geo.h_labels[k].name
            else:
                lb = geo.f_labels[k]
                if lb.kind not in ("E", "I"):
                    continue
                label = lb.name
            if Q.shape[0] == 0:
                self.add("overlap", "info",
                         f"boundary {label} = 0: not reached in the joint window (no overlap "
                         "needed)", _witness())
                continue
            d = self.eval_q(Q)
            m = self.margins(d)
            if kind == "h":
                sh = m["sh"].copy()
                sh[:, k] = -np.inf
                inside_other = np.any(sh > 0, axis=1)
                sel = np.flatnonzero(~inside_other)
                if sel.size == 0:
                    self.add("overlap", "info",
                             f"boundary {label} = 0 lies inside other r-regions everywhere",
                             _witness())
                    continue
                dist, binding = self.x_margin_x(d["x"][sel])
                j = int(np.argmin(dist))
                i = sel[j]
                bname = geo.f_labels[int(binding[j])].name
                fval = float(d["f"][i, int(binding[j])])
                ok = dist[j] > self.overlap_min
                msg = (f"r-boundary {label} = 0 ({sel.size} points): x-feedback "
                       f"{'acts' if ok else 'does NOT act'} there; smallest margin "
                       f"{dist[j]:.4g} in x ({bname} = {fval:.4g})")
                self.add("overlap", "info" if ok else "violation", msg,
                         _witness(d["q"][i], d["x"][i]), boundary=label, points=int(sel.size),
                         min_margin_x=float(dist[j]), binding=bname, binding_value=fval)
            else:
                dist = self.r_margin_r(d["r"])
                i = int(np.argmin(dist))
                ok = dist[i] > self.overlap_min
                hv = d["h"][i] if d["h"].size else np.zeros(0)
                msg = (f"x-boundary {label} = 0 ({Q.shape[0]} points): r-feedback "
                       f"{'acts' if ok else 'does NOT act'} there; smallest margin "
                       f"{dist[i]:.4g} in r (h = {_fmt_vec(hv)})")
                self.add("overlap", "info" if ok else "violation", msg,
                         _witness(d["q"][i], d["x"][i]), boundary=label,
                         points=int(Q.shape[0]), min_margin_r=float(dist[i]), h=hv)

    # conditioning ---------------------------------------------------------------------------
    def _refine_cond(self, q0: np.ndarray, which: str, cons_kind: str, comp: int,
                     rows: slice | None = None, feature: int = -1) -> np.ndarray:
        """Minimise the smooth singularity measure det(J J')/(tr(J J')/m)^m inside the set
        (``rows``: a feature point's rows of J_x; ``cons_kind`` "xi"/"wi": that feature's
        x-feedback acts / its weight region)."""
        from scipy.optimize import minimize

        kin = self.model.functions["kinematics"]
        idx = 1 if which == "x" else 3

        def meas(qv: np.ndarray) -> float:
            J = np.array(kin(qv)[idx])
            if rows is not None:
                J = J[rows]
            G = J @ J.T
            m = G.shape[0]
            tr = np.trace(G) / m
            return float(np.linalg.det(G) / tr**m) if tr > 0 else 0.0

        def cons(qv: np.ndarray) -> np.ndarray:
            d = self.eval_q(qv[None, :])
            if cons_kind == "x":
                return self.margins(d)["xv"][0]
            if cons_kind == "w":
                vals = [-d["f"][0, k] for k in self.geo.f_index("wE")]
                vals += [d["f"][0, k] for k in self.geo.f_index("wIr")]
                return np.array(vals)
            if cons_kind in ("xi", "wi"):
                e, i = ("E", "I") if cons_kind == "xi" else ("wE", "wIr")
                vals = [-d["f"][0, k] for k in self.geo.f_index(e, feature=feature)]
                vals += [d["f"][0, k] for k in self.geo.f_index(i, feature=feature)]
                return np.array(vals)
            return np.array([self.geo.h_sign[comp] * d["h"][0, comp]])

        bounds = [tuple(r) for r in self.q_range]
        try:
            res = minimize(meas, q0, method="SLSQP", bounds=bounds,
                           constraints=[{"type": "ineq", "fun": cons}],
                           options={"maxiter": 100, "ftol": 1e-14})
            qv = res.x
            if np.all(cons(qv) >= -1e-12):
                return qv
        except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - defensive
            pass
        return q0

    def feature_acts(self, d: dict[str, np.ndarray], i: int) -> np.ndarray:
        """Where the x-feedback of feature i is feasible: f_Ei < 0 and every f_Iij > 0."""
        ok = np.all(d["f"][:, self.geo.f_index("E", feature=i)] < 0, axis=1)
        for k in self.geo.f_index("I", feature=i):
            ok &= d["f"][:, k] > 0
        return ok

    def check_conditioning(self) -> None:
        d = self.dall
        m = self.margins(d)
        w_pos = np.any(d["w"] > 0, axis=1)
        jobs: list[tuple[str, np.ndarray, str, str, slice | None, int]] = [
            ("x", m["x_act"] | w_pos, "J_x", "where x-feedback acts or w > 0", None, -1),
            ("r", m["r_act"], "J_r", "where r-feedback acts", None, -1),
        ]
        if len(self.spec.features) > 1:  # each feature point's rows of J_x (Eq. 3, blocks)
            for i in range(len(self.spec.features)):
                jobs.append(("x", self.feature_acts(d, i) | (d["w"][:, i] > 0),
                             f"J_x rows of feature {i}",
                             f"where the x-feedback of feature {i} acts or w_{i} > 0",
                             self.geo.blocks[i], i))
        kin = self.model.functions["kinematics"]
        for which, sel_mask, key, where, rows, feat in jobs:
            cond = f"conditioning_{which}"
            sel = np.flatnonzero(sel_mask)
            if sel.size == 0:
                self.add(cond, "info", f"no sampled configuration {where}", _witness())
                continue
            Js = d["J_x" if which == "x" else "J_r"][sel]
            if rows is not None:
                Js = Js[:, rows, :]
            sv = np.linalg.svd(Js, compute_uv=False)
            ratio = sv[:, -1] / np.maximum(sv[:, 0], 1e-300)
            order = np.argsort(ratio)[:3]
            best_q, best_ratio = d["q"][sel[order[0]]], float(ratio[order[0]])
            for o in order:
                i = sel[o]
                if which == "x" and feat >= 0:
                    ck = "xi" if self.feature_acts(d, feat)[i] else "wi"
                    comp = -1
                elif which == "x":
                    ck = "x" if m["x_act"][i] else "w"
                    comp = -1
                else:
                    ck, comp = "r", int(np.argmax(m["sh"][i]))
                qv = self._refine_cond(d["q"][i], which, ck, comp, rows, feat)
                J = np.array(kin(qv)[1 if which == "x" else 3])
                if rows is not None:
                    J = J[rows]
                s = np.linalg.svd(J, compute_uv=False)
                rr = float(s[-1] / max(s[0], 1e-300))
                if rr < best_ratio:
                    best_q, best_ratio = qv, rr
            x = np.array(kin(best_q)[0]).ravel()
            bad = best_ratio < self.cond_min
            n_bad = int(np.sum(ratio < self.cond_min))
            extra, factors = self.camera_factors(which, best_q, feat)
            self.add(
                cond, "violation" if bad else "info",
                f"{key} sigma_min/sigma_max {'falls to' if bad else 'stays above'} "
                f"{best_ratio:.3g} {where} (threshold {self.cond_min:g}; "
                f"{n_bad} of {sel.size} samples below){extra}",
                _witness(best_q, x), min_ratio=best_ratio, threshold=self.cond_min,
                samples=int(sel.size), below=n_bad,
                **({"feature": feat} if feat >= 0 else {}), **factors,
            )

    def camera_factors(self, which: str, q: np.ndarray, feature: int
                       ) -> tuple[str, dict[str, Any]]:
        """For an image variable, the two factors of its Jacobian at q: ``J = (dx/dp) J_p``
        (the camera's interaction matrix restricted to the point's coordinates, times the point
        Jacobian), each with sigma_min/sigma_max, so that a singular J_x is traced to the
        camera or to the arm. ``("", {})`` for joint and Cartesian variables."""
        parts = self.geo.cam_x if which == "x" else self.geo.cam_r
        if not parts:
            return "", {}
        idx = [feature] if feature >= 0 else list(range(len(parts)))
        camera, arm = [], []
        for i in idx:
            Jp, Cp, _ = (np.array(v) for v in parts[i](q))
            for M, out in ((Cp, camera), (Jp, arm)):
                sv = np.linalg.svd(M, compute_uv=False)
                out.append(float(sv[-1] / max(sv[0], 1e-300)))
        text = (f"; {which} = image: J = (dx/dp) J_p, sigma_min/sigma_max of the camera factor "
                f"dx/dp {_fmt_vec(camera)}, of the point Jacobian J_p {_fmt_vec(arm)} "
                "at the witness")
        return text, {"camera_factor_ratio": camera, "point_jacobian_ratio": arm}

    # task region contains the external reference region (Remark 5(ii)) --------------------
    def _x_points(self, feature: int, center: Sequence[float], axes: Sequence[float], order: int,
                  s_lo: float, s_hi: float, count: int, boundary: int = 0) -> np.ndarray:
        """Full x vectors with feature block on ``c + s a u`` (s uniform in [s_lo, s_hi]; the
        first ``boundary`` points at s = s_hi); the other blocks at their external centres."""
        blk = self.geo.blocks[feature]
        dim = blk.stop - blk.start
        u = unit_superellipse_points(self.rng, count, dim, order)
        s = s_lo + (s_hi - s_lo) * self.rng.random(count)
        s[:boundary] = s_hi
        X = np.zeros((count, self.nx))
        for i, ft in enumerate(self.spec.features):
            X[:, self.geo.blocks[i]] = np.array(ft.external.center)
        X[:, blk] = np.array(center) + s[:, None] * np.array(axes) * u
        return X

    def _xt_grid(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        XX = np.repeat(X, self.t_grid.size, axis=0)
        TT = np.tile(self.t_grid, X.shape[0])
        return XX, TT

    def check_task_region(self) -> None:
        per = max(64, self.samples // 16)
        for i, ft in enumerate(self.spec.features):
            e = ft.external
            X = self._x_points(i, e.center, e.semi_axes, e.order, 0.0, e.kappa, 2 * per,
                               boundary=per)
            XX, TT = self._xt_grid(X)
            fT = self.ev(self.geo.f_xt, XX, TT[:, None])[0][:, i]
            V = fT.reshape(X.shape[0], self.t_grid.size)
            worst_t = np.argmax(V, axis=1)
            vx = V[np.arange(X.shape[0]), worst_t]
            always = float(np.max(np.min(V, axis=1)))
            frac = float(np.mean(V > 0))
            t_bad = float(np.mean(np.any(V > 0, axis=0)))
            order = np.argsort(-vx)
            feat = f"feature {i}: " if len(self.spec.features) > 1 else ""
            if vx[order[0]] > 0:
                bad = order[vx[order] > 0]
                j, qw, tried = self.reachable_witness(X, bad, feature=i)
                jj = j if j is not None else int(order[0])
                tw = float(self.t_grid[worst_t[jj]])
                sev = "violation" if j is not None else "warning"
                msg = (f"{feat}the task region does not contain the external reference region "
                       f"(Remark 5(ii)): f_T = {vx[jj]:.4g} > 0 on f_Er <= 0 "
                       f"({100 * frac:.2g} % of the (x, t) samples, at {100 * t_bad:.3g} % of the "
                       f"times; max over x of min over t of f_T = {always:.4g}"
                       + ("; such x lies outside the task region at every t" if always > 0 else "")
                       + ")" + ("" if j is not None else "; no such x is reachable"))
                self.add("task_region", sev, msg, _witness(qw, self.wx(qw, X[jj], i), tw),
                         f_T=float(vx[jj]), fraction=frac, fraction_of_times=t_bad,
                         max_min_over_t=always, feature=i)
            else:
                j, qw, _ = self.reachable_witness(X, order, feature=i)
                jj = j if j is not None else int(order[0])
                self.add("task_region", "info",
                         f"{feat}the task region contains the external reference region at all "
                         f"{self.t_grid.size} sampled times; largest f_T there {vx[jj]:.4g}",
                         _witness(qw, self.wx(qw, X[jj], i), float(self.t_grid[worst_t[jj]])),
                         f_T=float(vx[jj]), feature=i)

    # weight regions inside the reference regions (Eq. 47, B.6) -----------------------------
    def check_weight_region(self) -> None:
        geo = self.geo
        per = max(64, self.samples // 8)
        # images of the joint samples are reachable: use them with the x-space samples
        Xq = self.dall["x"]
        for i, ft in enumerate(self.spec.features):
            e = ft.external
            wt = e.weight
            X = np.vstack([self._x_points(i, e.center, wt.semi_axes, e.order, 0.0, 1.0, per),
                           self._x_points(i, e.center, wt.semi_axes, e.order, wt.kappa, 1.0, per),
                           Xq])
            F, _, W, dPE, _ = self.ev(geo.f_x, X)
            kr = geo.f_index("Er", feature=i)[0]
            ext_bad = (F[:, kr] > 0) & (W[:, i] > 0)
            self._weight_finding(
                i, X, ext_bad, F[:, kr], W[:, i], dPE[:, i], wt.beyond_reference_region,
                f"external weight region of feature {i}: w > 0 outside the reference region "
                "f_Er <= 0 (Eq. 47: x_d must be constant where f_Er >= 0)",
                "dP_E/dx", descending=True,
                ok_msg=f"external weight region of feature {i}: w = 0 wherever f_Er >= 0",
            )
            for j, reg in enumerate(ft.internal):
                Xi = np.vstack([
                    self._x_points(i, reg.center, reg.semi_axes, reg.order, 0.0, reg.kappa, per),
                    Xq,
                ])
                F, _, W, _, dPI = self.ev(geo.f_x, Xi)
                kir = geo.f_index("Ir", feature=i, index=j)[0]
                bad = (F[:, kir] <= 0) & (W[:, i] > 0)
                self._weight_finding(
                    i, Xi, bad, -F[:, kir], W[:, i], dPI[:, geo.internal_flat[(i, j)]],
                    reg.weight.beyond_reference_region,
                    f"internal weight region {j} of feature {i}: w > 0 inside the internal "
                    "reference region f_Ir <= 0 (Eq. 47)", "dP_I/dx", descending=False,
                    ok_msg=f"internal weight region {j} of feature {i}: w = 0 wherever f_Ir <= 0",
                )
        # B.6: x_a (w > 0) and Delta eps_r never non-zero together
        d = self.dall
        m = self.margins(d)
        wpos = np.any(d["w"] > 0, axis=1)
        both = np.flatnonzero(wpos & m["r_act"])
        opt_out = any(ft.external.weight.beyond_reference_region
                      or any(r.weight.beyond_reference_region for r in ft.internal)
                      for ft in self.spec.features)
        if both.size:
            i = both[np.argmax(np.max(d["w"][both], axis=1))]
            extra: dict[str, Any] = {}
            note = ""
            if len(self.spec.features) > 1:  # which feature points have w_i > 0 there
                feats = [k for k in range(len(self.spec.features))
                         if np.any(d["w"][both, k] > 0)]
                extra["features"] = feats
                note = ("; w_i > 0 for feature(s) " + ", ".join(map(str, feats))
                        + ": with several feature points (B.6) needs every w_i = 0 wherever "
                        "r-feedback acts, including where r-feedback serves another point")
            self.add("weight_region", "warning" if opt_out else "violation",
                     f"w > 0 where r-feedback acts at {both.size} of {m['r_act'].size} samples "
                     f"(B.6: x_a and Delta eps_r non-zero together; max w = "
                     f"{float(np.max(d['w'][i])):.4g}){note}",
                     _witness(d["q"][i], d["x"][i]), samples=int(both.size), **extra)
        else:
            lo = d["w"][m["r_act"]]
            self.add("weight_region", "info",
                     f"w = 0 wherever r-feedback acts ({int(m['r_act'].sum())} samples; B.6)",
                     _witness(), max_w_where_r_acts=float(lo.max()) if lo.size else 0.0)

    def _weight_finding(self, feature: int, X: np.ndarray, bad: np.ndarray, depth: np.ndarray,
                        w: np.ndarray,
                        grad: np.ndarray, opt_out: bool, what: str, gname: str,
                        descending: bool, ok_msg: str) -> None:
        idx = np.flatnonzero(bad)
        fname = "f_Er" if descending else "f_Ir"
        fval = depth if descending else -depth
        if idx.size == 0:
            pos = np.flatnonzero(w > 0)
            if pos.size:
                k = pos[np.argmax(depth[pos])]
                _, qk, _ = self.reachable_witness(X, np.array([k]), feature=feature)
                self.add("weight_region", "info",
                         f"{ok_msg} ({X.shape[0]} samples; the w > 0 sample closest to the "
                         f"reference boundary has {fname} = {float(fval[k]):.4g})",
                         _witness(qk, self.wx(qk, X[k], feature)), closest=float(fval[k]),
                         feature=feature)
            else:
                self.add("weight_region", "info", f"{ok_msg} (w = 0 on all samples)",
                         _witness())
            return
        # witness: the largest w (then the deepest outside); the extent is reported separately
        order = idx[np.lexsort((-depth[idx], -np.round(w[idx], 6)))]
        j, qw, _ = self.reachable_witness(X, order, feature=feature)
        jj = j if j is not None else int(order[0])
        g = int(idx[np.argmax(grad[idx])])
        wg = int(idx[np.argmax(w[idx] * grad[idx])])
        far = int(idx[np.argmax(depth[idx])])
        sev = "warning" if opt_out else "violation"
        note = (" (accepted: weight.beyond_reference_region: true)" if opt_out else "")
        self.add(
            "weight_region", sev,
            f"{what}{note}: {idx.size} of {X.shape[0]} samples; witness {fname} = "
            f"{float(fval[jj]):.4g} with w = {float(w[jj]):.4g}, w > 0 out to {fname} = "
            f"{float(fval[far]):.4g}; consequence: |{gname}| up to {float(grad[g]):.4g} where "
            f"w > 0 (there w = {float(w[g]):.3g}), max w |{gname}| = "
            f"{float(w[wg] * grad[wg]):.4g} (the terms of (B.5) that (B.6) cancels are not "
            "zero there)",
            _witness(qw, self.wx(qw, X[jj], feature)), samples=int(idx.size),
            f_ref=float(fval[jj]), w=float(w[jj]), f_ref_extent=float(fval[far]),
            max_grad=float(grad[g]), max_grad_x=X[g].tolist(), max_w_grad=float(w[wg] * grad[wg]),
            opt_out=bool(opt_out), feature=feature,
        )

    # det(I - J^+ A J) of Eq. (53) ---------------------------------------------------------
    def _det(self, X: np.ndarray, T: np.ndarray, feature: int = 0
             ) -> tuple[np.ndarray, np.ndarray]:
        """det(I - A(x, t)) and the weight w of ``feature`` (A is block diagonal, Eq. 52: with
        the other feature points where their A blocks vanish, this is feature's factor)."""
        _, _, A, W = self.ev(self.geo.f_xt, X, T[:, None])
        A = A.reshape(-1, self.nx, self.nx)
        return np.linalg.det(np.eye(self.nx)[None] - A), W[:, feature]

    def check_det_B(self) -> None:
        per = max(64, self.samples // 10)
        for i, ft in enumerate(self.spec.features):
            e = ft.external
            bands = [(f"external weight band of feature {i}", e.center, e.weight.semi_axes,
                      e.order, e.weight.kappa)]
            bands += [(f"weight band of internal region {j} of feature {i}", reg.center,
                       reg.weight.semi_axes, reg.order, reg.weight.kappa)
                      for j, reg in enumerate(ft.internal)]
            for name, c, axes, order, kw in bands:
                self._det_band(name, self._x_points(i, c, axes, order, kw, 1.0, per), i)

    def _det_band(self, name: str, X: np.ndarray, feature: int) -> None:
        """det(I - A) on one weight band (where dw/dx != 0) for t over one period, the smallest
        few refined by Nelder-Mead over (x_i, t) staying where w_i > 0 (the other feature points
        at their external centres, where their blocks of A vanish)."""
        from scipy.optimize import minimize

        blk = self.geo.blocks[feature]
        XX, TT = self._xt_grid(X)
        D, W = self._det(XX, TT, feature)
        pos = W > 0
        if not np.any(pos):
            self.add("det_B", "info", f"{name}: w = 0 on every sample (B = I)", _witness())
            return
        D = np.where(pos, D, np.inf)
        order = np.argsort(D)[:3]
        cand_x, cand_t, cand_d = list(XX[order]), list(TT[order]), list(D[order])

        nb = blk.stop - blk.start

        def full(z: np.ndarray, base: np.ndarray) -> np.ndarray:
            x = base.copy()
            x[blk] = z[:nb]
            return x

        for o in order:
            base = XX[o]

            def obj(z: np.ndarray, base: np.ndarray = base) -> float:
                dd, ww = self._det(full(z, base)[None, :], z[nb:], feature)
                return float(dd[0]) if ww[0] > 0 else 10.0

            z0 = np.concatenate([XX[o][blk], [TT[o]]])
            res = minimize(obj, z0, method="Nelder-Mead",
                           options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 300})
            if res.fun < 10.0:
                cand_x.append(full(res.x, base))
                cand_t.append(float(np.mod(res.x[nb], self.period)))
                cand_d.append(float(res.fun))
        CX, CT, CD = np.array(cand_x), np.array(cand_t), np.array(cand_d)
        frac = float(np.mean(D[pos] <= self.det_margin))
        frac0 = float(np.mean(D[pos] <= 0))
        j, qw, _ = self.reachable_witness(CX, np.argsort(CD), feature=feature)
        jj = j if j is not None else int(np.argmin(CD))
        if CD[jj] <= self.det_margin:
            sev = "violation" if j is not None else "warning"
            self.add(
                "det_B", sev,
                f"{name}: det(I - J_x^+ A J_x) = 1 - dw/dx' u falls to {CD[jj]:.4g} <= "
                f"{self.det_margin:g}, the matrix inverted in Eq. (53) is singular or nearly so "
                f"({100 * frac:.2g} % of the (x, t) samples with w > 0 <= {self.det_margin:g}, "
                f"{100 * frac0:.2g} % <= 0)" + ("" if j is not None else "; not at a reachable x"),
                _witness(qw, self.wx(qw, CX[jj], feature), CT[jj]), det_B=float(CD[jj]),
                threshold=self.det_margin, fraction_below=frac, fraction_nonpositive=frac0,
                band=name, feature=feature,
            )
        else:
            self.add("det_B", "info",
                     f"{name}: det(I - J_x^+ A J_x) >= {CD[jj]:.4g} > {self.det_margin:g} over "
                     "one period", _witness(qw, self.wx(qw, CX[jj], feature), CT[jj]),
                     det_B=float(CD[jj]), threshold=self.det_margin, band=name, feature=feature)

    # x-feedback only where x is feasible (cameras: inside the field of view) --------------
    def check_task_inside_external(self) -> None:
        """The task region (where P_T of Eq. 39 has a gradient, f_T < 0 of Eq. 27) must lie
        inside the external x-region f_E <= 0 (Eq. 20): outside it x is not feasible (not
        measured: outside the field of view), yet P_T would give x-feedback there. Samples: the
        box [lower, upper] that contains every task region (Eq. 27), and a shell just outside
        f_E = 0, at every sampled t; x-feedback acts where Delta eps_x of the feature (Eq. 41,
        the model's potential_x with x_d(x, t) of Eq. 49) is non-zero."""
        rng = self.rng_camera
        per = max(64, self.samples // 8)
        geo = self.geo
        pot = self.model.functions["potential_x"]
        multi = len(self.spec.features) > 1
        units = f" {self.spec.x.units}" if self.spec.x.units else ""
        for i, ft in enumerate(self.spec.features):
            e, task = ft.external, ft.task
            blk = geo.blocks[i]
            dim = blk.stop - blk.start
            lo, hi = np.array(task.lower), np.array(task.upper)
            U = lo + (hi - lo) * rng.random((per, dim))
            dirs = unit_superellipse_points(rng, per, dim, e.order)
            sh = 1.0 + 10.0 ** rng.uniform(-9, -1, per)  # a shell just outside f_E = 0
            B = np.array(e.center) + sh[:, None] * np.array(e.semi_axes) * dirs
            X = np.zeros((2 * per, self.nx))
            for k, f2 in enumerate(self.spec.features):
                X[:, geo.blocks[k]] = np.array(f2.external.center)
            X[:, blk] = np.vstack([U, B])
            # and the images of the joint samples outside f_E = 0 (at most per of them):
            # reachable, with their q known
            kEq = geo.f_index("E", feature=i)[0]
            outq = np.flatnonzero(self.dall["f"][:, kEq] > 0)
            if outq.size > per:
                outq = np.sort(rng.choice(outq, size=per, replace=False))
            X = np.vstack([X, self.dall["x"][outq]])
            known = np.full(X.shape[0], -1)
            known[2 * per:] = outq
            F = self.ev(geo.f_x, X)[0]
            kE = geo.f_index("E", feature=i)[0]
            fE = F[:, kE]
            # distance outside f_E = 0 along the ray from the centre: x - c = s a u with
            # f_E + 1 = s^n, so the excess is |x - c| (1 - 1/s)
            rad = np.linalg.norm(X[:, blk] - np.array(e.center), axis=1)
            with np.errstate(invalid="ignore"):
                dist = np.where(fE > 0, rad * (1 - (fE + 1) ** (-1.0 / e.order)), 0.0)
            XX, TT = self._xt_grid(X)
            fT, xd, _, _ = self.ev(geo.f_xt, XX, TT[:, None])
            de = self.ev(pot, XX, xd)[1][:, blk]
            act = (np.linalg.norm(de, axis=1) > 0).reshape(X.shape[0], self.t_grid.size)
            fT = fT[:, i].reshape(X.shape[0], self.t_grid.size)
            out = fE > 0
            bad_xt = act & out[:, None]
            feat = f"feature {i}: " if multi else ""
            if np.any(bad_xt):
                bad = np.flatnonzero(np.any(bad_xt, axis=1))
                order = bad[np.argsort(-dist[bad])]
                # how far the x-feedback reaches along the deepest sample's ray (bisection)
                k0 = int(order[0])
                t0 = float(self.t_grid[int(np.flatnonzero(bad_xt[k0])[0])])
                reach = self._reach_along_ray(X[k0], i, t0, float(dist[k0]))
                j, qw, _ = self.reachable_witness(X, order, feature=i)
                if j is None and np.any(known[bad] >= 0):  # a joint sample, deepest outside
                    kb = bad[known[bad] >= 0]
                    j = int(kb[np.argmax(dist[kb])])
                    qw = self.dall["q"][known[j]]
                jj = j if j is not None else int(order[0])
                tk = int(np.flatnonzero(bad_xt[jj])[np.argmin(fT[jj, bad_xt[jj]])])
                tw = float(self.t_grid[tk])
                den = np.linalg.norm(de.reshape(X.shape[0], -1, dim), axis=2)
                dew = float(den[jj, tk])
                demax = float(np.max(np.where(bad_xt, den, 0.0)))
                t_frac = float(np.mean(np.any(bad_xt, axis=0)))
                image = self.spec.x.kind == "image"
                sev = "violation" if (j is not None and image) else "warning"
                why = ("outside the camera's field of view x is not measured, so this feedback "
                       "jumps to zero at f_E = 0" if image else
                       "x is computed from q there, but Eq. (20) makes f_E <= 0 the region "
                       "where x-feedback is feasible (e.g. away from a singularity of J_x)")
                self.add(
                    "task_inside_external", sev,
                    f"{feat}x-feedback acts where x is not feasible: the task region (f_T < 0, "
                    f"where P_T of Eq. 39 has a gradient) reaches outside the external region "
                    f"f_E <= 0 by up to {max(reach, float(dist[k0])):.4g}{units} (along the ray "
                    f"from its centre), at {100 * t_frac:.3g} % of the times; witness f_E = "
                    f"{fE[jj]:.4g}, f_T = {fT[jj, tk]:.4g}, |Delta eps_x| = {dew:.4g} (max "
                    f"{demax:.4g} among the samples outside); {why}"
                    + ("" if j is not None else "; no such x is reachable"),
                    _witness(qw, self.wx(qw, X[jj], i), tw), feature=i, f_E=float(fE[jj]),
                    f_T=float(fT[jj, tk]), de_x=dew, de_x_max=demax,
                    depth=max(reach, float(dist[k0])), fraction_of_times=t_frac,
                )
            else:
                inside = fT < 0
                cand = np.flatnonzero(np.any(inside, axis=1))
                if cand.size == 0:  # pragma: no cover - x_d itself is inside the task region
                    self.add("task_inside_external", "info", f"{feat}no sample inside the task "
                             "region", _witness(), feature=i)
                    continue
                k = cand[np.argmax(fE[cand])]
                self.add(
                    "task_inside_external", "info",
                    f"{feat}the task region lies inside the external region at all "
                    f"{self.t_grid.size} sampled times (x-feedback only where x is feasible); "
                    f"largest f_E where f_T < 0: {fE[k]:.4g}",
                    _witness(None, X[k]), feature=i, f_E=float(fE[k]),
                )

    def _reach_along_ray(self, x0: np.ndarray, feature: int, t: float, start: float) -> float:
        """Distance beyond f_E = 0, along the ray from the external centre through x0, up to
        which Delta eps_x of ``feature`` is non-zero at time t (bisection on the ray)."""
        e = self.spec.features[feature].external
        blk = self.geo.blocks[feature]
        c = np.array(e.center)
        u = x0[blk] - c
        rad = float(np.linalg.norm(u))
        if rad == 0:  # pragma: no cover - the centre is inside f_E <= 0
            return start
        u = u / rad
        # the boundary f_E = 0 along u: |x - c| = 1 / (sum (u_k / a_k)^n)^(1/n)
        s_b = float(np.sum(np.abs(u / np.array(e.semi_axes)) ** e.order)) ** (-1.0 / e.order)
        pot = self.model.functions["potential_x"]

        def acts(dist: float) -> bool:
            x = x0.copy()
            x[blk] = c + (s_b + dist) * u
            xd = np.array(self.model.functions["desired"](x, t)[0]).ravel()
            return bool(np.linalg.norm(np.array(pot(x, xd)[1]).ravel()[blk]) > 0)

        lo, hi = start, max(2 * start, 1e-9 * self.x_scale)
        while acts(hi) and hi < 10 * self.x_scale:
            lo, hi = hi, 2 * hi
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if acts(mid) else (lo, mid)
        return lo

    def check_camera_depth(self) -> None:
        """A pinhole camera images a point behind it too (mirrored): where x-feedback (or
        r-feedback, for an image r) acts, every point must be in front of the camera, depth
        Z > 0 in the camera frame. Checked on the joint and boundary samples."""
        d = self.dall
        Zx, Zr = self.ev(self.geo.depth, d["q"])
        m = self.margins(d)
        checked = False
        for sym, tv in (("x", self.spec.x), ("r", self.spec.r)):
            if tv.kind != "image" or tv.camera is None or tv.camera.model != "pinhole":
                continue
            checked = True
            if sym == "x":
                sets = [(self.feature_acts(d, i) | (d["w"][:, i] > 0), Zx[:, i],
                         f"x-feedback of feature {i} acts or w_{i} > 0", i)
                        for i in range(len(self.spec.features))]
            else:
                sets = [(m["r_act"], Zr[:, 0], "r-feedback acts", -1)]
            for acting, Z, where, feat in sets:
                sel = np.flatnonzero(acting)
                if sel.size == 0:
                    self.add("camera_depth", "info", f"{sym}: no sample where {where}",
                             _witness())
                    continue
                k = sel[np.argmin(Z[sel])]
                bad = int(np.sum(Z[sel] <= 0))
                extra = {"feature": feat} if feat >= 0 else {}
                if bad:
                    self.add("camera_depth", "violation",
                             f"{sym}: the point is behind the camera (depth Z = {Z[k]:.4g} m <= 0) "
                             f"where {where}: its mirrored image lies in the region ({bad} of "
                             f"{sel.size} samples)", _witness(d["q"][k], d["x"][k]),
                             depth=float(Z[k]), samples=int(sel.size), behind=bad, **extra)
                else:
                    self.add("camera_depth", "info",
                             f"{sym}: every point is in front of the camera where {where} "
                             f"(smallest depth {Z[k]:.4g} m, {sel.size} samples)",
                             _witness(d["q"][k], d["x"][k]), depth=float(Z[k]),
                             samples=int(sel.size), **extra)
        if not checked:
            self.add("camera_depth", "info", "no pinhole camera (nothing to check)", _witness())

    # equilibria and plateaus -------------------------------------------------------------
    def _eq(self, Q: np.ndarray, T: np.ndarray) -> list[np.ndarray]:
        U, g, H, x, xd, dex, der, F, Hh = self.ev(self.geo.f_eq, Q, T[:, None])
        return [U, g, H.reshape(-1, self.n, self.n), x, xd, dex, der, F, Hh]

    def _lm(self, Q: np.ndarray, T: np.ndarray, iters: int = 80) -> tuple[np.ndarray, ...]:
        """Levenberg-Marquardt on g(q, t) = 0 for every start at once (t frozen)."""
        _, g, H, *_ = self._eq(Q, T)
        gn = np.linalg.norm(g, axis=1)
        lam = np.full(Q.shape[0], 1e-3)
        step_max = 0.2 * float(np.max(self.q_range[:, 1] - self.q_range[:, 0]))
        last = np.full(Q.shape[0], np.inf)
        I = np.eye(self.n)[None]
        for _ in range(iters):
            HtH = H.transpose(0, 2, 1) @ H
            sc = np.trace(HtH, axis1=1, axis2=2) / self.n + 1e-300
            M = HtH + (lam * sc)[:, None, None] * I
            try:
                dq = -np.linalg.solve(M, (H.transpose(0, 2, 1) @ g[:, :, None]))[:, :, 0]
            except np.linalg.LinAlgError:  # pragma: no cover - singular batch
                dq = -np.einsum("nij,nj->ni", np.linalg.pinv(M),
                                np.einsum("nji,nj->ni", H, g))
            nrm = np.linalg.norm(dq, axis=1)
            dq *= np.minimum(1.0, step_max / np.maximum(nrm, 1e-300))[:, None]
            Qn = Q + dq
            _, gn_, Hn, *_ = self._eq(Qn, T)
            nn = np.linalg.norm(gn_, axis=1)
            acc = nn < gn
            Q = np.where(acc[:, None], Qn, Q)
            g = np.where(acc[:, None], gn_, g)
            H = np.where(acc[:, None, None], Hn, H)
            last = np.where(acc, np.linalg.norm(dq, axis=1), last)
            gn = np.where(acc, nn, gn)
            lam = np.where(acc, lam / 3, lam * 4)
            lam = np.clip(lam, 1e-12, 1e12)
        return Q, gn, last

    def check_equilibria(self) -> None:
        geo = self.geo
        du = self.du
        Nu = du["q"].shape[0]
        # plateau scan on the uniform samples at t = 0
        _, g0, _, x0, xd0, *_ = self._eq(du["q"], np.zeros(Nu))
        gnorm = np.linalg.norm(g0, axis=1)
        nz = gnorm[gnorm > 0]
        g_ref = float(np.median(nz)) if nz.size else 1.0
        self.g_ref = g_ref
        xd_tol = 1e-3 * self.x_scale
        near_xd = np.linalg.norm(x0 - xd0, axis=1) < xd_tol
        flat = (gnorm < self.plateau_rel * g_ref) & ~near_xd

        # equilibrium search
        k = min(self.eq_starts, Nu)
        starts = [du["q"][self.rng.choice(Nu, size=k, replace=False)]]
        Qb = self.db["q"]
        if Qb.shape[0]:
            starts.append(Qb[self.rng.choice(Qb.shape[0], size=min(k // 2, Qb.shape[0]),
                                             replace=False)])
        # and the samples deepest inside every region (where the centre of a region, e.g. a
        # maximum of P_R with grad h = 0, is found from)
        deep = []
        sh = du["h"] * self.geo.h_sign[None, :] if du["h"].size else np.zeros((Nu, 0))
        for kk in range(sh.shape[1]):
            deep.append(np.argsort(-sh[:, kk])[:8])
        for kk in self.geo.f_index("E") + self.geo.f_index("I"):
            deep.append(np.argsort(du["f"][:, kk])[:8])
        if deep:
            starts.append(du["q"][np.unique(np.concatenate(deep))])
        S = np.vstack(starts)
        Q = np.vstack([S] * len(_EQ_TIMES))
        T = np.concatenate([np.full(S.shape[0], f * self.period) for f in _EQ_TIMES])
        self.n_eq_starts = int(Q.shape[0])
        Q, gn, last = self._lm(Q, T)
        U, g, H, x, xd, dex, der, F, Hh = self._eq(Q, T)
        inwin = np.all((Q >= self.q_range[:, 0]) & (Q <= self.q_range[:, 1]), axis=1)
        away = np.linalg.norm(x - xd, axis=1) > xd_tol
        zero = (gn <= 1e-12 * g_ref) | ((last <= 1e-10) & (gn <= 1e-8 * g_ref))
        cand = np.flatnonzero(zero & away & inwin)
        kp, ax, ar = (self.spec.controller.k_p, self.spec.controller.alpha_x,
                      self.spec.controller.alpha_r)
        kin = self.model.functions["kinematics"]
        groups: dict[tuple[Any, ...], list[int]] = {}
        kinds: dict[int, str] = {}
        flat_pts: list[int] = []
        cancel: dict[int, bool] = {}
        for c in cand:
            lam = np.linalg.eigvalsh(0.5 * (H[c] + H[c].T))
            lam_tol = 1e-9 * max(1.0, float(np.max(np.abs(lam)))) + 1e-12 * g_ref
            Jx = np.array(kin(Q[c])[1])
            Jr = np.array(kin(Q[c])[3])
            # each term alone: a non-zero regional error that its Jacobian maps to zero
            absorbed, norms = False, []
            for J, de, a in ((Jx, dex[c], ax), (Jr, der[c], ar)):
                scale = kp * a * np.linalg.norm(J, 2) * np.linalg.norm(de)
                term = np.linalg.norm(kp * a * (J.T @ de))
                norms.append(term)
                absorbed |= bool(scale > 1e-6 * g_ref and term <= 1e-6 * scale)
            cancel[c] = bool(min(norms) > 1e-6 * g_ref)
            if absorbed:
                kind = "singular"
            elif lam[0] < -lam_tol:
                in5iv = any(F[c, kI] >= 0 and F[c, kIr] < 0 for kI, kIr in
                            zip(geo.f_index("I"), geo.f_index("Ir"), strict=True))
                kind = "saddle_5iv" if in5iv else "unstable"
            else:
                kind = self._min_or_flat(Q[c], T[c], float(U[c, 0]))
                if kind == "flat":
                    flat_pts.append(c)
                    continue
            kinds[c] = kind
            dd = {"h": Hh, "f": F}
            sig = (kind, cancel[c]) + self.signature(dd, np.array([c]))[0]
            groups.setdefault(sig, []).append(c)
        self._equilibrium_findings(groups, kinds, cancel, Q, T, x, xd, dex, der, F, Hh, H, gn)
        fl = np.array(flat_pts, dtype=int)
        flat_end = {"q": Q[fl], "x": x[fl], "t": T[fl], "h": Hh[fl], "f": F[fl]}
        self._plateau_findings(du, gnorm, flat, g_ref, flat_end)

    def _min_or_flat(self, q: np.ndarray, t: float, u0: float) -> str:
        """A zero of g without negative curvature: a local minimum of U if U rises on a ring
        of radius 1e-3 (of the window) around it, else flat (a plateau)."""
        rho = 1e-3 * float(np.max(self.q_range[:, 1] - self.q_range[:, 0]))
        dirs = self.rng.standard_normal((8 * self.n, self.n))
        dirs /= np.linalg.norm(dirs, axis=1)[:, None]
        ring = q[None, :] + rho * dirs
        U = self._eq(ring, np.full(ring.shape[0], t))[0][:, 0]
        tol = 1e-12 * max(1.0, abs(u0))
        if np.all(U > u0 + tol):
            return "minimum"
        return "flat"

    def _equilibrium_findings(self, groups: dict[tuple[Any, ...], list[int]],
                              kinds: dict[int, str], cancel: dict[int, bool],
                              Q: np.ndarray, T: np.ndarray,
                              x: np.ndarray, xd: np.ndarray, dex: np.ndarray, der: np.ndarray,
                              F: np.ndarray, Hh: np.ndarray, H: np.ndarray,
                              gn: np.ndarray) -> None:
        sev = {"minimum": "violation", "singular": "violation", "saddle_5iv": "info",
               "unstable": self.unstable_severity}
        text = {
            "minimum": "spurious local minimum of P_D + P_R away from x_d (g = 0, U rises "
                       "all around): the arm can stop there",
            "singular": "equilibrium with a non-zero regional error absorbed by a singular "
                        "Jacobian (J' Delta eps = 0)",
            "saddle_5iv": "saddle between an internal region and its reference region "
                          "(Remark 5(iv))",
            "unstable": "unstable equilibrium away from x_d (g = 0 with negative curvature; "
                        "not the saddle of Remark 5(iv)): at rest there tau = Y_d theta_hat",
        }
        found = set()
        rank = {"violation": 0, "warning": 1, "info": 2}
        for _sig, idx in sorted(groups.items(),
                                key=lambda kv: (rank[sev[kinds[kv[1][0]]]], kv[0][0], -len(kv[1]))):
            c = idx[0]
            kind = kinds[c]
            found.add(kind)
            qs = Q[idx]
            lam = np.linalg.eigvalsh(0.5 * (H[c] + H[c].T))
            where = self.describe_signature({"h": Hh, "f": F}, c)
            how = ("; r- and x-feedback cancel (both terms non-zero)" if cancel[c] else
                   f"; |Delta eps_x| = {np.linalg.norm(dex[c]):.2g}, |Delta eps_r| = "
                   f"{np.linalg.norm(der[c]):.2g}")
            self.add(
                "equilibrium", sev[kind],
                f"{text[kind]}{how}; |g| = {gn[c]:.2g}, Hessian eigenvalues {_fmt_vec(lam)}, "
                f"|x - x_d| = {np.linalg.norm(x[c] - xd[c]):.4g}; {len(idx)} search end "
                f"point(s) ({where}): " + ", ".join(
                    f"q{j + 1} {_num(qs[:, j].min())}..{_num(qs[:, j].max())}"
                    for j in range(self.n)),
                _witness(Q[c], x[c], T[c]), kind=kind, g=float(gn[c]), hessian_eigenvalues=lam,
                de_x=dex[c], de_r=der[c], h=Hh[c], f=F[c], x_d=xd[c], count=len(idx),
                feedbacks_cancel=cancel[c],
            )
        if not found:
            self.add("equilibrium", "info",
                     f"no equilibrium away from x_d found from {self.n_eq_starts} starts "
                     "(t frozen at 0, T/4, T/2, 3T/4)", _witness())

    def _plateau_findings(self, du: dict[str, np.ndarray], gnorm: np.ndarray, flat: np.ndarray,
                          g_ref: float, flat_end: dict[str, Any]) -> None:
        """Plateaus: the uniform samples with |g| < plateau_rel g_ref and the equilibrium-search
        end points on flat ground (|g| ~ 0 without a strict minimum of U), split into connected
        pieces of the joint window; pieces with at least 3 members are reported."""
        idx = np.flatnonzero(flat)
        thr = self.plateau_rel * g_ref
        ne = flat_end["q"].shape[0]
        Q = np.vstack([du["q"][idx], flat_end["q"]])
        H = np.vstack([du["h"][idx], flat_end["h"]]) if du["h"].size else np.zeros((Q.shape[0], 0))
        F = np.vstack([du["f"][idx], flat_end["f"]])
        X = np.vstack([du["x"][idx], flat_end["x"]])
        lab = self.components(Q) if Q.shape[0] else np.zeros(0, int)
        sizes = np.bincount(lab) if lab.size else np.zeros(0, int)
        reported = 0
        for comp in np.argsort(-sizes):
            if sizes[comp] < 3 or reported >= 6:
                break
            reported += 1
            mem = np.flatnonzero(lab == comp)
            mu = mem[mem < idx.size]
            me = mem[mem >= idx.size]
            where = self.describe_set({"h": H[mem], "f": F[mem]})
            xn = np.linalg.norm(X[mem], axis=1)
            if mu.size:
                j = int(mu[np.argmin(gnorm[idx[mu]])])
                wit = _witness(Q[j], X[j], 0.0)
                head = (f"{mu.size} of {gnorm.size} uniform samples "
                        f"({100 * mu.size / gnorm.size:.2g} % of the joint window, t = 0) with "
                        f"|g| < {thr:.3g} ({self.plateau_rel:g} g_ref, g_ref = {g_ref:.3g}; max "
                        f"{gnorm[idx[mu]].max():.3g})")
            else:
                j = int(me[0])
                wit = _witness(Q[j], X[j], flat_end["t"][j - idx.size])
                head = "found by the equilibrium search only"
            if me.size:
                head += (f"; {me.size} equilibrium-search end point(s) with |g| <= 1e-8 g_ref "
                         "and no strict minimum (U level or falling nearby)")
            self.add(
                "plateau", "warning",
                f"flat band ({where}): {head}: {self.extent(Q[mem])}, |x| "
                f"{xn.min():.4g}..{xn.max():.4g}", wit,
                samples=int(mu.size), search_end_points=int(me.size),
                intervals=self.intervals(Q[mem]),
                g_max=float(gnorm[idx[mu]].max()) if mu.size else 0.0, g_ref=g_ref,
                threshold=thr,
            )
        if reported == 0:
            self.add("plateau", "info",
                     f"no band with |g| < {thr:.3g} ({self.plateau_rel:g} g_ref) away from x_d "
                     f"among {gnorm.size} samples ({idx.size} isolated, {ne} flat search end "
                     "point(s))", _witness(), g_ref=g_ref, threshold=thr)

    # -- grouping helpers ---------------------------------------------------------------------
    def signature(self, d: dict[str, np.ndarray], idx: np.ndarray) -> list[tuple[Any, ...]]:
        """Which side of the region boundaries each sample is on (r-components acting, sign of
        f_E, f_Er, f_I, f_Ir): samples with one signature are one kind of place."""
        ks = [k for k, lb in enumerate(self.geo.f_labels) if lb.kind in ("E", "Er", "I", "Ir")]
        sh = d["h"][idx] * self.geo.h_sign[None, :] if d["h"].size else np.zeros((idx.size, 0))
        F = d["f"][idx][:, ks]
        return [tuple((sh[a] > 0).tolist()) + tuple((F[a] > 0).tolist())
                for a in range(idx.size)]

    def components(self, Q: np.ndarray) -> np.ndarray:
        """Connected pieces: samples closer than ``max(0.1, 2.5 N^(-1/n))`` of the window (per
        joint) are linked."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        width = self.q_range[:, 1] - self.q_range[:, 0]
        radius = max(0.1, 2.5 * self.samples ** (-1.0 / self.n))
        P = (Q - self.q_range[:, 0]) / width
        pairs = cKDTree(P).query_pairs(radius, output_type="ndarray")
        m = Q.shape[0]
        A = (coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
             if len(pairs) else coo_matrix((m, m)))
        return connected_components(A, directed=False)[1]

    def describe_set(self, d: dict[str, np.ndarray]) -> str:
        """The sides of the region boundaries a set of samples is on (``<>`` when mixed)."""
        geo = self.geo
        multi = len(self.spec.features) > 1
        parts = []
        for k, lb in enumerate(geo.h_labels):
            act = geo.h_sign[k] * d["h"][:, k] > 0
            if np.all(act):
                parts.append(f"in {lb.name}")
            elif np.any(act):
                parts.append(f"partly in {lb.name}")
        if not parts:
            parts.append("no r-feedback")
        for k, lb in enumerate(geo.f_labels):
            if lb.kind in ("E", "Er", "I", "Ir"):
                name = lb.name if multi else lb.name.rsplit(".", 1)[1]
                le = d["f"][:, k] <= 0
                op = "<=" if np.all(le) else (">" if not np.any(le) else "<>")
                parts.append(f"{name} {op} 0")
        return ", ".join(parts)

    def describe_signature(self, d: dict[str, np.ndarray], i: int) -> str:
        geo = self.geo
        acting = [lb.name for k, lb in enumerate(geo.h_labels)
                  if geo.h_sign[k] * d["h"][i, k] > 0]
        multi = len(self.spec.features) > 1
        xs = []
        for k, lb in enumerate(geo.f_labels):
            if lb.kind in ("E", "Er", "I", "Ir"):
                name = (f"{lb.name.rsplit('.', 1)[1]}" if not multi else lb.name)
                xs.append(f"{name} {'<=' if d['f'][i, k] <= 0 else '>'} 0")
        r = ("r-feedback from " + ", ".join(acting)) if acting else "no r-feedback"
        return f"{r}; " + ", ".join(xs)

    def intervals(self, qs: np.ndarray) -> list[list[tuple[float, float]]]:
        """Per joint, the sampled values merged into intervals (gaps > 5 % of the window)."""
        out = []
        for j in range(self.n):
            v = np.sort(qs[:, j])
            gap = 0.05 * float(self.q_range[j, 1] - self.q_range[j, 0])
            cuts = np.flatnonzero(np.diff(v) > gap)
            starts = np.concatenate([[0], cuts + 1])
            ends = np.concatenate([cuts, [v.size - 1]])
            out.append([(float(v[a]), float(v[b])) for a, b in zip(starts, ends, strict=True)])
        return out

    def extent(self, qs: np.ndarray) -> str:
        parts = []
        for j, iv in enumerate(self.intervals(qs)):
            lo, hi = self.q_range[j]
            if len(iv) == 1 and iv[0][0] - lo < 0.05 * (hi - lo) and hi - iv[0][1] < 0.05 * (hi - lo):
                parts.append(f"q{j + 1} anywhere")
            else:
                parts.append(f"q{j + 1} in " + " u ".join(f"[{_num(a)}, {_num(b)}]"
                                                          for a, b in iv))
        return ", ".join(parts)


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
) -> LintReport:
    """Check the conditions of the global-convergence theorem on ``model`` (module docstring).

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

    Returns
    -------
    LintReport
        ``.findings``, ``.ok`` (no violation), ``.as_dict()``, ``.lines()``.
    """
    return _Lint(model, samples, seed, q_range, t_samples, cond_min, det_margin, overlap_min,
                 equilibrium_starts, plateau_rel, unstable_severity).run()
