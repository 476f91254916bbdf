"""``task_inside_external``: x-feedback only where x is feasible.

The task region (``f_Ti < 0``, where ``P_Ti`` of (39) has a gradient) must lie inside the
external region ``f_Ei <= 0`` of Eq. (20), else the controller asks for x-feedback where x is not
measured (outside a camera's field of view: measured x-feedback would jump to zero at
``f_E = 0``). Samples: the box ``[lower, upper]`` that contains every task region (Eq. 27), a
shell just outside ``f_E = 0`` and the images of the joint samples, at every sampled t;
x-feedback acts where the feature's ``Delta eps_x`` (Eq. 41, the model's ``potential_x`` with
``x_d(x, t)`` of Eq. 49) is non-zero. The reach beyond ``f_E = 0`` is measured along the ray from
the region's centre (bisection). Violation for an image x (a reachable witness), "warning" for a
Cartesian or joint x or when no such x is reachable. Draws from the camera stream.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from regfb_codegen.checks.lint.context import Check, LintContext
from regfb_codegen.checks.lint.report import Finding, finding, witness
from regfb_codegen.symbolic.regions import unit_superellipse_points

__all__ = ["CHECK", "reach_along_ray", "run"]


@dataclass(frozen=True)
class _Samples:
    """The x samples of one feature point and what is known about them at every sampled t."""

    X: np.ndarray
    known: np.ndarray  # the joint sample of each x (-1 for x-space samples)
    fE: np.ndarray
    dist: np.ndarray  # distance outside f_E = 0 along the ray from the centre
    fT: np.ndarray  # (samples, times)
    de: np.ndarray  # Delta eps_x of the feature, (samples * times, dim)
    bad_xt: np.ndarray  # x-feedback acts outside f_E = 0, (samples, times)


def reach_along_ray(ctx: LintContext, x0: np.ndarray, feature: int, t: float,
                    start: float) -> float:
    """How far beyond ``f_E = 0`` the x-feedback of ``feature`` reaches.

    Along the ray from the external centre through x0, the distance beyond the boundary up to
    which ``Delta eps_x`` of ``feature`` is non-zero at time t (bisection on the ray).

    Parameters
    ----------
    ctx : LintContext
        The run's context.
    x0 : numpy.ndarray
        A point outside ``f_E = 0`` where x-feedback acts.
    feature : int
        The feature point.
    t : float
        The time.
    start : float
        The distance of x0 beyond the boundary (a lower bound).

    Returns
    -------
    float
    """
    e = ctx.spec.features[feature].external
    blk = ctx.geo.blocks[feature]
    c = np.array(e.center)
    u = x0[blk] - c
    rad = float(np.linalg.norm(u))
    if rad == 0:  # pragma: no cover - the centre is inside f_E <= 0
        return start
    u = u / rad
    # the boundary f_E = 0 along u: |x - c| = 1 / (sum (u_k / a_k)^n)^(1/n)
    s_b = float(np.sum(np.abs(u / np.array(e.semi_axes)) ** e.order)) ** (-1.0 / e.order)
    pot = ctx.model.functions["potential_x"]
    desired = ctx.model.functions["desired"]

    def acts(dist: float) -> bool:
        x = x0.copy()
        x[blk] = c + (s_b + dist) * u
        xd = np.array(desired(x, t)[0]).ravel()
        return bool(np.linalg.norm(np.array(pot(x, xd)[1]).ravel()[blk]) > 0)

    lo, hi = start, max(2 * start, 1e-9 * ctx.x_scale)
    while acts(hi) and hi < 10 * ctx.x_scale:
        lo, hi = hi, 2 * hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if acts(mid) else (lo, mid)
    return lo


def _sample(ctx: LintContext, i: int, per: int) -> _Samples:
    """The task box, a shell just outside f_E = 0 and the joint samples' images outside it."""
    rng = ctx.rng_camera
    geo = ctx.geo
    ft = ctx.spec.features[i]
    e, task = ft.external, ft.task
    blk = geo.blocks[i]
    dim = blk.stop - blk.start
    lo, hi = np.array(task.lower), np.array(task.upper)
    U = lo + (hi - lo) * rng.random((per, dim))
    dirs = unit_superellipse_points(rng, per, dim, e.order)
    sh = 1.0 + 10.0 ** rng.uniform(-9, -1, per)  # a shell just outside f_E = 0
    B = np.array(e.center) + sh[:, None] * np.array(e.semi_axes) * dirs
    X = np.zeros((2 * per, ctx.nx))
    for k, f2 in enumerate(ctx.spec.features):
        X[:, geo.blocks[k]] = np.array(f2.external.center)
    X[:, blk] = np.vstack([U, B])
    # and the images of the joint samples outside f_E = 0 (at most per of them):
    # reachable, with their q known
    kE = geo.f_index("E", feature=i)[0]
    outq = np.flatnonzero(ctx.dall["f"][:, kE] > 0)
    if outq.size > per:
        outq = np.sort(rng.choice(outq, size=per, replace=False))
    X = np.vstack([X, ctx.dall["x"][outq]])
    known = np.full(X.shape[0], -1)
    known[2 * per:] = outq
    fE = ctx.ev(geo.f_x, X)[0][:, kE]
    # distance outside f_E = 0 along the ray from the centre: x - c = s a u with
    # f_E + 1 = s^n, so the excess is |x - c| (1 - 1/s)
    rad = np.linalg.norm(X[:, blk] - np.array(e.center), axis=1)
    with np.errstate(invalid="ignore"):
        dist = np.where(fE > 0, rad * (1 - (fE + 1) ** (-1.0 / e.order)), 0.0)
    XX, TT = ctx.xt_grid(X)
    fT, xd, _, _ = ctx.ev(geo.f_xt, XX, TT[:, None])
    de = ctx.ev(ctx.model.functions["potential_x"], XX, xd)[1][:, blk]
    act = (np.linalg.norm(de, axis=1) > 0).reshape(X.shape[0], ctx.t_grid.size)
    fT = fT[:, i].reshape(X.shape[0], ctx.t_grid.size)
    return _Samples(X, known, fE, dist, fT, de, act & (fE > 0)[:, None])


def _outside(ctx: LintContext, i: int, s: _Samples) -> Finding:
    """The finding when x-feedback acts outside f_E = 0: the deepest reachable sample."""
    dim = ctx.geo.blocks[i].stop - ctx.geo.blocks[i].start
    X, known, fE, dist, fT, bad_xt = s.X, s.known, s.fE, s.dist, s.fT, s.bad_xt
    bad = np.flatnonzero(np.any(bad_xt, axis=1))
    order = bad[np.argsort(-dist[bad])]
    # how far the x-feedback reaches along the deepest sample's ray (bisection)
    k0 = int(order[0])
    t0 = float(ctx.t_grid[int(np.flatnonzero(bad_xt[k0])[0])])
    reach = reach_along_ray(ctx, X[k0], i, t0, float(dist[k0]))
    j, qw, _ = ctx.reachable_witness(X, order, feature=i)
    if j is None and np.any(known[bad] >= 0):  # a joint sample, deepest outside
        kb = bad[known[bad] >= 0]
        j = int(kb[np.argmax(dist[kb])])
        qw = ctx.dall["q"][known[j]]
    jj = j if j is not None else int(order[0])
    tk = int(np.flatnonzero(bad_xt[jj])[np.argmin(fT[jj, bad_xt[jj]])])
    tw = float(ctx.t_grid[tk])
    den = np.linalg.norm(s.de.reshape(X.shape[0], -1, dim), axis=2)
    dew = float(den[jj, tk])
    demax = float(np.max(np.where(bad_xt, den, 0.0)))
    t_frac = float(np.mean(np.any(bad_xt, axis=0)))
    image = ctx.spec.x.kind == "image"
    sev = "violation" if (j is not None and image) else "warning"
    why = ("outside the camera's field of view x is not measured, so this feedback "
           "jumps to zero at f_E = 0" if image else
           "x is computed from q there, but Eq. (20) makes f_E <= 0 the region "
           "where x-feedback is feasible (e.g. away from a singularity of J_x)")
    feat = f"feature {i}: " if ctx.multi else ""
    units = f" {ctx.spec.x.units}" if ctx.spec.x.units else ""
    return finding(
        "task_inside_external", sev,
        f"{feat}x-feedback acts where x is not feasible: the task region (f_T < 0, "
        f"where P_T of Eq. 39 has a gradient) reaches outside the external region "
        f"f_E <= 0 by up to {max(reach, float(dist[k0])):.4g}{units} (along the ray "
        f"from its centre), at {100 * t_frac:.3g} % of the times; witness f_E = "
        f"{fE[jj]:.4g}, f_T = {fT[jj, tk]:.4g}, |Delta eps_x| = {dew:.4g} (max "
        f"{demax:.4g} among the samples outside); {why}"
        + ("" if j is not None else "; no such x is reachable"),
        witness(qw, ctx.wx(qw, X[jj], i), tw), feature=i, f_E=float(fE[jj]),
        f_T=float(fT[jj, tk]), de_x=dew, de_x_max=demax,
        depth=max(reach, float(dist[k0])), fraction_of_times=t_frac,
    )


def run(ctx: LintContext) -> list[Finding]:
    """The task region against the external region, for every feature point.

    Parameters
    ----------
    ctx : LintContext
        The run's context (its camera stream).

    Returns
    -------
    list of Finding
        One ``task_inside_external`` finding per feature point.
    """
    per = max(64, ctx.samples // 8)
    out: list[Finding] = []
    for i in range(len(ctx.spec.features)):
        s = _sample(ctx, i, per)
        feat = f"feature {i}: " if ctx.multi else ""
        if np.any(s.bad_xt):
            out.append(_outside(ctx, i, s))
            continue
        cand = np.flatnonzero(np.any(s.fT < 0, axis=1))
        if cand.size == 0:  # pragma: no cover - x_d itself is inside the task region
            out.append(finding("task_inside_external", "info", f"{feat}no sample inside the "
                               "task region", witness(), feature=i))
            continue
        k = cand[np.argmax(s.fE[cand])]
        out.append(finding(
            "task_inside_external", "info",
            f"{feat}the task region lies inside the external region at all "
            f"{ctx.t_grid.size} sampled times (x-feedback only where x is feasible); "
            f"largest f_E where f_T < 0: {s.fE[k]:.4g}",
            witness(None, s.X[k]), feature=i, f_E=float(s.fE[k]),
        ))
    return out


CHECK = Check(name="task_inside_external", produces=("task_inside_external",),
              stream="camera", run=run)
