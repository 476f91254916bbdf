"""``sampled_loop``: the sampled (1/T) loop away from the goal, ``T rho(dq_r/dq) <= rho_max``.

The firmware computes ``tau_k`` at ``t_k`` and holds it for one control period T; the
acceleration it commands, ``qdd_r = (dq_r/dq) qd + dq_r/dt`` of (53)-(54) (docs/theory.md,
deviations 3 and 5), is a first-order prediction held over the period. For a mode of
``qd = qd_r(q) + s`` with eigenvalue lambda of ``dq_r/dq`` the velocity then advances by
``qd_{k+1} = (1 + T lambda) qd_k``: explicit Euler, stable only for ``T |lambda| < 2``. That
bound holds for a linear ``qd_r`` and an exact model; the measured behaviour is stricter
(README, "Global convergence, measured"): on the Sec. 5.1 spec the one-period linearization of
the sampled loop along a run from a state with ``T rho = 0.65`` exceeds 1 (1.07 once
``|qd| = 0.03`` rad/s, 2.9 at 1.4 rad/s) because the held ``qdd_r`` misses the change of
``dq_r/dq`` along the motion within the period, and the run blows up in 20 samples although its
continuous-time loop converges. So the default threshold is ``rho_max = 0.5``, a quarter of the
Euler bound. It is not sufficient: the velocity-dependent part is not in ``T rho`` at rest, and
on ``specs/paper_5_1_global.yaml`` (``T rho <= 0.44``) 38 of 256 atlas starts still diverge in
the sampled loop (README).

Samples: every joint sample of the lint (uniform and on the region boundaries) at four times of
the trajectory period; ``rho`` is the spectral radius of the Jacobian of the model's ``qd_ref``
(53) in q. Samples with ``det(I - J_x^+ A J_x) <= det_margin`` are left to ``det_B`` (there
``B^-1`` of (53) makes ``dq_r/dq`` unbounded). ``T rho > rho_max`` at some sample is a finding
of severity ``sampled_severity`` ("warning" by default: the sampled loop is a property of the
implementation, not a condition of the continuous-time theorem; "violation" makes ``regfb
lint`` fail on it). Its message gives the fraction of the joint samples above the threshold and
the part of (53) that dominates at the witness (the x-feedback term ``alpha_x J_x' Delta
eps_x`` or the r-feedback term ``alpha_r J_r' Delta eps_r``, each through ``B^-1``); the fix
says which gain to lower (the k_x or k_r of the regions acting there, or alpha_x / alpha_r) and
by how much (the term is linear in its gain, so lowering it by ``T rho / rho_max`` brings the
sample to the threshold where that term dominates), or the rate to raise; where det B < 0.5 at
the witness also the largest ``T rho`` where det B >= 0.5 and its gain.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from regfb_codegen.checks.lint.context import Check, LintContext
from regfb_codegen.checks.lint.evaluator import Evaluator
from regfb_codegen.checks.lint.report import Finding, finding, num, witness

__all__ = ["CHECK", "RHO_MAX", "control_period", "rate_parts", "rho", "run"]

#: The default threshold of ``T rho(dq_r/dq)`` (module docstring).
RHO_MAX = 0.5
#: Times of the trajectory period at which the samples are evaluated.
TIMES = 4

_CACHE: dict[int, tuple[Any, ca.Function]] = {}
_EV = Evaluator()


def control_period(model: Any) -> float:
    """The control period T = 1 / ``simulation.rate_hz`` [s].

    Parameters
    ----------
    model : Model
        The built model.

    Returns
    -------
    float
    """
    return 1.0 / float(model.spec.simulation.rate_hz)


def rate_parts(model: Any) -> ca.Function:
    """``(q, t) -> (J, J_x, J_r)``: the Jacobian in q of ``qd_r`` (53) and of its x- and
    r-feedback parts ``-B^-1 alpha_x J_x' Delta eps_x`` and ``-B^-1 alpha_r J_r' Delta eps_r``
    (cached per model).

    Parameters
    ----------
    model : Model
        The built model.

    Returns
    -------
    casadi.Function
    """
    hit = _CACHE.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    from regfb_codegen.model.linalg import small_inverse

    F = model.functions
    g = dict(zip(model.gain_names, model.gains, strict=True))
    q, t = ca.SX.sym("q", model.n), ca.SX.sym("t")
    x, Jx, r, Jr = F["kinematics"](q)
    w, _ = F["weight"](x)
    xd, _, A, _ = F["desired"](x, t)
    _, dex = F["potential_x"](x, xd)
    _, der = F["potential_r"](r)
    G = ca.if_else(ca.mmax(w) > 0, ca.mtimes(Jx, Jx.T), ca.SX.eye(model.nx))
    Jp = ca.mtimes(Jx.T, small_inverse(G))
    Binv = small_inverse(ca.SX.eye(model.n) - ca.mtimes([Jp, A, Jx]))
    vx = -g["alpha_x"] * ca.mtimes([Binv, Jx.T, dex])
    vr = -g["alpha_r"] * ca.mtimes([Binv, Jr.T, der])
    full = F["qd_ref"](q, t)
    f = ca.Function("lint_rate", [q, t],
                    [ca.jacobian(full, q), ca.jacobian(vx, q), ca.jacobian(vr, q)])
    _CACHE.clear()
    _CACHE[id(model)] = (model, f)
    return f


def _radius(J: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        ev = np.linalg.eigvals(np.where(np.isfinite(J), J, 0.0))
    out: np.ndarray = np.max(np.abs(ev), axis=1)
    out[~np.all(np.isfinite(J), axis=(1, 2))] = np.inf
    return out


def rho(model: Any, Q: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """``T rho(dq_r/dq)`` at configurations Q and times t.

    Parameters
    ----------
    model : Model
        The built model.
    Q : numpy.ndarray
        Configurations, (N, n).
    t : numpy.ndarray or float
        Times, (N,) or one for all.

    Returns
    -------
    numpy.ndarray
        (N,): the control period times the spectral radius of ``dq_r/dq``.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.shape[0] == 0:
        return np.zeros(0)
    T = np.broadcast_to(np.asarray(t, dtype=float), (Q.shape[0],))[:, None]
    J = _EV(rate_parts(model), Q, T)[0].reshape(-1, model.n, model.n)
    return control_period(model) * _radius(J)


def _gain_key(ctx: LintContext, q: np.ndarray, part: str) -> str:
    """The spec key of the gain behind the dominant part at q: the r-regions acting, else the
    x-regions whose potential slopes there (Eqs. 35, 38, 39)."""
    d = ctx.eval_q(q[None, :])
    geo = ctx.geo
    if part == "r":
        keys = [f"regions.{lb.name.split('.axis')[0]}.k_r" for k, lb in enumerate(geo.h_labels)
                if geo.h_sign[k] * d["h"][0, k] > 0]
        return " / ".join(dict.fromkeys(keys)) or "alpha_r"
    f = {lb.name: d["f"][0, k] for k, lb in enumerate(geo.f_labels)}
    keys = []
    for k, lb in enumerate(geo.f_labels):
        base = lb.name.rsplit(".", 1)[0]
        ref = f.get(base + (".f_Ir" if lb.kind == "I" else ".f_Er"))
        if lb.kind == "I" and d["f"][0, k] > 0 and ref is not None and ref < 0:
            keys.append(f"regions.{base}.k_x")
        if lb.kind == "E" and d["f"][0, k] < 0 and ref is not None and ref > 0:
            keys.append(f"regions.{base}.k_x")
    return " / ".join(keys) or "the task region's k_T"


def run(ctx: LintContext) -> list[Finding]:
    """``T rho(dq_r/dq)`` over the joint samples at :data:`TIMES` times of the period.

    Parameters
    ----------
    ctx : LintContext
        The run's context.

    Returns
    -------
    list of Finding
        One ``sampled_loop`` finding.
    """
    model, T = ctx.model, control_period(ctx.model)
    limit = float(ctx.settings.sampled_rho_max)
    Q = ctx.dall["q"]
    times = ctx.period * np.arange(TIMES) / TIMES
    QQ = np.repeat(Q, TIMES, axis=0)
    TT = np.tile(times, Q.shape[0])
    J, Jx, Jr = (a.reshape(-1, model.n, model.n) for a in _EV(rate_parts(model), QQ, TT[:, None]))
    R = T * _radius(J)
    # where det B <= det_margin, B^-1 of (53) makes dq_r/dq unbounded: det_B's finding, not this
    A = ctx.ev(ctx.geo.f_xt, np.repeat(ctx.dall["x"], TIMES, axis=0), TT[:, None])[2]
    dets = np.linalg.det(np.eye(ctx.nx)[None] - A.reshape(-1, ctx.nx, ctx.nx))
    owned = dets <= ctx.settings.det_margin
    R = np.where(owned, 0.0, R)
    per_q = np.max(R.reshape(Q.shape[0], TIMES), axis=1)
    frac = float(np.mean(per_q > limit)) if per_q.size else 0.0
    k = int(np.argmax(np.where(np.isfinite(R), R, -1.0)))
    top = float(R[k])
    wq, wt = QQ[k], float(TT[k])
    x = ctx.eval_q(wq[None, :])["x"][0]
    common: dict[str, Any] = dict(threshold=limit, period_T=T, fraction_above=frac, rate_hz=1.0 / T,
                  lambda_max=top / T, samples_det_B=int(np.sum(owned)))
    if top <= limit:
        return [finding("sampled_loop", "info",
                        f"T rho(dq_r/dq) <= {num(top)} <= {limit:g} on every joint sample "
                        f"(T = {num(T * 1e3)} ms)", witness(wq, x, wt), rho=top, **common)]
    rx, rr = T * _radius(Jx[k:k + 1])[0], T * _radius(Jr[k:k + 1])[0]
    part = "x" if rx >= rr else "r"
    share = max(rx, rr) / top
    factor = top / limit
    gain = "alpha_x" if part == "x" else "alpha_r"
    key = _gain_key(ctx, wq, part)
    term = ("x-feedback alpha_x J_x' Delta eps_x" if part == "x" else
            "r-feedback alpha_r J_r' Delta eps_r")
    fix = (f"lower {key} (or {gain}) >= {factor:.3g}x, or raise simulation.rate_hz >= "
           f"{factor:.3g}x: T rho is linear in both")
    det_w = float(dets[k])
    extra: dict[str, Any] = {}
    if det_w < 0.5:  # B^-1 of (53) scales dq_r/dq by up to 1 / det B
        fix += (f"; det B = {num(det_w)} there: widening the weight band (det_B's fix) "
                "lowers it too")
        away = np.where(dets >= 0.5, R, -1.0)
        k2 = int(np.argmax(away))
        if away[k2] > limit:
            rx2, rr2 = T * _radius(Jx[k2:k2 + 1])[0], T * _radius(Jr[k2:k2 + 1])[0]
            key2 = _gain_key(ctx, QQ[k2], "x" if rx2 >= rr2 else "r")
            f2 = float(away[k2]) / limit
            fix += (f"; where det B >= 0.5 T rho reaches {num(away[k2])}: lower {key2} "
                    f">= {f2:.3g}x")
            extra = dict(rho_det_B_above_half=float(away[k2]), gain_key_det_B_above_half=key2,
                         factor_det_B_above_half=f2, witness_det_B_above_half=QQ[k2].tolist())
    return [finding(
        "sampled_loop", ctx.settings.sampled_severity,
        f"T rho(dq_r/dq) reaches {num(top)} > {limit:g} (T = {num(T * 1e3)} ms, "
        f"|lambda| = {num(top / T)} /s; {100 * frac:.2g} % of the joint samples): the held "
        f"qdd_r of (54) overshoots, the sampled loop diverges there; {term} dominates "
        f"(T rho {num(max(rx, rr))}, {100 * min(share, 1.0):.3g} %)",
        witness(wq, x, wt), where="", fix=fix, rho=top, rho_x=rx, rho_r=rr, part=part,
        gain_key=key, factor=factor, det_B=det_w, **extra, **common)]


CHECK = Check(name="sampled_loop", produces=("sampled_loop",), stream="main", run=run)
