"""The firmware interface's context: what ``P_fw.h``, ``P_fw.c``, the golden-vector tests, the
example loop and the host simulation print about ``P_init`` and ``P_step``.

The structs of ``P_fw.h`` come from one description per member (:class:`Field`), which drives
the C declaration, the layout documented in the header and the ctypes Structure of the binding.
``P_step`` calls the control law (54) and adaptation law (55) (predicted or measured task
variables, constant or runtime gains) and integrates theta_hat; its time is ``k T`` modulo the
trajectory period, kept exactly (:data:`FIRMWARE_TIME_STEPS`). Return codes:
:data:`FIRMWARE_STATUS` (README).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from regfb_codegen.core.escape import c_comment
from regfb_codegen.emit.functions import Func
from regfb_codegen.emit.text import c_double, c_real
from regfb_codegen.errors import GenerationError

__all__ = [
    "FIRMWARE_STEP_VECTORS",
    "FIRMWARE_PERIOD_RANGE",
    "FIRMWARE_TIME_STEPS",
    "FIRMWARE_STATUS",
    "FLOAT_TOLERANCE",
    "FLOAT_TOLERANCE_DOC",
    "Field",
    "struct_layout",
    "function_named",
    "has_r_meas",
    "fw_call",
    "fw_structs",
    "firmware_context",
]

#: Steps of the firmware step sequence in the golden vectors.
FIRMWARE_STEP_VECTORS = 200
#: Control periods accepted by ``<prefix>_init`` [s] (and at most the trajectory period).
FIRMWARE_PERIOD_RANGE = (1e-6, 1.0)
#: Step counts at which the golden vectors check the firmware's time t against k T modulo the
#: trajectory period (computed exactly in Python): 2^24 (where a float k T is quantised to the
#: float spacing at 16777 s, 2 ms at 1 kHz) and 2^31 (where a 32-bit counter ended), each with
#: its neighbours, and 2^40.
FIRMWARE_TIME_STEPS = (2**24 - 1, 2**24, 2**24 + 1, 2**31 - 1, 2**31, 2**31 + 1, 2**40)
#: Return codes of ``<prefix>_init`` and ``<prefix>_step`` (``<prefix>_fw.h``, README).
FIRMWARE_STATUS = (
    ("OK", 0, "success"),
    ("E_NULL", -1, "an argument is NULL; nothing is written"),
    ("E_FLAG", -2, "step: in->measured is not 0 or 1, or (measured = 1) an in->visible entry "
     "is not 0 or 1; neither the state nor *out is written"),
    ("E_INPUT", -3, "step: a non-finite input (NaN, +-Inf) in in->q, in->qd or, with "
     "measured = 1, in the x_meas entries of a visible feature point or in r_meas; the state "
     "is unchanged and *out holds the safe output"),
    ("E_OUTPUT", -4, "step: the law's result is not finite (tau, d theta_hat/dt or the updated "
     "theta_hat: e.g. an overflow at huge qd); the state is unchanged and *out holds the safe "
     "output"),
    ("E_STATE", -5, "step, set_steps, time: the state is not initialised (init was not called "
     "or failed); step writes the safe output"),
    ("E_PERIOD", -6, "init: params->period is not finite or outside [PERIOD_MIN, PERIOD_MAX], "
     "or longer than the trajectory period, or the trajectory period is 2^31 periods or more; "
     "the state is left unusable (step returns E_STATE)"),
    ("E_THETA", -7, "init: a params->theta_hat0 entry is not finite; the state is left "
     "unusable"),
    ("E_GAINS", -8, "init (runtime gains): a params->gains entry is not finite or not > 0; the "
     "state is left unusable"),
)
#: Tolerance of the float build on the golden vectors (``make test-float``), and its basis.
FLOAT_TOLERANCE = "2e-3"
FLOAT_TOLERANCE_DOC = "normwise; measured worst 4.2e-4 (theta_hat_dot) on x86-64 glibc and Cortex-M4 newlib, see README"


_INT_KINDS = {"int32": ("int32_t", "_ct.c_int32", 4), "uint32": ("uint32_t", "_ct.c_uint32", 4),
              "uint64": ("uint64_t", "_ct.c_uint64", 8)}


@dataclass(frozen=True)
class Field:
    """One member of a firmware struct: ``real`` (``P_real``), ``int32``, ``uint32`` or
    ``uint64`` entries."""

    name: str
    kind: str  # "real" | "int32" | "uint32" | "uint64"
    count: int  # 0: a scalar member, else an array of count entries
    count_macro: str  # the C macro of count ("" for a scalar)
    doc: tuple[str, ...]  # comment lines

    def c_decl(self, real: str) -> str:
        ctype = real if self.kind == "real" else _INT_KINDS[self.kind][0]
        return f"{ctype} {self.name}" + (f"[{self.count_macro}];" if self.count else ";")

    def ctypes_type(self) -> str:
        base = "_D" if self.kind == "real" else _INT_KINDS[self.kind][1]
        return f"{base} * {self.count}" if self.count else base


def struct_layout(fields: Sequence[Field], real_size: int) -> tuple[list[tuple[str, int]], int]:
    """Offsets and size of a struct on an ABI with natural alignment.

    Each member is aligned to the size of its scalar type (x86-64, AArch64 and ARM AAPCS, where
    double and uint64_t are 8-aligned).

    Parameters
    ----------
    fields : sequence of Field
        The members, in order.
    real_size : int
        ``sizeof(P_real)``: 8 (double build) or 4 (float build).

    Returns
    -------
    list of (str, int), int
        Each member's name and offset, and the struct's size.
    """
    offset, align_max, out = 0, 1, []
    for f in fields:
        size = real_size if f.kind == "real" else _INT_KINDS[f.kind][2]
        offset = (offset + size - 1) // size * size
        out.append((f.name, offset))
        offset += size * max(f.count, 1)
        align_max = max(align_max, size)
    return out, (offset + align_max - 1) // align_max * align_max


def _struct_context(name: str, fields: Sequence[Field], real: str) -> dict[str, Any]:
    decls = [f.c_decl(real) for f in fields]
    width = max(len(d) for d in decls) + 1
    lines: list[str] = []
    for f, d in zip(fields, decls, strict=True):
        doc = [c_comment(t) for t in f.doc]
        if len(doc) == 1 and width + len(doc[0]) + 10 <= 100:
            lines.append(f"{d.ljust(width)}/* {doc[0]} */")
        else:
            lines.append("/* " + doc[0] + ("" if len(doc) > 1 else " */"))
            lines += [" * " + t for t in doc[1:-1]]
            if len(doc) > 1:
                lines.append(" * " + doc[-1] + " */")
            lines.append(d)
    layout = []
    for label, size in (("double", 8), ("float", 4)):
        offs, total = struct_layout(fields, size)
        layout.append(f"{label} build: " + ", ".join(f"{n} @{o}" for n, o in offs)
                      + f"; sizeof {total}")
    return {"name": name, "lines": lines, "layout": layout,
            "ctypes_fields": [(f.name, f.ctypes_type()) for f in fields]}


# --------------------------------------------------------------------------------------------
# the renderer


def function_named(functions: Sequence[Func], name: str) -> Func:
    """The record of the generated function ``name``.

    Parameters
    ----------
    functions : sequence of Func
        :func:`regfb_codegen.emit.functions.function_records`.
    name : str
        A function name.

    Returns
    -------
    Func
        The first record of that name.
    """
    return next(f for f in functions if f.name == name)


def has_r_meas(model: Any) -> bool:
    """Whether the measured controller reads a measured r (``r_meas``).

    Parameters
    ----------
    model : Model
        A model built by :func:`regfb_codegen.build`.

    Returns
    -------
    bool
        ``"r_meas"`` is an input of ``controller_measured``.
    """
    return "r_meas" in model.functions["controller_measured"].name_in()


def fw_call(functions: Sequence[Func], name: str) -> str:
    """The call of the pure function ``name`` in ``<prefix>_step`` (firmware template).

    Parameters
    ----------
    functions : sequence of Func
        The generated functions.
    name : str
        ``controller``, ``controller_measured`` or their tunable variants.

    Returns
    -------
    str
        C source of the call.
    """
    f = function_named(functions, name)
    where = {"q": "in->q", "qd": "in->qd", "t": "t", "theta_hat": "state->theta_hat",
             "gains": "state->gains", "x_meas": "in->x_meas", "r_meas": "in->r_meas",
             "visible": "visible", "tau": "tau", "theta_hat_dot": "theta_hat_dot"}
    args = [where[a.name] + ("[0]" if a.name == "visible" and a.scalar else "")
            for a in f.inputs + f.outputs]
    return f"{f.c_name}({', '.join(args)})"


def fw_structs(model: Any, functions: Sequence[Func], prefix: str) -> dict[str, dict[str, Any]]:
    """The structs of ``<prefix>_fw.h``: C declarations, documented layout, ctypes fields.

    Parameters
    ----------
    model : Model
        A model built by :func:`regfb_codegen.build`.
    functions : sequence of Func
        Its generated functions.
    prefix : str
        ``codegen.prefix``.

    Returns
    -------
    dict
        ``"params"``, ``"inputs"``, ``"outputs"``, ``"state"`` -> ``{"name", "lines", "layout",
        "ctypes_fields"}``.
    """
    m, P, real = model, prefix.upper(), f"{prefix}_real"
    spec = m.spec
    runtime = getattr(spec.codegen, "gains", "constant") == "runtime"
    gains = Field("gains", "real", len(m.gain_names), f"{P}_N_GAINS",
                   (f"k_p, alpha_x, alpha_r, K_s[], L_d[] (see {P}_N_GAINS)",))
    theta_doc = ("initial estimate theta_hat(0) of the base parameters:",
                 *[f"  [{k}] {t}" for k, t in enumerate(m.theta_names)])
    params = [Field("theta_hat0", "real", m.p, f"{P}_N_THETA", theta_doc),
              Field("period", "real", 0, "", (
                  f"control period T [s]: {P}_PERIOD_MIN <= T <= {P}_PERIOD_MAX, and",
                  f"  T <= {P}_TRAJECTORY_PERIOD"))]
    params += [gains] if runtime else []
    xu, ru = spec.x.units or "image units", spec.r.units or "image units"
    d = m.nx // m.m
    x_where = ("(one feature point)" if m.m == 1 else
               f"feature point i in entries {d}i .. {d}i + {d - 1}")
    inputs = [
        Field("q", "real", m.n, f"{P}_N_JOINTS", ("joint angles [rad]",)),
        Field("qd", "real", m.n, f"{P}_N_JOINTS", ("joint velocities [rad/s]",)),
        Field("measured", "int32", 0, "", (
            "0 (the default of a zero-initialised struct): the controller uses the model's",
            "  prediction x(q)" + (", r(q)" if has_r_meas(model) else "")
            + " from q and reads none of the fields below;",
            "1: it uses x_meas and visible" + (" and r_meas" if has_r_meas(model) else "")
            + f" ({function_named(functions, 'controller_measured').c_name});",
            "any other value: step returns -2 and changes nothing.")),
        Field("visible", "int32", m.m, f"{P}_N_FEATURES", (
            "per feature point, read when measured = 1: 1 visible, 0 not visible (its",
            "  x-feedback and weight factor are zero, its x_meas entries are not read and",
            "  may be NaN); any other value: step returns -2 and changes nothing.")),
        Field("x_meas", "real", m.nx, f"{P}_N_X", (
            f"measured x [{xu}] {x_where}, read when measured = 1",)),
    ]
    if has_r_meas(model):
        inputs.append(Field("r_meas", "real", m.nr, f"{P}_N_R", (
            f"measured r [{ru}], read when measured = 1 (r has no visibility flag:",
            "  the reaching feedback must always exist)")))
    limits = spec.robot.torque_limits is not None
    outputs = [
        Field("tau", "real", m.n, f"{P}_N_JOINTS", (
            "joint torques to apply until the next step [N m]"
            + (", each within +-its limit;" if limits else ";"),
            f"  the safe torque 0 on {P}_E_INPUT, {P}_E_OUTPUT and {P}_E_STATE")),
        Field("theta_hat", "real", m.p, f"{P}_N_THETA",
               ("theta_hat after this step's update (unchanged on a refused step)",)),
        Field("saturated", "int32", m.n, f"{P}_N_JOINTS", (
            (f"per joint: 1 if tau was clamped to +-{P}_TORQUE_LIMITS this step, else 0"
             if limits else "per joint: 1 if tau was clamped to its limit, else 0; always 0"),
            *(() if limits else ("  here: the spec declares no robot.torque_limits",)))),
    ]
    state = [
        Field("theta_hat", "real", m.p, f"{P}_N_THETA", ("current estimate theta_hat_k",)),
        Field("theta_hat_dot_prev", "real", m.p, f"{P}_N_THETA",
               ("d theta_hat/dt of the previous step",)),
        Field("period", "real", 0, "", ("T [s]",)),
        Field("steps", "uint64", 0, "", (
            "k, steps taken since init (refused steps do not count)",)),
        Field("phase_frac", "uint64", 0, "", (
            "the time of the next step: t = (phase_steps + phase_frac 2^-64) T, which is",
            "  k T modulo the trajectory period (see below)")),
        Field("period_frac", "uint64", 0, "", (
            "the trajectory period in control periods: P / T = period_steps +",
            "  period_frac 2^-64 (rounded down), set by init")),
        Field("phase_steps", "uint32", 0, "", ("whole control periods of t (above)",)),
        Field("period_steps", "uint32", 0, "", ("whole control periods of P / T (above)",)),
        Field("has_prev", "uint32", 0, "", (
            "1 if theta_hat_dot_prev holds the previous step's value",)),
        Field("ready", "uint32", 0, "", (
            f"{P}_STATE_READY after a successful init, else not usable",)),
    ]
    state += [Field("gains", "real", len(m.gain_names), f"{P}_N_GAINS",
                     ("copy of params.gains",))] if runtime else []
    return {k: _struct_context(f"{prefix}_{k}", v, real)
            for k, v in (("params", params), ("inputs", inputs), ("outputs", outputs),
                         ("state", state))}


def _vector_set_context(vs: Any, functions: Sequence[Func], prefix: str) -> dict[str, Any]:
    """One golden-vector set as the test runner prints it."""
    f = function_named(functions, vs.function)
    fname = vs.function
    ins = [{"name": n, "size": a.shape[1], "array": f"{prefix}_vec_{fname}_in_{n}"}
           for n, a in vs.inputs]
    outs = [{"name": n, "size": a.shape[1], "array": f"{prefix}_vec_{fname}_out_{n}",
             "scale": f"{prefix}_vec_{fname}_scale_{n}",
             "flag": n in ("r_active", "x_active")} for n, a in vs.outputs]
    args = [f"in_{a.name}[0]" if a.scalar else f"in_{a.name}" for a in f.inputs]
    args += [f"out_{a.name}" for a in f.outputs]
    return {"function": fname, "c_name": f.c_name, "count": vs.count,
            "exact_only": f"{prefix}_vec_{fname}_exact_only",
            "count_macro": f"{prefix.upper()}_VEC_{fname.upper()}_COUNT",
            "inputs": ins, "outputs": outs, "call_args": ", ".join(args)}


def firmware_context(model: Any, functions: Sequence[Func], prefix: str,
                     vector_sets: Sequence[Any]) -> dict[str, Any]:
    """Context of the firmware interface, the golden-vector tests and the example loop.

    Parameters
    ----------
    model : Model
        A model built by :func:`regfb_codegen.build`.
    functions : sequence of Func
        Its generated functions.
    prefix : str
        ``codegen.prefix``.
    vector_sets : sequence of VectorSet
        :func:`regfb_codegen.emit.vectors.golden_vectors` of the functions.

    Returns
    -------
    dict
        The ``fw`` entry of the C templates' context.

    Raises
    ------
    GenerationError
        When the trajectory period is not a finite double.
    """
    spec = model.spec
    cg = spec.codegen
    sim = spec.simulation
    runtime = getattr(cg, "gains", "constant") == "runtime"
    period = 1.0 / sim.rate_hz
    traj_period = spec.features[0].trajectory.period
    checks = dict(getattr(sim, "checks", ()) or ())
    P = prefix.upper()
    sets = [_vector_set_context(vs, functions, prefix) for vs in vector_sets]
    lo, hi = FIRMWARE_PERIOD_RANGE
    frac = Fraction(float(traj_period))  # the trajectory period as Mp 2^Ep, exactly
    mant, den = frac.numerator, frac.denominator
    exp2 = -(den.bit_length() - 1)
    if den != 2 ** -exp2 or mant >= 2 ** 53:
        raise GenerationError(f"trajectory period {traj_period!r} is not a finite double")
    limits = spec.robot.torque_limits

    measured = "controller_measured_tunable" if runtime else "controller_measured"

    def _c(value: float) -> str:
        return c_real(value, prefix)

    return {
        "status": [{"macro": f"{P}_{name}", "value": value, "doc": doc,
                    "lines": textwrap.wrap(f"{value:<3d} {P}_{name}: {doc}", 92,
                                           subsequent_indent="      ")}
                   for name, value, doc in FIRMWARE_STATUS],
        "period_min": _c(lo),
        "period_max": _c(hi),
        "period_min_doc": repr(lo),
        "period_max_doc": repr(hi),
        "traj_period": _c(traj_period),
        "traj_period_doc": repr(float(traj_period)),
        "traj_mant": f"UINT64_C({mant})",
        "traj_mant_bits": mant.bit_length(),
        "traj_exp2": exp2,
        "torque_limits": (", ".join(_c(v) for v in limits)
                          if limits is not None else None),
        "torque_limits_doc": (", ".join(repr(float(v)) for v in limits)
                              if limits is not None else None),
        "feature_entries": model.nx // model.m,
        "runtime": runtime,
        "structs": fw_structs(model, functions, prefix),
        "predicted_call": fw_call(functions, "controller_tunable" if runtime else "controller"),
        "measured_call": fw_call(functions, measured),
        "measured_c_name": function_named(functions, measured).c_name,
        "has_r_meas": has_r_meas(model),
        "x_units": c_comment(spec.x.units or "image units"),
        "feature_dim": model.nx // model.m,
        "integrator": getattr(cg, "integrator", "euler"),
        "integrator_doc": "theta_hat += T/2 (dtheta_k + dtheta_{k-1}), Euler at the first step"
        if getattr(cg, "integrator", "euler") == "trapezoidal" else "theta_hat += T dtheta_k",
        "rate_hz": c_double(sim.rate_hz),
        "period": _c(period),
        "gain_names": [c_comment(str(g)) for g in model.gain_names],  # in a comment
        "gains": ", ".join(_c(g) for g in model.gains),
        "theta_names": list(model.theta_names),
        "vector_sets": sets,
        "step_count": FIRMWARE_STEP_VECTORS,
        "tol_double": "1e-12",
        "tol_float": FLOAT_TOLERANCE,
        "tol_float_doc": FLOAT_TOLERANCE_DOC,
        "fenv_random": 100000,
        "t_max": c_double(2.0 * traj_period),
        "pi_true": ", ".join(_c(v) for v in model.pi_true),
        "theta_true": ", ".join(_c(v) for v in model.theta_true),
        "q0": ", ".join(_c(v) for v in sim.q0),
        "qd0": ", ".join(_c(v) for v in sim.qd0),
        "substeps": 4,
        "duration": c_double(sim.duration),
        "steps": int(round(sim.duration * sim.rate_hz)),
        "last_period_steps": int(round(traj_period * sim.rate_hz)),
        "tracking_tol": c_double(checks.get("tracking_error_max_last_period", 1e-3)),
    }

