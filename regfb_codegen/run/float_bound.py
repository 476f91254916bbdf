"""The float build's torque against the double controller: a running-error bound per sample.

The generated C prints each CasADi SX function instruction by instruction
(:mod:`regfb_codegen.emit.cemit`), so the float build executes exactly the operations of the
function's instruction list, each rounded to float. :func:`running_error` walks the same list
in double (vectorised over samples) and carries, beside every value ``v``, a first-order bound
``e_v`` of the float build's absolute error in it (running error analysis, Higham, *Accuracy
and Stability of Numerical Algorithms*, 2nd ed., Sec. 3.3):

    e_v = sum_a |d op / d a| e_a + rho_op u |v|,   u = 2^-24 (float's unit roundoff),

with ``rho = 1`` for ``+ - * /`` and ``sqrt`` (correctly rounded in IEEE 754), ``rho = 0`` for
the exact operations (negation, ``fabs``, ``2x``, copies, comparisons, selections) and
:data:`RHO_LIBM` for the libm functions (``sinf``, ``powf``, ...; newlib's are within 2 ulp, an
ulp being at most ``2u|v|``). A constant's error is exactly ``|c - fl(c)|``; an input's is 0 (the
check below evaluates the double controller on the reals the target received). Cancellation is
where ``e_v`` exceeds ``u |v|`` by far: at the entry of a weight band ``w = 1 - y`` with ``y``
near 1 (Appendix A of Li and Cheah, Automatica 2013, Eq. A.2) has ``e_w ~ u`` while ``w`` is
4e-10.

:func:`replay_on_host` evaluates the host's double controller (the generated C,
``backend="c"``) on exactly the frames the float target received (its q, qd, x, visibility,
its own theta_hat, its time) and gives this bound per sample and joint; :func:`check_replay`
holds the target's torque to :data:`BOUND_FACTOR` times it. The bound is first order
(products of errors are dropped) and does not follow a comparison that rounding flips (the
float build may then take the other branch of a region's switch): both are what the factor
is for.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["U_FLOAT", "RHO_LIBM", "BOUND_FACTOR", "TRAJECTORY_BOUND", "running_error",
           "replay_on_host", "check_replay", "count_flips", "closed_loop_check"]

#: Unit roundoff of IEEE binary32 (round to nearest).
U_FLOAT = 2.0 ** -24
#: Rounding factor of a libm function (2 ulp, an ulp at most 2 u |v|).
RHO_LIBM = 4.0
#: The check's factor on the first-order bound (second-order terms, flipped comparisons).
BOUND_FACTOR = 2.0

_EXACT = {"ASSIGN", "NEG", "FABS", "TWICE", "LT", "LE", "EQ", "NE", "NOT", "AND", "OR",
          "SIGN", "FLOOR", "CEIL", "FMIN", "FMAX", "IF_ELSE_ZERO", "COPYSIGN"}
_ROUNDED = {"ADD", "SUB", "MUL", "DIV", "SQ", "INV", "SQRT"}


def _partials(op: str, a: np.ndarray, b: np.ndarray, v: np.ndarray
              ) -> tuple[np.ndarray | float, np.ndarray | float]:
    """``(|d op/d a|, |d op/d b|)`` at the double values."""
    with np.errstate(all="ignore"):
        table: dict[str, Any] = {
            "ASSIGN": (1.0, 0.0), "NEG": (1.0, 0.0), "FABS": (1.0, 0.0), "TWICE": (2.0, 0.0),
            "ADD": (1.0, 1.0), "SUB": (1.0, 1.0), "MUL": (np.abs(b), np.abs(a)),
            "DIV": (1.0 / np.abs(b), np.abs(v / b)), "SQ": (2.0 * np.abs(a), 0.0),
            "INV": (np.abs(v * v), 0.0), "SQRT": (0.5 / np.abs(v), 0.0),
            "EXP": (np.abs(v), 0.0), "EXPM1": (np.abs(v + 1.0), 0.0),
            "LOG": (1.0 / np.abs(a), 0.0), "LOG1P": (1.0 / np.abs(1.0 + a), 0.0),
            "SIN": (np.abs(np.cos(a)), 0.0), "COS": (np.abs(np.sin(a)), 0.0),
            "TAN": (1.0 + v * v, 0.0), "ASIN": (1.0 / np.sqrt(np.abs(1.0 - a * a)), 0.0),
            "ACOS": (1.0 / np.sqrt(np.abs(1.0 - a * a)), 0.0), "ATAN": (1.0 / (1.0 + a * a), 0.0),
            "SINH": (np.abs(np.cosh(a)), 0.0), "COSH": (np.abs(np.sinh(a)), 0.0),
            "TANH": (1.0 - v * v, 0.0), "ASINH": (1.0 / np.sqrt(1.0 + a * a), 0.0),
            "ACOSH": (1.0 / np.sqrt(np.abs(a * a - 1.0)), 0.0),
            "ATANH": (1.0 / np.abs(1.0 - a * a), 0.0),
            "ERF": (2.0 / np.sqrt(np.pi) * np.exp(-a * a), 0.0),
            "HYPOT": (np.abs(a / v), np.abs(b / v)),
            "FMOD": (1.0, np.abs(np.trunc(a / b))), "REMAINDER": (1.0, np.abs(np.round(a / b))),
            "COPYSIGN": (1.0, 0.0),
        }
        if op in table:
            return table[op]
        if op in ("POW", "CONSTPOW"):
            return (np.abs(b * np.power(a, b - 1.0)), np.abs(np.log(np.abs(a)) * v))
        if op == "ATAN2":
            r2 = a * a + b * b
            return (np.abs(b / r2), np.abs(a / r2))
    return (0.0, 0.0)


def _apply(op: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The double value of one instruction (NumPy; the generated C's semantics)."""
    with np.errstate(all="ignore"):
        simple = {"ASSIGN": lambda: a, "ADD": lambda: a + b, "SUB": lambda: a - b,
                  "MUL": lambda: a * b, "DIV": lambda: a / b, "NEG": lambda: -a,
                  "SQ": lambda: a * a, "TWICE": lambda: a + a, "INV": lambda: 1.0 / a,
                  "SQRT": lambda: np.sqrt(a), "EXP": lambda: np.exp(a),
                  "EXPM1": lambda: np.expm1(a), "LOG": lambda: np.log(a),
                  "LOG1P": lambda: np.log1p(a), "POW": lambda: np.power(a, b),
                  "CONSTPOW": lambda: np.power(a, b), "SIN": lambda: np.sin(a),
                  "COS": lambda: np.cos(a), "TAN": lambda: np.tan(a),
                  "ASIN": lambda: np.arcsin(a), "ACOS": lambda: np.arccos(a),
                  "ATAN": lambda: np.arctan(a), "ATAN2": lambda: np.arctan2(a, b),
                  "SINH": lambda: np.sinh(a), "COSH": lambda: np.cosh(a),
                  "TANH": lambda: np.tanh(a), "ASINH": lambda: np.arcsinh(a),
                  "ACOSH": lambda: np.arccosh(a), "ATANH": lambda: np.arctanh(a),
                  "FABS": lambda: np.abs(a), "FLOOR": lambda: np.floor(a),
                  "CEIL": lambda: np.ceil(a), "FMOD": lambda: np.fmod(a, b),
                  "REMAINDER": lambda: a - np.round(a / b) * b,
                  "COPYSIGN": lambda: np.copysign(a, b), "HYPOT": lambda: np.hypot(a, b),
                  "FMIN": lambda: np.fmin(a, b), "FMAX": lambda: np.fmax(a, b),
                  "SIGN": lambda: np.where(a > 0, 1.0, np.where(a < 0, -1.0, a)),
                  "IF_ELSE_ZERO": lambda: np.where((a != 0) | np.isnan(a), b, 0.0),
                  "LT": lambda: (a < b) * 1.0, "LE": lambda: (a <= b) * 1.0,
                  "EQ": lambda: (a == b) * 1.0, "NE": lambda: (a != b) * 1.0,
                  "NOT": lambda: (a == 0) * 1.0, "AND": lambda: ((a != 0) & (b != 0)) * 1.0,
                  "OR": lambda: ((a != 0) | (b != 0)) * 1.0}
        if op == "ERF":
            from scipy.special import erf

            return np.asarray(erf(a), dtype=float)
        return np.asarray(simple[op](), dtype=float)


def _error(op: str, a: np.ndarray, b: np.ndarray, ea: np.ndarray, eb: np.ndarray,
           v: np.ndarray) -> np.ndarray:
    """The propagated error bound of one instruction's result."""
    if op in ("LT", "LE", "EQ", "NE", "NOT", "AND", "OR", "SIGN", "FLOOR", "CEIL"):
        return np.zeros_like(v)
    if op in ("FMIN", "FMAX"):
        return np.where(v == a, ea, eb)
    if op == "IF_ELSE_ZERO":
        return np.where((a != 0) | np.isnan(a), eb, 0.0)
    da, db = _partials(op, a, b, v)
    rho = 0.0 if op in _EXACT else 1.0 if op in _ROUNDED else RHO_LIBM
    with np.errstate(all="ignore"):  # an exact operand adds nothing, whatever its partial
        ta = np.where(ea == 0.0, 0.0, da * ea)
        tb = np.where(eb == 0.0, 0.0, db * eb)
        return np.asarray(ta + tb + rho * U_FLOAT * np.abs(v), dtype=float)


_COMPARE = ("LT", "LE", "EQ", "NE")
#: Samples evaluated together by :func:`replay_on_host` (memory: slots x samples x 8 bytes).
_CHUNK = 1000


def _apply_float(op: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """One instruction in float: IEEE binary32 for ``+ - * /``, ``sqrt`` and the exact
    operations (NumPy's float32 arithmetic, as the FPU's), libm functions rounded from double."""
    a32, b32 = a.astype(np.float32), b.astype(np.float32)
    with np.errstate(all="ignore"):
        basic = {"ADD": lambda: a32 + b32, "SUB": lambda: a32 - b32, "MUL": lambda: a32 * b32,
                 "DIV": lambda: a32 / b32, "SQ": lambda: a32 * a32, "TWICE": lambda: a32 + a32,
                 "INV": lambda: np.float32(1.0) / a32, "SQRT": lambda: np.sqrt(a32)}
        if op in basic:
            return np.asarray(basic[op](), dtype=np.float32)
        return _apply(op, a32.astype(float), b32.astype(float)).astype(np.float32)


def running_error(f: Any, inputs: list[np.ndarray]) -> dict[str, Any]:
    """Values and first-order float error bounds of an SX function's outputs.

    Beside the double values and their bounds the instruction list is also run in float
    (:func:`_apply_float`: what the float build computes, libm aside). A comparison whose
    operands are within their error bounds of each other (``|a - b| <= e_a + e_b``: the state
    is on a region's boundary to the float build's rounding) may come out the other way in
    float; there the double values take the float branch (the law evaluated on the side the
    float build is on), and the sample is marked. A comparison that is not that close keeps
    its double outcome, so a float build that takes another branch there shows as an error.

    Parameters
    ----------
    f : casadi.Function
        An SX function (as :mod:`regfb_codegen.emit.cemit` prints it).
    inputs : list of numpy.ndarray
        Per input, ``(samples, numel)`` dense column-major values; their error is taken as 0
        (the reals the float build received).

    Returns
    -------
    dict
        Per output, lists of ``(samples, numel)`` arrays: ``values`` (double, on the float
        build's side of each close comparison), ``bounds`` (of ``|float - double|``),
        ``float`` (the float run); ``branched``, ``(samples,)`` booleans: a close comparison
        went the other way in float.
    """
    from regfb_codegen.emit.ops import casadi_ops

    names = {v: k for k, v in casadi_ops().items()}
    samples = inputs[0].shape[0] if inputs else 1
    in_pos = [[int(p) for p in f.sparsity_in(i).find()] for i in range(f.n_in())]
    out_pos = [[int(p) for p in f.sparsity_out(i).find()] for i in range(f.n_out())]
    values = [np.zeros((samples, int(f.numel_out(i)))) for i in range(f.n_out())]
    bounds = [np.zeros_like(v) for v in values]
    floats = [np.zeros_like(v) for v in values]
    branched = np.zeros(samples, dtype=bool)
    w: dict[int, np.ndarray] = {}
    e: dict[int, np.ndarray] = {}
    w32: dict[int, np.ndarray] = {}
    zero = np.zeros(samples)
    for k in range(f.n_instructions()):
        op = names[f.instruction_id(k)]
        ins = [int(i) for i in f.instruction_input(k)]
        outs = [int(i) for i in f.instruction_output(k)]
        if op == "INPUT":
            v = np.asarray(inputs[ins[0]][:, in_pos[ins[0]][ins[1]]], dtype=float)
            w[outs[0]], e[outs[0]], w32[outs[0]] = v, zero, v.astype(np.float32)
        elif op == "CONST":
            c = float(f.instruction_constant(k))
            w[outs[0]], w32[outs[0]] = np.full(samples, c), np.full(samples, np.float32(c))
            e[outs[0]] = np.full(samples, abs(c - float(np.float32(c))) if np.isfinite(c)
                                 else 0.0)
        elif op == "OUTPUT":
            at = (slice(None), out_pos[outs[0]][outs[1]])
            values[outs[0]][at], bounds[outs[0]][at] = w[ins[0]], e[ins[0]]
            floats[outs[0]][at] = w32[ins[0]]
        else:
            a, ea, a32 = w[ins[0]], e[ins[0]], w32[ins[0]]
            b, eb, b32 = ((w[ins[1]], e[ins[1]], w32[ins[1]]) if len(ins) > 1
                          else (zero, zero, zero.astype(np.float32)))
            v = _apply(op, a, b)
            v32 = _apply_float(op, a32, b32)
            if op in _COMPARE or op == "SIGN":
                with np.errstate(invalid="ignore"):
                    close = np.abs(a - b) <= ea + eb
                flip = close & (v32 != v)
                if np.any(flip):
                    v = np.where(flip, v32.astype(float), v)
                    branched |= flip
            e[outs[0]] = _error(op, a, b, ea, eb, v)
            w[outs[0]], w32[outs[0]] = v, v32
    return {"values": values, "bounds": bounds, "float": floats, "branched": branched}


def replay_on_host(model: Any, frames: list[Any], precision: str = "float",
                   theta_hat0: Any = None) -> dict[str, np.ndarray]:
    """The host's double controller on exactly the inputs the target had, with the bound.

    Parameters
    ----------
    model : Model
        The model.
    frames : list of Frame
        :attr:`regfb_codegen.run.firmware_loop.TargetController.frames` of a run: each frame's
        reals as received; the target's own theta_hat before each step (its reply to the
        previous frame) and the time it computes
        (:func:`~regfb_codegen.run.firmware_loop.frame_time`) complete the inputs.
    precision : {"double", "float"}
        The build that ran (rounds theta_hat(0) and the time as it did).
    theta_hat0 : array_like, optional
        theta_hat before the first frame (default ``model.theta_hat0``).

    Returns
    -------
    dict
        ``(len(frames), n)`` arrays: ``tau`` (the host's generated C in double,
        ``backend="c"``, clamped to ``robot.torque_limits`` as ``step`` clamps),
        ``tau_target``, ``bound`` (:func:`running_error` of the controller function the
        target called, plus the limit's rounding where a joint is clamped) and ``error``
        (``|tau_target - tau|``); ``theta_hat`` ``(len(frames), p)``, the target's before
        each step.
    """
    from regfb_codegen.run.actuators import saturate, torque_limits
    from regfb_codegen.run.backends import load_backend
    from regfb_codegen.run.firmware_loop import frame_time

    backend = load_backend(model, "c")
    limits = torque_limits(model)
    real = np.float32 if precision == "float" else np.float64
    th = np.asarray(model.theta_hat0 if theta_hat0 is None else theta_hat0,
                    dtype=float).astype(real).astype(float)
    period = 1.0 / float(model.spec.simulation.rate_hz)
    N = len(frames)
    n = frames[0].tau.size if N else 0
    tau, tau_t, bound = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
    ths = np.zeros((N, th.size))
    reference, emulated = tau.copy(), tau.copy()
    branched = np.zeros(N, dtype=bool)
    groups: dict[str, list[int]] = {"controller": [], "controller_measured": []}
    args: list[dict[str, Any]] = []
    for i, fr in enumerate(frames):
        a: dict[str, Any] = {"q": fr.q, "qd": fr.qd, "t": frame_time(fr.k, period, precision),
                             "theta_hat": th}
        if fr.x_meas is None:
            out = backend.controller(a["q"], a["qd"], a["t"], th)
            groups["controller"].append(i)
        else:
            a.update(x_meas=fr.x_meas, visible=fr.visible,
                     **({} if fr.r_meas is None else {"r_meas": fr.r_meas}))
            out = backend.controller_measured(*a.values())
            groups["controller_measured"].append(i)
        args.append(a)
        tau[i] = saturate(np.asarray(out[0], dtype=float).reshape(-1), limits)
        tau_t[i], ths[i] = fr.tau, th
        th = fr.theta_hat_next
    if precision == "float":
        for key, rows in groups.items():
            if not rows:
                continue
            f = model.functions[key]
            j = f.name_out().index("tau")
            for start in range(0, len(rows), _CHUNK):  # a work vector of samples per slot
                part = rows[start:start + _CHUNK]
                inputs = [np.array([np.atleast_1d(np.asarray(args[i][nm], dtype=float)).ravel()
                                    for i in part]) for nm in f.name_in()]
                run = running_error(f, inputs)
                bound[part] = run["bounds"][j]
                reference[part] = saturate(run["values"][j], limits)
                emulated[part] = saturate(run["float"][j], limits)
                branched[part] = run["branched"]
        if limits is not None:  # the float build clamps to fl(limit)
            lim = np.asarray(limits, dtype=float)
            clamped = np.abs(reference) >= lim  # clamping moves two values closer, never apart
            bound = bound + np.where(clamped, np.abs(lim - lim.astype(np.float32).astype(float)),
                                     0.0)
    else:
        reference, emulated = tau, tau
    return {"tau": tau, "tau_target": tau_t, "bound": bound, "reference": reference,
            "error": np.abs(tau_t - reference), "emulated": emulated, "branched": branched,
            "theta_hat": ths}


def check_replay(replay: dict[str, np.ndarray], factor: float = BOUND_FACTOR
                 ) -> dict[str, Any]:
    """How the target's torque stands against ``factor`` times the running-error bound.

    Returns
    -------
    dict
        ``ratio`` (the largest ``error / bound`` over samples and joints; the check passes
        at most ``factor``), ``sample`` and ``joint`` of it, ``error`` and ``bound`` there,
        ``violations`` (entries above ``factor`` times the bound), ``ok``, and
        ``error_relative`` (the largest error over the largest ``|tau|``) and
        ``bound_relative`` (the largest bound over the largest ``|tau|``); ``branched_samples``
        (where a comparison within rounding of its boundary went the other way in float) and
        ``branch_shift`` (the largest change of the double torque that taking the float side
        there makes); ``emulated_vs_target`` (the float run of :func:`running_error` against
        the target, over the largest ``|tau|``: libm's differences).
    """
    err, bnd = replay["error"], replay["bound"]
    if err.size == 0:
        return {"ratio": 0.0, "ok": True, "violations": 0, "samples": 0}
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(err == 0.0, 0.0, err / bnd)
    k, j = np.unravel_index(int(np.argmax(np.where(np.isnan(ratio), np.inf, ratio))),
                            ratio.shape)
    scale = max(float(np.max(np.abs(replay["tau"]))), 1e-300)
    viol = int(np.count_nonzero(~(ratio <= factor)))  # a NaN ratio is a violation
    branched = np.asarray(replay.get("branched", np.zeros(err.shape[0], dtype=bool)))
    shift = np.abs(replay["reference"] - replay["tau"]).max(axis=1)
    return {"ratio": float(ratio[k, j]), "sample": int(k), "joint": int(j),
            "error": float(err[k, j]), "bound": float(bnd[k, j]), "violations": viol,
            "ok": viol == 0, "samples": int(err.shape[0]),
            "error_relative": float(np.max(err)) / scale,
            "bound_relative": float(np.max(bnd)) / scale,
            "branched_samples": [int(i) for i in np.flatnonzero(branched)],
            "branch_shift": float(np.max(shift, initial=0.0)),
            "emulated_vs_target": float(np.max(np.abs(replay["emulated"]
                                                      - replay["tau_target"]))) / scale}


#: The float build's closed loop against the host double loop, relative (the worst of q, qd,
#: theta_hat, tau over the samples before the first discontinuity event, see
#: :func:`closed_loop_check`; and the tracking error at the end of the window).
TRAJECTORY_BOUND = 1e-4


def _deviation(target: Any, host: Any, k: int) -> np.ndarray:
    """Per sample, the worst over q, qd, theta_hat, tau of ``|a_k - b_k|_inf / max |b|_inf``."""
    from regfb_codegen.run.firmware_loop import COMPARED

    out = np.zeros(k)
    for name in COMPARED:
        a, b = getattr(target, name)[:k], getattr(host, name)[:k]
        scale = float(np.max(np.abs(b))) if b.size else 0.0
        d = np.max(np.abs(a - b), axis=1) if a.ndim > 1 else np.abs(a - b)
        out = np.maximum(out, d / scale if scale > 0 else d)
    return out


def count_flips(model: Any, target: Any, host: Any, k: int) -> np.ndarray:
    """Samples at which the two runs' encoder counts (``simulation.sensing.encoder_counts``)
    differ, from their ``q_meas`` diagnostics (empty without encoders)."""
    sensing = getattr(model.spec.simulation, "sensing", None)
    counts = getattr(sensing, "encoder_counts", None)
    qa, qb = target.diagnostics.get("q_meas"), host.diagnostics.get("q_meas")
    if counts is None or qa is None or qb is None:
        return np.zeros(0, dtype=int)
    delta = 2.0 * np.pi / np.asarray(counts, dtype=float)
    ca = np.round(np.asarray(qa[:k]) / delta)
    cb = np.round(np.asarray(qb[:k]) / delta)
    return np.flatnonzero(np.any(ca != cb, axis=1))


def closed_loop_check(model: Any, target: Any, host: Any, frames: list[Any]) -> dict[str, Any]:
    """The float build's documented bounds on one closed-loop run (README, "Float bound").

    1. Controller, every sample: the target's torque within :data:`BOUND_FACTOR` times the
       running-error bound of the host double controller on the same inputs
       (:func:`replay_on_host`, :func:`check_replay`).
    2. Trajectory: the worst relative difference of q, qd, theta_hat, tau from the host double
       loop at most :data:`TRAJECTORY_BOUND` over the samples before the first discontinuity
       event: a sample where the two runs' encoder counts differ (a float torque difference
       moved the plant across a count boundary; one count then steps the filtered qd and so
       tau) or where a comparison of the law within rounding of its boundary went the other
       way (:func:`running_error`); over the whole run when there is none.
    3. Metrics: the tracking error at the end of the window within :data:`TRAJECTORY_BOUND`
       relative of the host's.

    Parameters
    ----------
    model : Model
        The model.
    target, host : SimulationResult
        The float firmware-in-the-loop run and the host double run over the same window.
    frames : list of Frame
        The target run's frames.

    Returns
    -------
    dict
        ``ok``, ``problem`` (one line, empty when ok), ``controller`` (:func:`check_replay`),
        ``count_flips`` (number; ``first_count_flip`` the first sample or ``None``),
        ``first_branch``, ``first_event``, ``before_event`` (the worst deviation before it),
        ``first_above_1e-6`` (first sample whose deviation exceeds 1e-6, or ``None``),
        ``whole_run`` and ``tracking_error_relative``.
    """
    k = min(target.t.size, host.t.size, len(frames))
    ctrl = check_replay(replay_on_host(model, frames[:k], "float"))
    flips = count_flips(model, target, host, k)
    dev = _deviation(target, host, k)
    first_flip = int(flips[0]) if flips.size else None
    first_branch = ctrl["branched_samples"][0] if ctrl["branched_samples"] else None
    events = [e for e in (first_flip, first_branch) if e is not None]
    first_event = min(events) if events else None
    before = float(np.max(dev[:first_event], initial=0.0))
    above = np.flatnonzero(dev > 1e-6)
    te_t = float(target.metrics.get("tracking_error_final", float("nan")))
    te_h = float(host.metrics.get("tracking_error_final", float("nan")))
    te_rel = abs(te_t - te_h) / abs(te_h) if te_h else abs(te_t - te_h)
    problem = ""
    if not ctrl["ok"]:
        problem = (f"float torque beyond {BOUND_FACTOR:g} x its running-error bound at "
                   f"{ctrl['violations']} sample-joint entries (worst: sample {ctrl['sample']}, "
                   f"joint {ctrl['joint']}, error {ctrl['error']:.3g} N m, bound "
                   f"{ctrl['bound']:.3g} N m)")
    elif not before <= TRAJECTORY_BOUND:
        where = "the run" if first_event is None else f"sample {first_event}"
        problem = (f"float closed loop {before:.3g} relative from the host double loop before "
                   f"{where} (bound {TRAJECTORY_BOUND:g})")
    elif not te_rel <= TRAJECTORY_BOUND:
        problem = (f"float tracking error {te_t:.7g} against the host's {te_h:.7g} "
                   f"({te_rel:.3g} relative, bound {TRAJECTORY_BOUND:g})")
    return {"ok": not problem, "problem": problem, "controller": ctrl,
            "count_flips": int(flips.size), "first_count_flip": first_flip,
            "first_branch": first_branch, "first_event": first_event, "before_event": before,
            "first_above_1e-6": int(above[0]) if above.size else None,
            "whole_run": float(np.max(dev, initial=0.0)), "tracking_error_relative": te_rel}
