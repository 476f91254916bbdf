"""The golden vectors and the C tests that read them.

``test/P_vectors.h`` holds the inputs and outputs of the symbolic model (CasADi, double precision,
written to round-trip) for every generated function (:func:`regfb_codegen.emit.vectors.golden_vectors`),
a firmware step sequence of :data:`~regfb_codegen.emit.firmware_context.FIRMWARE_STEP_VECTORS`
steps from ``simulation.q0`` (:func:`~regfb_codegen.emit.vectors.step_sequence`), the firmware's
time after many steps (:func:`~regfb_codegen.emit.vectors.long_run_times`) and the overflow
expectations (:func:`~regfb_codegen.emit.vectors.overflow_expected`); ``test/test_checks.h``,
``test/test_runner.c`` and ``test/test_fenv.c`` compare the generated C with them
(``make test``, ``make test-float``, ``make test-strict``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.firmware_context import FIRMWARE_STEP_VECTORS, FIRMWARE_TIME_STEPS
from regfb_codegen.emit.text import comment_c
from regfb_codegen.emit.vectors import (
    OVERFLOW_QD,
    c_array,
    c_int_array,
    long_run_times,
    overflow_expected,
    step_sequence,
)
from regfb_codegen.emit.writers.base import TemplateRow, Writer, regfb_only, template_writer
from regfb_codegen.errors import SpecError

__all__ = ["WRITER"]

_TESTS = template_writer("golden_tests", (
    TemplateRow("test_checks.h.j2", "test/test_checks.h", regfb_only),
    TemplateRow("test_runner.c.j2", "test/test_runner.c", regfb_only),
    TemplateRow("test_fenv.c.j2", "test/test_fenv.c", regfb_only),
))


def _step_vectors(ctx: RenderContext) -> dict[str, Any]:
    """The firmware step sequence from ``simulation.q0``, checked finite."""
    spec = ctx.model.spec
    st = step_sequence(ctx.model, FIRMWARE_STEP_VECTORS, spec.simulation.rate_hz,
                       getattr(spec.codegen, "integrator", "euler"))
    for key, values in st.items():  # a NaN would be written as `nan`: C that does not build
        a = np.asarray(values)
        if a.dtype.kind == "f" and a.size and not np.all(np.isfinite(a)):
            rows = ~np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=1)
            step = int(np.flatnonzero(rows)[0])
            raise SpecError(
                f"the controller is not finite along the {a.shape[0]} firmware test steps "
                f"from simulation.q0 ({key} at step {step}): the orders, gains or region "
                "sizes overflow double precision",
                file=getattr(spec, "file", None),
            )
    return st


def _vectors_header(ctx: RenderContext) -> bytes:
    """``test/<prefix>_vectors.h``: the golden vectors as C arrays (double, round-trip)."""
    P, pre = ctx.P, ctx.prefix
    parts = [comment_c(ctx.header), f"#ifndef {P}_VECTORS_H\n#define {P}_VECTORS_H\n",
             "/* Inputs and outputs of the symbolic model (CasADi, double precision). */\n"]
    for vs in ctx.vector_sets:
        fn = vs.function
        parts.append(f"#define {P}_VEC_{fn.upper()}_COUNT {vs.count}\n")
        for n, a in vs.inputs:
            parts.append(c_array(f"{pre}_vec_{fn}_in_{n}", a))
        flags = ", ".join(str(v) for v in vs.exact_only) or "0"
        parts.append(f"/* 1: state on a discontinuity of the law, compared in double only */\n"
                     f"static const unsigned char {pre}_vec_{fn}_exact_only[{max(vs.count, 1)}] = "
                     f"{{{flags}}};\n")
        for n, a in vs.outputs:
            parts.append(c_array(f"{pre}_vec_{fn}_out_{n}", a))
            finite = np.abs(a[np.isfinite(a)])
            scale = float(finite.max()) if finite.size else 1.0
            parts.append(f"static const double {pre}_vec_{fn}_scale_{n} = {scale!r};\n")
    st = _step_vectors(ctx)
    parts.append(f"#define {P}_VEC_STEP_COUNT {st['q'].shape[0]}\n")
    parts.append("/* step k: measured 0 = the model's prediction (x_meas, r_meas hold decoys, "
                 "visible the invalid 2), 1 = x_meas, visible (, r_meas) */\n")
    for key in ("measured", "visible", "saturated"):
        parts.append(c_int_array(f"{pre}_vec_step_{key}", st[key]))
    for key in ("q", "qd", "x_meas", *(["r_meas"] if "r_meas" in st else []), "tau",
                "theta_hat"):
        parts.append(c_array(f"{pre}_vec_step_{key}", st[key]))
    for key in ("tau", "theta_hat"):
        scale = float(np.abs(st[key]).max())
        parts.append(f"static const double {pre}_vec_step_{key}_scale = {scale!r};\n")
    lr = long_run_times(ctx.model, FIRMWARE_TIME_STEPS, ctx.model.spec.simulation.rate_hz)
    parts.append(f"/* Time of the firmware after k steps: k T modulo the trajectory period, exact "
                 f"(rational arithmetic), T of the double and of the float build; the symbolic "
                 f"controller's torque there at q, qd, theta(0) (regfb_codegen.emit.vectors."
                 f"long_run_times) */\n#define {P}_VEC_TIME_COUNT {lr['steps'].size}\n")
    parts.append(f"static const uint64_t {pre}_vec_time_steps[{lr['steps'].size}] = {{"
                 + ", ".join(f"UINT64_C({int(k)})" for k in lr["steps"]) + "};\n")
    for key in ("t_double", "t_float"):
        parts.append(c_array(f"{pre}_vec_time_{key}", lr[key].reshape(1, -1)))
    for key in ("tau_double", "tau_float", "q", "qd"):
        parts.append(c_array(f"{pre}_vec_time_{key}", np.atleast_2d(lr[key])))
    over = overflow_expected(ctx.model, lr["q"])
    parts.append(f"/* 1: at q above and qd = {OVERFLOW_QD['double']!r} (double) / "
                 f"{OVERFLOW_QD['float']!r} (float) in every joint the law's result is not "
                 f"finite (symbolic controller, regfb_codegen.emit.vectors.overflow_expected) */\n"
                 f"#define {P}_VEC_OVERFLOW_QD {P}_REAL_C({OVERFLOW_QD['double']!r}, "
                 f"{OVERFLOW_QD['float']!r}f)\n"
                 f"#define {P}_VEC_OVERFLOW_DOUBLE {int(over['double'])}\n"
                 f"#define {P}_VEC_OVERFLOW_FLOAT {int(over['float'])}\n")
    parts.append(f"#endif /* {P}_VECTORS_H */\n")
    return "\n".join(parts).encode("utf-8")



def _render(ctx: RenderContext) -> dict[str, bytes]:
    return {f"test/{ctx.prefix}_vectors.h": _vectors_header(ctx), **_TESTS.render(ctx)}


#: ``test/P_vectors.h`` and the test sources, for models built by :func:`regfb_codegen.build`.
WRITER = Writer("golden", regfb_only, _render)
