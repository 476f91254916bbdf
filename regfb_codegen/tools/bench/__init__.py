"""``regfb bench``: the controller's cost, measured side by side in one run per spec.

:func:`bench` measures, for every spec given, in one process and one run:

``c_step_ns``
    The generated C controller (``<prefix>_controller`` of ``<prefix>.h``) called in a C loop: a
    harness written at bench time (:func:`harness_source`) is compiled with the generated
    sources (``gcc -std=c99 -O2``, the flags of the generated Makefile, no ``-march``), cycles
    through 256 recorded states (random q, q-dot, t, theta_hat) and times ``count`` calls with
    ``clock_gettime(CLOCK_MONOTONIC)``; ns per call, median of ``repeats`` repeats (the spread
    is in ``c_step_ns_samples``). The loop overhead (state index, one add) is included.
    ``c_step_ns_by_flags`` times the same harness built with other flags (no SLP
    vectorization, AVX2 encoding, the native ISA, FMA contraction), each with its callgrind
    count (not for ``-march=native``: valgrind does not decode AVX-512) and its difference from
    CasADi.
``c_python_binding_step_ns``
    The generated ctypes binding's fast path (``Library.fast("controller")``: preallocated
    buffers): write the inputs from Python lists, call, read the outputs as lists. The other
    binding paths are in ``c_python_binding_variants_ns``: ``fast_call`` (the same),
    ``library_call`` (``Library.controller(q, qd, t, theta_hat)``, lists in and out) and
    ``backend_numpy`` (``load_backend(model, "c").controller`` with NumPy arrays in and out).
``python_generated_step_ns``
    The generated pure-Python module, ``<prefix>.controller(q, qd, t, theta_hat)`` with lists.
``casadi_function_step_ns``, ``casadi_buffer_step_ns``
    ``model.functions["controller"]`` called from Python: the natural way,
    ``f(q, qd, t, theta_hat)`` with NumPy arrays (it returns ``DM``; no conversion counted),
    and its fastest path, ``Function.buffer()`` (inputs copied into bound NumPy arrays, the
    trigger called, the outputs copied).
``numpy_reference_step_ns``, ``numpy_reference_check``
    :mod:`regfb_codegen.checks.numpy_reference`, a hand-written NumPy implementation of the Sec. 5.1
    law that shares no code with the rest of regfb (shipped in the package, so an installed
    wheel has it), timed the same way and checked against the generated C at the recorded
    states plus states along a sampled run (``None`` with the reason, ``{"skipped": ...}``, for
    specs it does not cover or when it cannot be loaded; a reference that is missing makes
    ``passed`` false: ``regfb bench`` then exits 1).
``callgrind_instructions_per_step``
    ``valgrind --tool=callgrind`` on the harness run with two call counts; the difference of
    the total instruction counts divided by the difference of the counts (startup, state
    tables and process exit cancel). The two counts are multiples of the 256 states, so the
    result is the exact mean over those states.
``casadi_operation_count``
    ``model.functions["controller"].n_instructions()``.
``experiments``
    The same law with fewer CasADi operations (``casadi_cse``: CasADi's ``cse()`` on the
    controller), emitted by :mod:`regfb_codegen.emit.cemit` and timed and counted the same way.
``generate_and_compile_s``
    Wall time of spec file -> :func:`~regfb_codegen.load_spec` -> :func:`~regfb_codegen.build`
    -> :func:`~regfb_codegen.emit.codegen.render` (every generated file, as ``regfb generate``) ->
    ``gcc -std=c99 -O2 -c <prefix>_core.c`` (the parts in ``generate_and_compile_breakdown_s``).
    The render runs no tool and reads no cache on disk (the Cortex-M4 size and stack figures are
    measured by ``regfb measure-target``, not by ``regfb generate``), so every run is a cold
    generation.
``generated_code_bytes``
    ``core_c``: size of ``<prefix>_core.c``; ``core_object_text``: ``.text`` of its object
    (``size -A``); ``controller_text``: the symbol ``<prefix>_core_controller`` (``nm -S``).
``lint_wall_s``, ``lint_counts``
    Wall time of :func:`regfb_codegen.checks.lint.lint` on the model with its default options
    (what ``regfb lint`` runs) and the counts of its findings by severity; a measurement, not a
    check.
``sim_throughput``
    Simulated seconds per wall second of :func:`regfb_codegen.run.simulation.simulate` in sampled
    mode at 1 kHz, per backend (``wall_time_s`` of the run: the loop, not the diagnostics
    afterwards): ``symbolic``, ``python``, ``c`` (the whole loop in C, ``<prefix>_sim.c``) and
    ``c_python_loop`` (the C controller inside simulate's Python loop). ``sim_c_loop_check``
    compares the last two runs sample by sample.

With ``scaling`` (``regfb bench --scaling``) the specs of :func:`scaling_variants` (a 3-DOF
arm, a planar 8-link arm with 1, 2 and 4 feature points) not benchmarked already are measured
too, with
``scaling_only`` (generation, code size, C step and callgrind), for the scaling table
(:func:`scaling_rows`).

Ratios are computed from the numbers of the same run (``ratios``). ``--quick`` shortens
everything (fewer calls and repeats, 0.3 s simulated) for the tests. Nothing here is a
pass/fail on time; the only checks (exit 1 of ``regfb bench``) are correctness ones: the NumPy
reference, the harness and the binding agree with the generated code, and the sampled loop in C
with the Python loop.

The package: :mod:`~regfb_codegen.tools.bench.common` (compiler, flags, states, the Python timing
loop), :mod:`~regfb_codegen.tools.bench.machine`, :mod:`~regfb_codegen.tools.bench.harness` (the
C harness and callgrind), :mod:`~regfb_codegen.tools.bench.reference` (the NumPy reference;
:data:`REFERENCE_PATH` is read, and patched, there), :mod:`~regfb_codegen.tools.bench.measurements`
(one spec, :func:`bench_spec`), :mod:`~regfb_codegen.tools.bench.variants` (the scaling variants)
and :mod:`~regfb_codegen.tools.bench.report` (several specs, the tables, ``python -m
regfb_codegen.tools.bench``).
"""


from regfb_codegen.tools.bench.harness import harness_source
from regfb_codegen.tools.bench.machine import machine_info
from regfb_codegen.tools.bench.measurements import TARGETS, bench_spec
from regfb_codegen.tools.bench.reference import (
    NUMPY_REFERENCE_TOLERANCE,
    REFERENCE_MISSING,
    REFERENCE_PATH,
    load_reference,
)
from regfb_codegen.tools.bench.report import bench, scaling_markdown, scaling_rows, summary_lines
from regfb_codegen.tools.bench.variants import (
    PLANAR8_POINTS,
    formulation_comparison,
    scaling_variants,
)

__all__ = [
    "bench",
    "bench_spec",
    "machine_info",
    "harness_source",
    "scaling_rows",
    "scaling_markdown",
    "summary_lines",
    "formulation_comparison",
    "scaling_variants",
    "load_reference",
    "TARGETS",
    "NUMPY_REFERENCE_TOLERANCE",
    "REFERENCE_PATH",
    "REFERENCE_MISSING",
    "PLANAR8_POINTS",
]
