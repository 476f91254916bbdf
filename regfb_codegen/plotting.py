"""Figure of a simulation run, in the spirit of Fig. 7 of Li & Cheah.

:func:`plot_result` draws six panels: (a) the path of the tool in the plane with the regions of the
spec, (b) the tracking error, (c) the joint angles, (d) the torques, (e) the Lyapunov function V(t)
and (f) which feedback is active when, with the weight factor w(t). Matplotlib's non-interactive
Agg canvas is used (no display needed) and the PNG carries no software/date metadata, so the same
result gives the same bytes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plot_result", "region_curves"]


def _superellipse(center, semi_axes, order: int, scale: float = 1.0, n: int = 721) -> np.ndarray:
    """Points of ``sum(((x - c) / (scale a))^order) = 1`` in the plane, shape (n, 2)."""
    th = np.linspace(0.0, 2.0 * np.pi, n)
    c, s = np.cos(th), np.sin(th)
    e = 2.0 / float(order)
    a = np.asarray(semi_axes, dtype=float) * scale
    return np.column_stack([center[0] + a[0] * np.sign(c) * np.abs(c) ** e,
                            center[1] + a[1] * np.sign(s) * np.abs(s) ** e])


def _tip_set(model: Any, q_fixed: dict[int, float], q_ref: np.ndarray, n: int = 721) -> np.ndarray | None:
    """Tool positions when the joints of ``q_fixed`` (0-based) are held and q1 sweeps [-pi, pi]."""
    kin = model.functions.get("kinematics") if hasattr(model.functions, "get") else None
    if kin is None:
        return None
    Q = np.tile(np.asarray(q_ref, dtype=float).reshape(-1, 1), (1, n))
    free = 0 if 0 not in q_fixed else next((j for j in range(Q.shape[0]) if j not in q_fixed), None)
    if free is None:
        return None
    Q[free] = np.linspace(-np.pi, np.pi, n)
    for j, v in q_fixed.items():
        Q[j] = v
    x = np.asarray(kin.map(n)(Q)[0] if kin.n_out() > 1 else kin.map(n)(Q), dtype=float)
    return x[:2].T


def _task_curve(x_d, lower, upper, n: int = 721) -> np.ndarray:
    """The task region boundary ``f_T = 0`` of Eq. (27) around ``x_d``: four quarter ellipses with
    semi-axes ``x_b - x_d`` (``lower`` where ``x <= x_d``, ``upper`` otherwise)."""
    th = np.linspace(0.0, 2.0 * np.pi, n)
    c, s = np.cos(th), np.sin(th)
    ax = np.where(c > 0, upper[0] - x_d[0], x_d[0] - lower[0])
    ay = np.where(s > 0, upper[1] - x_d[1], x_d[1] - lower[1])
    return np.column_stack([x_d[0] + ax * c, x_d[1] + ay * s])


def region_curves(model: Any, q_ref: np.ndarray | None = None,
                  x_d: np.ndarray | None = None) -> list[tuple[str, np.ndarray, dict]]:
    """Curves of the regions of feature point 1 and of the r-regions, in the plane of x.

    Parameters
    ----------
    model : Model
        Uses ``model.spec`` (regions, task region, trajectory) and, for joint-space r-regions,
        ``model.functions["kinematics"]``.
    q_ref : array_like, optional
        Joint values of the joints that are neither swept nor fixed (n > 2); default ``q0``.
    x_d : array_like, optional
        A desired position of feature point 1; when given, the task region ``f_T = 0``
        (Eq. 27) around it is drawn too (it moves with ``x_d``, unlike the boundaries ``x_b``).

    Returns
    -------
    list of (label, points (k, 2), matplotlib line keywords)
        ``f_E = 0`` and its reference ``f_Er = 0`` (kappa), each internal region and its reference,
        the box of the task boundary positions ``x_b`` (and ``f_T = 0`` around ``x_d``), and the
        image of the r-region boundaries: for a joint band on joint j the tool positions with
        ``q_j = center +- half_width`` while q1 (or the first other joint) sweeps ``[-pi, pi]``;
        superellipse and box r-regions are drawn directly when r is Cartesian (expression
        regions are not drawn).
    """
    spec = model.spec
    feat = spec.features[0]
    out: list[tuple[str, np.ndarray, dict]] = []
    ext = feat.external
    out.append(("$f_E=0$", _superellipse(ext.center, ext.semi_axes, ext.order),
                dict(color="tab:blue", lw=1.4)))
    out.append((r"$f_{Er}=0$ ($\kappa_E$)",
                _superellipse(ext.center, ext.semi_axes, ext.order, ext.kappa),
                dict(color="tab:blue", lw=1.0, ls="--")))
    for j, inn in enumerate(feat.internal):
        lab = "" if j else "$f_I=0$"
        out.append((lab, _superellipse(inn.center, inn.semi_axes, inn.order),
                    dict(color="tab:red", lw=1.4)))
        out.append(("" if j else r"$f_{Ir}=0$ ($\kappa_I$)",
                    _superellipse(inn.center, inn.semi_axes, inn.order, inn.kappa),
                    dict(color="tab:red", lw=1.0, ls="--")))
    lo, up = np.asarray(feat.task.lower, float), np.asarray(feat.task.upper, float)
    if lo.size >= 2:
        box = np.array([[lo[0], lo[1]], [up[0], lo[1]], [up[0], up[1]], [lo[0], up[1]],
                        [lo[0], lo[1]]])
        out.append(("task boundaries $x_b$", box, dict(color="tab:gray", lw=0.8, ls=":")))
        if x_d is not None:
            out.append((r"$f_T=0$ around $x_d(t_{end})$", _task_curve(x_d, lo, up),
                        dict(color="tab:gray", lw=1.0, ls="-")))
    q_ref = np.asarray(spec.simulation.q0 if q_ref is None else q_ref, dtype=float)
    first = True
    for reg in spec.reaching:
        kind = type(reg).__name__
        if kind == "JointRegion":
            for sgn in (+1.0, -1.0):
                val = reg.center + sgn * reg.half_width
                pts = _tip_set(model, {reg.joint - 1: val}, q_ref)
                if pts is not None:
                    out.append(("r-region boundaries (image in x)" if first else "", pts,
                                dict(color="tab:green", lw=3.0, alpha=0.45, zorder=1)))
                    first = False
        elif spec.r.kind == "cartesian" and kind == "SuperellipseRegion":
            out.append(("r-region boundaries (image in x)" if first else "",
                        _superellipse(reg.center, reg.semi_axes, reg.order),
                        dict(color="tab:green", lw=3.0, alpha=0.45, zorder=1)))
            first = False
        elif spec.r.kind == "cartesian" and kind == "BoxRegion":
            lo, up = np.asarray(reg.lower, float), np.asarray(reg.upper, float)
            box = np.array([[lo[0], lo[1]], [up[0], lo[1]], [up[0], up[1]], [lo[0], up[1]],
                            [lo[0], lo[1]]])
            out.append(("r-region boundaries (image in x)" if first else "", box,
                        dict(color="tab:green", lw=3.0, alpha=0.45, zorder=1)))
            first = False
    return out


def _nominal_path(model: Any, result: Any) -> np.ndarray | None:
    """One period of the unweighted trajectory x_c + x_v(t) (Eq. 48)."""
    period = float(model.spec.features[0].trajectory.period)
    des = model.functions.get("desired") if hasattr(model.functions, "get") else None
    if des is not None:
        try:
            k = 721
            ts = np.linspace(0.0, period, k).reshape(1, -1)
            x = np.zeros((des.size1_in(0), 1))
            outs = des.map(k)(x, ts)
            i = des.name_out().index("x_d_nominal")
            return np.asarray(outs[i], dtype=float)[:2].T
        except Exception:  # fall back on the recorded samples
            pass
    xdn = getattr(result, "diagnostics", {}).get("x_d_nominal")
    if xdn is None:
        return None
    sel = result.t >= result.t[-1] - period
    return np.asarray(xdn)[sel][:, :2]


def plot_result(result: Any, model: Any, path_png: str, *, dpi: int = 110) -> str:
    """Draw a :class:`~regfb_codegen.simulation.SimulationResult` into a PNG.

    Parameters
    ----------
    result : SimulationResult
        The run to draw.
    model : Model
        The model it was run with (regions come from ``model.spec``).
    path_png : str
        Output file.
    dpi : int, optional
        Resolution.

    Returns
    -------
    str
        ``path_png``.
    """
    # A bare Figure renders PNG with the Agg canvas and leaves pyplot's global state alone.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13.0, 11.0), layout="constrained")
    gs = fig.add_gridspec(3, 3, width_ratios=[1.25, 1.0, 1.0])
    ax_path = fig.add_subplot(gs[0:2, 0])
    ax_err = fig.add_subplot(gs[0, 1])
    ax_q = fig.add_subplot(gs[0, 2])
    ax_tau = fig.add_subplot(gs[1, 1])
    ax_V = fig.add_subplot(gs[1, 2])
    ax_act = fig.add_subplot(gs[2, :])

    t = np.asarray(result.t, dtype=float)
    d = result.diagnostics
    x = np.asarray(d["x"], dtype=float).reshape(t.size, -1)
    x_d = np.asarray(d["x_d"], dtype=float).reshape(t.size, -1)
    met = result.metrics or {}

    # (a) path in the plane with the regions
    x_d_end = x_d[-1, :2] if t.size else None
    for label, pts, kw in region_curves(model, result.q[0] if len(result.q) else None, x_d_end):
        ax_path.plot(pts[:, 0], pts[:, 1], label=label or None, **{"zorder": 2, **kw})
    nom = _nominal_path(model, result)
    if nom is not None:
        ax_path.plot(nom[:, 0], nom[:, 1], color="black", lw=0.9, ls="--",
                     label="nominal trajectory (48)")
    ax_path.plot(x[:, 0], x[:, 1], color="tab:orange", lw=1.3, label="tip path")
    if t.size:
        ax_path.plot(*x[0, :2], "o", color="tab:green", ms=7, label="start")
        ax_path.plot(*x[-1, :2], "s", color="tab:purple", ms=7, label="end")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("$x_1$ [m]")
    ax_path.set_ylabel("$x_2$ [m]")
    ax_path.set_title("(a) path of the tool and regions")
    ax_path.grid(True, lw=0.3)
    ax_path.legend(loc="lower left", fontsize=7, framealpha=0.85)

    # (b) tracking error
    err = np.linalg.norm(x - x_d, axis=1)
    ax_err.semilogy(t, np.maximum(err, 1e-16), color="tab:orange", label=r"$|x - x_d|$ (49)")
    if "x_d_nominal" in d:
        xdn = np.asarray(d["x_d_nominal"], dtype=float).reshape(t.size, -1)
        ax_err.semilogy(t, np.maximum(np.linalg.norm(x - xdn, axis=1), 1e-16), color="gray",
                        lw=0.8, ls="--", label=r"$|x - x_{d,nom}|$ (48)")
    ax_err.axhline(1e-3, color="k", lw=0.6, ls=":", label="1 mm")
    ax_err.set_title("(b) tracking error")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("[m]")
    ax_err.grid(True, which="both", lw=0.3)
    ax_err.legend(fontsize=7)

    # (c) joint angles
    for j in range(result.q.shape[1]):
        ax_q.plot(t, result.q[:, j], label=f"$q_{j + 1}$")
    ax_q.set_title("(c) joint angles")
    ax_q.set_xlabel("t [s]")
    ax_q.set_ylabel("[rad]")
    ax_q.grid(True, lw=0.3)
    ax_q.legend(fontsize=7)

    # (d) torques
    for j in range(result.tau.shape[1]):
        if result.mode == "sampled":
            ax_tau.step(t, result.tau[:, j], where="post", label=rf"$\tau_{j + 1}$")
        else:
            ax_tau.plot(t, result.tau[:, j], label=rf"$\tau_{j + 1}$")
    ax_tau.set_title("(d) joint torques")
    ax_tau.set_xlabel("t [s]")
    ax_tau.set_ylabel("[N m]")
    ax_tau.grid(True, lw=0.3)
    ax_tau.legend(fontsize=7)

    # (e) Lyapunov function
    V = np.asarray(d["V"], dtype=float).reshape(-1)
    if np.all(V > 0):
        ax_V.semilogy(t, V, color="tab:blue")
    else:
        ax_V.plot(t, V, color="tab:blue")
    ax_V.set_title(f"(e) V(t) (58); max relative rise {met.get('lyapunov_max_increase', 0):.2g}")
    ax_V.set_xlabel("t [s]")
    ax_V.grid(True, which="both", lw=0.3)

    # (f) active feedback and weight factor
    r_act = np.asarray(d["r_active"], dtype=float).reshape(-1) > 0.5
    x_act = np.asarray(d.get("x_active", np.zeros_like(t)), dtype=float).reshape(-1) > 0.5
    ax_act.fill_between(t, 1.05, 1.45, where=r_act, step="post", color="tab:green", alpha=0.6,
                        lw=0, label="r-feedback active")
    ax_act.fill_between(t, 1.55, 1.95, where=x_act, step="post", color="tab:blue", alpha=0.6,
                        lw=0, label="x-feedback active")
    w = np.asarray(d.get("w", np.ones_like(t)), dtype=float).reshape(t.size, -1)
    for i in range(w.shape[1]):
        ax_act.plot(t, w[:, i], color="black", lw=1.0, label="w (A.1)" if i == 0 else None)
    tl = met.get("time_left_r_region")
    if tl is not None:
        ax_act.axvline(tl, color="tab:green", lw=0.8, ls="--",
                       label=f"left r-region, t = {tl:.3f} s")
    ax_act.set_ylim(-0.05, 2.05)
    ax_act.set_yticks([0, 0.5, 1, 1.25, 1.75], ["0", "0.5", "1", "r", "x"])
    ax_act.set_xlabel("t [s]")
    ax_act.set_title("(f) active feedback and weight factor w(t)")
    ax_act.grid(True, lw=0.3)
    ax_act.legend(fontsize=7, loc="center right", ncol=2)

    name = getattr(result, "spec_name", "") or getattr(model.spec, "name", "")
    te = met.get("tracking_error_max_last_period")
    sub = f"{name}: backend {result.backend}, {result.mode}"
    if te is not None:
        sub += f"; max |x - x_d| over the last period {te * 1e3:.3g} mm"
    fig.suptitle(sub)
    fig.savefig(path_png, dpi=dpi, metadata={"Software": None})
    return path_png
