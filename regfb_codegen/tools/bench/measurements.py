"""One spec through ``regfb bench``: each measurement of :func:`bench_spec` a named step (the keys
are listed in :mod:`regfb_codegen.tools.bench`)."""

from __future__ import annotations

import math
import os
import re
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.core.limits import check_model_size
from regfb_codegen.emit.cemit import emit
from regfb_codegen.tools.bench.common import (
    C_FLAGS,
    FLAG_VARIANTS,
    SIM_RATE_HZ,
    STATES,
    cc_command,
    cpu_flags,
    load_py,
    max_rel,
    random_states,
    run_tool,
    signature,
    time_python,
)
from regfb_codegen.tools.bench.harness import callgrind_per_call, compile_and_time, harness_source
from regfb_codegen.tools.bench.reference import (
    NUMPY_REFERENCE_TOLERANCE,
    REFERENCE_MISSING,
    load_reference,
    trajectory_states,
)

__all__ = ["bench_spec", "TARGETS"]

#: The benchmark targets (BENCHMARKS.md) by spec name: (key, limit, "max" or "min", text).
TARGETS: dict[str, list[tuple[str, float, str, str]]] = {
    "paper_5_1_singularity": [
        ("c_step_ns", 200.0, "max", "C step <= 200 ns"),
        ("speedup_vs_casadi_function", 150.0, "min", ">= 150x faster than the CasADi Function call"),
        ("speedup_vs_numpy", 1000.0, "min", ">= 1000x faster than the NumPy reference"),
        ("binding_overhead_ns", 3000.0, "max", "Python binding adds <= 3 us per call"),
        ("generate_and_compile_s", 3.0, "max", "regeneration <= 3 s"),
        ("c_backend_30s_sampled_wall_s", 1.0, "max",
         "30 s sampled simulation at 1 kHz, C backend, <= 1 s"),
    ],
    "dh_6dof_cartesian": [
        ("generate_and_compile_s", 30.0, "max", "generate and compile <= 30 s"),
        ("c_step_ns", 2000.0, "max", "C step <= 2 us"),
        ("c_backend_30s_sampled_wall_s", 1.0, "max",
         "30 s sampled simulation at 1 kHz, C backend, <= 1 s"),
    ],
}
_DEFAULT_TARGETS = [("c_backend_30s_sampled_wall_s", 1.0, "max",
                     "30 s sampled simulation at 1 kHz, C backend, <= 1 s")]


def _fast_call(module: Any, lib_path: Path, in_sizes: Sequence[int]) -> Callable[..., Any]:
    """The ctypes fast path as a straight-line function ``step(q, qd, t, theta_hat)``."""
    lib = module.Library(str(lib_path))
    fc = lib.fast("controller")
    ns: dict[str, Any] = {"_fc": fc}
    params = [f"a{i}" for i in range(len(in_sizes))]
    body = []
    for i, k in enumerate(in_sizes):
        ns[f"_b{i}"] = fc.inputs[i]
        body.append(f"_b{i}.value = a{i}" if k == 1 else f"_b{i}[:] = a{i}")
    body.append("_fc()")
    for i in range(len(fc.outputs)):
        ns[f"_o{i}"] = fc.outputs[i]
    body.append("return " + ", ".join(f"_o{i}[:]" for i in range(len(fc.outputs))))
    src = f"def step({', '.join(params)}):\n" + "".join(f"    {b}\n" for b in body)
    exec(compile(src, "<regfb bench fast call>", "exec"), ns)
    return ns["step"]


def _casadi_buffer_call(f: Any) -> Callable[..., Any]:
    """``f`` through ``Function.buffer()`` as a straight-line function: inputs copied into bound
    NumPy arrays, the trigger called, the outputs copied."""
    ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    buf, trigger = f.buffer()
    for i, a in enumerate(ins):
        buf.set_arg(i, a.data)
    for i, a in enumerate(outs):
        buf.set_res(i, a.data)
    ns: dict[str, Any] = {"_trigger": trigger, "_keep": (f, buf)}
    params = [f"a{i}" for i in range(len(ins))]
    body = []
    for i, a in enumerate(ins):
        ns[f"_i{i}"] = a
        body.append(f"_i{i}[:] = a{i}")
    body.append("_trigger()")
    for i, a in enumerate(outs):
        ns[f"_o{i}"] = a
    body.append("return " + ", ".join(f"_o{i}.copy()" for i in range(len(outs))))
    src = f"def step({', '.join(params)}):\n" + "".join(f"    {b}\n" for b in body)
    exec(compile(src, "<regfb bench casadi buffer>", "exec"), ns)
    return ns["step"]


class _ControllerOnly:
    """The ``c`` backend's controller without its C loop: :func:`~regfb_codegen.run.simulation.simulate`
    then runs its Python loop around the C controller (the path before ``<prefix>_sim.c``)."""

    kind = "c"

    def __init__(self, backend: Any) -> None:
        self.controller = backend.controller
        measured = getattr(backend, "controller_measured", None)
        if measured is not None:  # a spec with simulation.sensors runs the measured law
            self.controller_measured = measured


def bench_spec(spec_path: str | os.PathLike[str], *, quick: bool = False,
               work_dir: str | os.PathLike[str] | None = None,
               log: Callable[[str], None] | None = None,
               scaling_only: bool = False) -> dict[str, Any]:
    """Benchmark one spec (the keys are listed in :mod:`regfb_codegen.tools.bench`).

    Parameters
    ----------
    spec_path : path
        The spec file.
    quick : bool
        Short runs (for tests): fewer calls and repeats, 0.3 s simulated.
    work_dir : path, optional
        Where to generate and compile (default: a temporary folder, removed afterwards).
    log : callable, optional
        Receives one line per stage (progress).
    scaling_only : bool
        Only what the scaling table needs: generation and compile time, code size, the C step
        (100,000 calls x 7) and its callgrind count (no flag variants, experiments, Python
        paths, NumPy reference or simulations).
    """
    say = log or (lambda _msg: None)
    spec_path = Path(spec_path)
    tmp = None
    if work_dir is None:
        tmp = tempfile.mkdtemp(prefix="regfb-bench-")
        work = Path(tmp)
    else:
        work = Path(work_dir)
        work.mkdir(parents=True, exist_ok=True)
    try:
        return _bench_spec(spec_path, quick, work, say, scaling_only)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


@dataclass
class _Bench:
    """One spec being benchmarked: the options, the generated folder and compiler, the model and
    its generated files, the recorded controller inputs (as NumPy arrays, Python values and
    arrays with scalars unwrapped) with CasADi's outputs at them, and the compiled harness."""

    spec_path: Path
    quick: bool
    scaling_only: bool
    gen: Path
    cc: list[str]
    spec: Any
    model: Any
    files: dict[str, bytes]
    states: list[list[np.ndarray]] = field(default_factory=list)
    py_states: list[tuple] = field(default_factory=list)
    np_states: list[tuple] = field(default_factory=list)
    ref_out: list[np.ndarray] = field(default_factory=list)
    count: int = 0
    repeats: int = 0
    backend_c: Any = None

    @property
    def prefix(self) -> str:
        """The generated code's prefix."""
        return str(self.spec.codegen.prefix)

    @property
    def f(self) -> Any:
        """The controller CasADi function."""
        return self.model.functions["controller"]

    @property
    def exe(self) -> Path:
        """The harness with the headline flags."""
        return self.gen / "bench_harness"

    @property
    def sources(self) -> list[str]:
        """The C sources of the headline harness."""
        return ["bench_harness.c", f"{self.prefix}.c", f"{self.prefix}_core.c"]

    def record_states(self) -> None:
        """The 256 random controller inputs in their three forms, CasADi's outputs at them and
        the harness call counts of the mode."""
        self.states = random_states(self.model, STATES, seed=5)
        self.py_states = [tuple(v.tolist() if v.size > 1 else float(v[0]) for v in st)
                          for st in self.states]
        self.np_states = [tuple(v if v.size > 1 else float(v[0]) for v in st)
                          for st in self.states]
        self.ref_out = [np.concatenate([np.asarray(w).ravel(order="F") for w in self.f(*st)])
                        for st in self.states]
        self.count, self.repeats = ((20_000, 5) if self.quick else
                                    ((100_000, 7) if self.scaling_only else (400_000, 15)))


def _bench_spec(spec_path: Path, quick: bool, work: Path, say: Callable[[str], None],
                scaling_only: bool = False) -> dict[str, Any]:
    """The measurements of one spec in order (see :func:`bench_spec`)."""
    cc = cc_command()
    res: dict[str, Any] = {"spec": str(spec_path), "scaling_only": scaling_only}
    say("generate and compile")
    b = _generate_and_compile(spec_path, quick, scaling_only, cc, work / "generated", res)
    _code_size(b, res)
    b.record_states()
    say("C harness")
    _c_harness(b, res)
    say("experiments")
    _experiments(b, res)
    say("callgrind")
    _callgrind(b, res)
    if scaling_only:
        return res
    say("Python paths")
    _python_paths(b, res)
    say("NumPy reference")
    _numpy_reference(b, res)
    say("simulation throughput")
    _sim_throughput(b, res)
    say("lint")
    _lint_wall_time(b, res)
    res["ratios"] = _ratios(res)
    res["targets"] = _targets(res)
    return res


def _generate_and_compile(spec_path: Path, quick: bool, scaling_only: bool, cc: list[str],
                          gen: Path, res: dict[str, Any]) -> _Bench:
    """spec -> build -> render -> compile of the core object, one wall time with its parts;
    the model's dimensions."""
    from regfb_codegen.emit import codegen
    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build

    t0 = time.perf_counter()
    spec = load_spec(spec_path)
    t1 = time.perf_counter()
    model = build(spec)
    check_model_size(model)  # the operation cap of regfb_codegen.core.limits, before any compile
    t2 = time.perf_counter()
    files = codegen.render(model)  # as regfb generate: no cross compile, no cache
    t3 = time.perf_counter()
    prefix = str(spec.codegen.prefix)
    for name, data in files.items():
        path = gen / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    t4 = time.perf_counter()
    run_tool([*cc, *C_FLAGS, "-c", f"{prefix}_core.c", "-o", f"{prefix}_core.o"], gen, "compile")
    t5 = time.perf_counter()
    res["generate_and_compile_s"] = t5 - t0
    res["generate_and_compile_breakdown_s"] = {
        "load_spec": t1 - t0, "build": t2 - t1, "render": t3 - t2, "write": t4 - t3,
        "compile_core_object": t5 - t4}
    res["name"] = model.name
    res["dimensions"] = {"n": model.n, "nx": model.nx, "nr": model.nr, "m": model.m,
                         "p": model.p}
    res["dynamics"] = ("Newton-Euler" if spec.robot.spatial else "Lagrangian")
    res["x_kind"] = spec.x.kind
    res["plant_operation_count"] = int(model.functions["plant"].n_instructions())
    return _Bench(spec_path=spec_path, quick=quick, scaling_only=scaling_only, gen=gen, cc=cc,
                  spec=spec, model=model, files=files)


def _code_size(b: _Bench, res: dict[str, Any]) -> None:
    """Bytes of the core source, of its object's ``.text`` and of the controller symbol; the
    CasADi operation count."""
    obj = b.gen / f"{b.prefix}_core.o"
    text_bytes = None
    out = run_tool(["size", "-A", str(obj)], b.gen, "size")
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0] == ".text":
            text_bytes = int(parts[1])
    ctrl_bytes = None
    out = run_tool(["nm", "-S", "--defined-only", str(obj)], b.gen, "nm")
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] == f"{b.prefix}_core_controller":
            ctrl_bytes = int(parts[1], 16)
    res["generated_code_bytes"] = {
        "core_c": len(b.files[f"{b.prefix}_core.c"]),
        "core_object_text": text_bytes,
        "controller_text": ctrl_bytes,
        "generated_files_total": sum(len(v) for v in b.files.values()),
    }
    res["casadi_operation_count"] = int(b.f.n_instructions())


def _c_harness(b: _Bench, res: dict[str, Any]) -> None:
    """The C step: the harness with the headline flags, checked against CasADi and timed, then
    with each of :data:`FLAG_VARIANTS` (not in ``scaling_only``)."""
    (b.gen / "bench_harness.c").write_text(harness_source(b.model, b.prefix, b.states))
    worst, samples = compile_and_time(b.cc, C_FLAGS, b.sources, b.exe, b.ref_out, b.count,
                                      b.repeats)
    res["c_harness_check"] = {"max_rel_diff_vs_casadi": worst, "states": len(b.ref_out),
                              "passed": worst <= 1e-12}
    res["c_step_ns"] = statistics.median(samples)
    res["c_step_ns_min"] = min(samples)
    res["c_step_ns_samples"] = samples
    res["c_step_calls_per_repeat"] = b.count
    variants = {}
    cpu = cpu_flags()
    for flags in () if b.scaling_only else FLAG_VARIANTS:
        if "-mavx2" in flags and not {"avx2", "fma"} <= cpu:
            continue
        alt = b.gen / ("bench_harness_" + re.sub(r"[^A-Za-z0-9]+", "_", " ".join(flags)).strip("_"))
        d, smp = compile_and_time(b.cc, flags, b.sources, alt, b.ref_out, b.count, b.repeats)
        variants[" ".join(flags)] = {"c_step_ns": statistics.median(smp),
                                     "max_rel_diff_vs_casadi": d, "exe": alt}
    res["c_step_ns_by_flags"] = variants


def _experiments(b: _Bench, res: dict[str, Any]) -> None:
    """The same law with fewer operations (CasADi's ``cse()``), emitted by cemit and timed by
    the same harness (not in ``scaling_only``)."""
    import casadi as ca

    f, gen = b.f, b.gen
    sx_in = f.sx_in()
    variants_fn = {
        "casadi_cse": (ca.Function("bench_x_controller", sx_in, ca.cse(f.call(sx_in)),
                                   f.name_in(), f.name_out()),
                       "casadi.cse() applied to the controller's outputs"),
    }
    experiments: dict[str, Any] = {}
    for key, (fun, what) in () if b.scaling_only else variants_fn.items():
        fun = ca.Function("bench_x_controller", fun.sx_in(), fun.call(fun.sx_in()),
                          f.name_in(), f.name_out())
        src, hdr = emit([fun], prefix="bench_x", header_name=f"bench_{key}_core.h")
        (gen / f"bench_{key}_core.c").write_text(src)
        (gen / f"bench_{key}_core.h").write_text(hdr)
        (gen / f"bench_harness_{key}.c").write_text(harness_source(
            b.model, "bench_x", b.states, function=fun, header=f"bench_{key}_core.h",
            symbol="bench_x_controller", scalars_by_value=False))
        d, smp = compile_and_time(b.cc, C_FLAGS, [f"bench_harness_{key}.c", f"bench_{key}_core.c"],
                                  gen / f"bench_harness_{key}", b.ref_out, b.count, b.repeats)
        experiments[key] = {"what": what + "; emitted by cemit, timed by the same harness",
                            "casadi_operation_count": int(fun.n_instructions()),
                            "c_step_ns": statistics.median(smp),
                            "max_rel_diff_vs_casadi": d}
    res["experiments"] = experiments


def _callgrind(b: _Bench, res: dict[str, Any]) -> None:
    """Instructions per step of every harness built (not ``-march=native``: valgrind does not
    decode AVX-512)."""
    gen = b.gen
    if shutil.which("valgrind"):
        n1, n2 = 4 * STATES, (8 if b.quick else 40) * STATES
        res["callgrind_instructions_per_step"] = callgrind_per_call(b.exe, n1, n2, gen)
        res["callgrind_calls"] = [n1, n2]
        for key, ex in res["experiments"].items():
            ex["callgrind_instructions_per_step"] = callgrind_per_call(
                gen / f"bench_harness_{key}", n1, n2, gen)
        for flags, v in res["c_step_ns_by_flags"].items():
            # valgrind 3.19 does not decode the AVX-512 of -march=native on this CPU
            v["callgrind_instructions_per_step"] = (
                None if "-march=native" in flags
                else callgrind_per_call(v["exe"], n1, n2, gen))
    else:  # pragma: no cover - valgrind is installed where the benchmarks run
        res["callgrind_instructions_per_step"] = None
        res["callgrind_calls"] = "valgrind not found"
    for v in res["c_step_ns_by_flags"].values():
        v.pop("exe")


def _python_paths(b: _Bench, res: dict[str, Any]) -> None:
    """The controller called from Python: the ctypes binding (fast path, ``Library`` call, the
    ``c`` backend with NumPy), the generated pure-Python module, the CasADi function (plain and
    through its buffer) and the empty loop; the binding checked against CasADi."""
    from regfb_codegen.run.backends import load_backend

    cc, gen, prefix, f = b.cc, b.gen, b.prefix, b.f
    py_states, np_states = b.py_states, b.np_states
    seconds, reps = (0.02, 3) if b.quick else (0.25, 7)
    lib = gen / f"lib{prefix}.so"
    run_tool([*cc, *C_FLAGS, "-fPIC", "-shared", "-o", lib.name, f"{prefix}.c",
              f"{prefix}_core.c", "-lm"], gen, "compile shared library")
    ct = load_py(gen / f"{prefix}_ctypes.py", f"regfb_bench_{prefix}_ctypes")
    ins, _outs = signature(f)
    fast = _fast_call(ct, lib, [k for _, k in ins])
    library = ct.Library(str(lib))
    b.backend_c = cb = load_backend(b.model, "c", generated_dir=gen)
    binding = {
        "fast_call": time_python(fast, py_states, seconds, reps)[0],
        "library_call": time_python(library.controller, py_states, seconds, reps)[0],
        "backend_numpy": time_python(cb.controller, np_states, seconds, reps)[0],
    }
    res["c_python_binding_step_ns"] = binding["fast_call"]
    res["c_python_binding_variants_ns"] = binding
    pure = load_py(gen / f"{prefix}.py", f"regfb_bench_{prefix}_pure")
    res["python_generated_step_ns"] = time_python(pure.controller, py_states, seconds, reps)[0]
    res["casadi_function_step_ns"] = time_python(f, np_states, seconds, reps)[0]
    res["casadi_buffer_step_ns"] = time_python(_casadi_buffer_call(f), np_states, seconds,
                                               reps)[0]
    res["python_loop_overhead_ns"] = time_python(lambda *a: None, py_states, seconds, reps)[0]
    got = fast(*py_states[0])
    res["c_python_binding_check_max_rel_diff"] = max_rel(
        [np.concatenate([np.array(v) for v in got])], [b.ref_out[0]])


def _numpy_reference(b: _Bench, res: dict[str, Any]) -> None:
    """The hand-written NumPy law checked against the controller at the recorded states plus
    states along a sampled run, and timed (skipped, with the reason, for specs it does not
    cover; a failure when it cannot be loaded)."""
    f = b.f
    seconds, reps = (0.02, 3) if b.quick else (0.25, 7)
    ref, why = load_reference(b.spec_path)
    if ref is None:
        res["numpy_reference_step_ns"] = None
        res["numpy_reference_check"] = {"skipped": why}
        if why and why.startswith(REFERENCE_MISSING):  # not a spec it does not cover: a failure
            res["numpy_reference_check"]["passed"] = False
        return
    check_states = list(b.states) + trajectory_states(b.model, 2.0 if b.quick else 20.0)
    worst = 0.0
    worst_state = None
    for st in check_states:
        args = [v if v.size > 1 else float(v[0]) for v in st]
        d = max_rel(ref.controller(*args), [np.asarray(v).ravel() for v in f(*args)])
        if d > worst:
            worst, worst_state = d, [np.asarray(v).tolist() for v in st]
    ok = worst <= NUMPY_REFERENCE_TOLERANCE
    res["numpy_reference_check"] = {
        "max_rel_diff": worst,
        "tolerance": NUMPY_REFERENCE_TOLERANCE,
        "states": len(check_states),
        "worst_state": worst_state,
        "passed": ok,
        "compared_with": "model.functions['controller'] (bit-identical to the generated C, "
                         "see c_harness_check)",
        "metric": "max over states and outputs of ||ref - gen||_inf / max(||gen||_inf, 1e-9)",
        "qdd_r": "complex step, exact to rounding (not a real finite difference)",
    }
    res["numpy_reference_step_ns"] = time_python(ref.controller, b.np_states, seconds, reps)[0]


def _sim_throughput(b: _Bench, res: dict[str, Any]) -> None:
    """Simulated seconds per wall second of sampled runs at 1 kHz per backend; the sampled loop
    in C compared with the Python loop around the same C controller."""
    from regfb_codegen.run.simulation import simulate

    dur = 0.3 if b.quick else 30.0
    thr: dict[str, float] = {}
    walls: dict[str, float] = {}
    runs: dict[str, Any] = {}
    backends: dict[str, Any] = {"symbolic": "symbolic", "python": "python", "c": b.backend_c,
                                "c_python_loop": _ControllerOnly(b.backend_c)}
    for kind, backend in backends.items():
        r = simulate(b.model, backend=backend, mode="sampled", duration=dur,
                     rate_hz=SIM_RATE_HZ, generated_dir=str(b.gen))
        walls[kind] = float(r.metrics["wall_time_s"])
        thr[kind] = float(r.metrics["duration"]) / walls[kind]
        runs[kind] = r
    res["sim_throughput"] = thr
    res["sim_wall_s"] = walls
    res["sim_duration_s"] = dur
    res["sim_rate_hz"] = SIM_RATE_HZ
    a, c = runs["c"], runs["c_python_loop"]
    res["sim_c_loop_check"] = {
        "samples": [int(a.t.size), int(c.t.size)],
        "max_rel_diff_vs_python_loop": max(
            float(np.max(np.abs(getattr(a, k) - getattr(c, k))) / max(
                float(np.max(np.abs(getattr(c, k)))), 1e-300))
            for k in ("q", "qd", "theta_hat", "tau", "theta_hat_dot"))
        if a.t.size == c.t.size else math.inf,
        "metric": "max over q, qd, theta_hat, tau, theta_hat_dot of max|C - Python| / max|Python| "
                  "(the same C controller; the Python loop's plant step has pi_true folded in by "
                  "CasADi, so the last bits differ)",
    }
    res["sim_c_loop_check"]["passed"] = res["sim_c_loop_check"]["max_rel_diff_vs_python_loop"] \
        <= 1e-9
    res["c_backend_30s_sampled_wall_s"] = walls["c"] if dur == 30.0 else None


def _lint_wall_time(b: _Bench, res: dict[str, Any]) -> None:
    """Wall time of :func:`regfb_codegen.checks.lint.lint` on the model with its default options
    (``regfb lint``), with the counts of its findings; a number, no threshold."""
    from regfb_codegen.checks.lint import lint

    t0 = time.perf_counter()
    rep = lint(b.model)
    res["lint_wall_s"] = time.perf_counter() - t0
    res["lint_counts"] = dict(rep.counts())


def _ratios(res: dict[str, Any]) -> dict[str, Any]:
    """Speed-ups and the binding's overhead, from the numbers of the same run."""
    c = res["c_step_ns"]
    thr = res["sim_throughput"]
    return {
        "speedup_vs_casadi_function": res["casadi_function_step_ns"] / c,
        "speedup_vs_casadi_buffer": res["casadi_buffer_step_ns"] / c,
        "speedup_vs_python_generated": res["python_generated_step_ns"] / c,
        "speedup_vs_numpy": (res["numpy_reference_step_ns"] / c
                             if res["numpy_reference_step_ns"] else None),
        "binding_overhead_ns": res["c_python_binding_step_ns"] - c,
        "binding_speedup_vs_casadi_function":
            res["casadi_function_step_ns"] / res["c_python_binding_step_ns"],
        "sim_c_loop_vs_python_loop": thr["c"] / thr["c_python_loop"],
    }


def _targets(res: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target of :data:`TARGETS` for the spec with its measured value and whether it is
    met (``None``: not measured)."""
    flat = {**res, **res["ratios"]}
    out = []
    for key, limit, kind, text in TARGETS.get(res["name"], _DEFAULT_TARGETS):
        val = flat.get(key)
        met = None if val is None else (val <= limit if kind == "max" else val >= limit)
        out.append({"target": text, "key": key, "limit": limit, "value": val, "met": met})
    return out
