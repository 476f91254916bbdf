"""Instructions per ``step`` on the emulated Cortex-M4, recorded in ``manifest.json``.

``regfb measure-target SPEC`` (:func:`measure_target`, :func:`record_in_manifest`) runs the
generated folder's firmware-in-the-loop program (:mod:`regfb_codegen.run.firmware_loop`: the
controller's own sources, the ``cortex-m4`` flags, QEMU ``mps2-an386`` under ``-icount
shift=0``, SysTick read around each ``step`` call, 40 instructions per tick, calibrated) in
both builds, double and float, twice:

* over the golden vectors: ``init`` and the 200 steps of the firmware step sequence of
  ``test/<prefix>_vectors.h`` (:func:`regfb_codegen.emit.vectors.step_sequence`; the sample
  frames carry exactly its inputs, ``make test-cortex-m4`` checks the same steps), the target's
  torque compared with the expected one;
* in closed loop: :func:`regfb_codegen.run.firmware_loop.simulate_on_target` for ``duration``
  seconds of the spec's own loop (plant, sensors, encoders), beside the host double loop in C
  over the same time; the closed loop's ``bound`` entry is the contract: the double build
  within :data:`DOUBLE_BOUND` of the host loop, the float build within the bounds of
  :func:`regfb_codegen.run.float_bound.closed_loop_check` (README, "Float bound");
  ``regfb measure-target`` exits 1 with the reason when one fails.

Each gives the mean and the worst count. The record (manifest key ``cortex_m4_instructions``)
also names the toolchain (cross compiler, QEMU) and ``sources_sha256``
(:func:`regfb_codegen.emit.provenance.target_sources_sha256`), the sources it measured:
``regfb generate --check`` fails when they are no longer those generated, and ``regfb
generate`` keeps a record whose sources are unchanged. The counts are not compared by
``--check`` (a toolchain measurement).

:func:`measure_sizes` gives the manifest's ``cortex_m4`` record: the code size and stack of the
controller's own objects cross-compiled for Cortex-M4, double and float
(:func:`regfb_codegen.emit.firmware_report.measure_controller`), with the ``sources_sha256`` of
the top-level C sources (:func:`regfb_codegen.emit.provenance.size_sources_sha256`) under the
same rules (kept by ``regfb generate`` while unchanged, never compared by ``--check``).

The share of a control period is an **estimate**: worst count x :data:`CPI` cycles per
instruction on a :data:`CLOCK_HZ` Cortex-M4F (README, "Firmware in the loop").
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import ToolError
from regfb_codegen.run.float_bound import TRAJECTORY_BOUND

__all__ = ["measure_target", "measure_sizes", "golden_counts", "record_in_manifest",
           "bound_note", "record_lines", "CPI",
           "CLOCK_HZ", "DURATION"]

#: Cycles per instruction of the share estimate (single-cycle ALU/FPU, 2-cycle loads, branch
#: refills and flash wait states behind an accelerator: an assumption, not a measurement).
CPI = 1.5
#: Clock of the Cortex-M4F of the share estimate [Hz].
CLOCK_HZ = 168e6
#: Default closed-loop window [s].
DURATION = 0.5
#: Bound of the float build against the host double loop (relative, the worst of q, qd,
#: theta_hat, tau before the first count flip or branch, and the tracking error): the closed-loop
#: part of :func:`regfb_codegen.run.float_bound.closed_loop_check`, which ``regfb
#: measure-target`` applies (with the controller's running-error bound per sample).
FLOAT_BOUND = TRAJECTORY_BOUND
#: Bound of the double build (relative, the worst of q, qd, theta_hat, tau over the window).
DOUBLE_BOUND = 1e-9


def _stats(x: np.ndarray) -> dict[str, Any]:
    return {"steps": int(x.size), "mean": round(float(np.mean(x)), 1),
            "worst": int(round(float(np.max(x))))}


def golden_counts(model: Any, precision: str, timeout: float = 20.0) -> dict[str, Any]:
    """Instructions of ``step`` over the golden step sequence, on the target.

    Returns
    -------
    dict
        ``steps``, ``mean``, ``worst`` (instructions), ``refused`` (steps whose status was not
        0) and ``tau_error`` (largest ``|tau - expected|`` over the steps divided by the largest
        ``|expected|``: 0 to rounding in double, the float build's rounding in float).
    """
    from regfb_codegen.emit.firmware_context import FIRMWARE_STEP_VECTORS
    from regfb_codegen.emit.vectors import step_sequence
    from regfb_codegen.run.firmware_loop import TargetController

    spec = model.spec
    st = step_sequence(model, FIRMWARE_STEP_VECTORS, spec.simulation.rate_hz,
                       getattr(spec.codegen, "integrator", "euler"))
    ticks, err, refused = [], 0.0, 0
    scale = max(float(np.max(np.abs(st["tau"]))), 1e-300)
    with TargetController(model, precision, timeout=timeout) as target:
        for k in range(st["q"].shape[0]):
            status, tk, tau, _, _ = target.step_frame(
                st["q"][k], st["qd"][k], int(st["measured"][k][0]), st["visible"][k],
                st["x_meas"][k], st["r_meas"][k] if "r_meas" in st else None)
            refused += status != 0
            ticks.append(tk)
            err = max(err, float(np.max(np.abs(tau - st["tau"][k]))) / scale)
        insns = np.asarray(ticks, dtype=float) * target.insns_per_tick
    return {**_stats(insns), "refused": refused, "tau_error": float(f"{err:.3g}")}


def _closed_loop(model: Any, precision: str, duration: float) -> dict[str, Any]:
    from regfb_codegen.run.firmware_loop import compare_with_host, simulate_on_target
    from regfb_codegen.run.float_bound import closed_loop_check
    from regfb_codegen.run.simulation import simulate

    frames: list[Any] = []
    res = simulate_on_target(model, precision, duration=duration, frames=frames)
    host = simulate(model, backend="c", mode="sampled", duration=duration)
    cmp = compare_with_host(res, host)
    check = _float_record(closed_loop_check(model, res, host, frames)) if (
        precision == "float") else {"ok": cmp["worst"] <= DOUBLE_BOUND, "problem": "" if (
            cmp["worst"] <= DOUBLE_BOUND) else f"double closed loop {cmp['worst']:.3g} relative "
        f"from the host double loop (bound {DOUBLE_BOUND:g})"}
    ticks = res.metrics["target_instructions_per_step"]
    steps = int(res.t.size)
    engine = str(res.metrics.get("engine") or model.spec.simulation.engine)
    return {"duration": duration, "steps": steps, "engine": engine,
            "mean": round(float(ticks["mean"]), 1),
            "worst": int(round(float(ticks["worst"]))),
            "target_vs_host": float(f"{cmp['worst']:.3g}"),
            "tracking_error_final_target": float(f"{cmp['tracking_error_final_target']:.7g}"),
            "tracking_error_final_host": float(f"{cmp['tracking_error_final_host']:.7g}"),
            "success": bool(res.metrics["success"]), "bound": check}


def _float_record(check: dict[str, Any]) -> dict[str, Any]:
    """:func:`~regfb_codegen.run.float_bound.closed_loop_check`'s result, rounded for the
    manifest."""
    c = check["controller"]

    def g(v: Any) -> Any:
        return float(f"{v:.3g}") if isinstance(v, float) else v

    return {"ok": check["ok"], "problem": check["problem"],
            "controller_error_over_bound": g(c["ratio"]),
            "controller_error_relative": g(c["error_relative"]),
            "branched_samples": c["branched_samples"], "branch_shift": g(c["branch_shift"]),
            **{k: g(check[k]) for k in ("count_flips", "first_count_flip", "first_event",
                                        "before_event", "first_above_1e-6", "whole_run",
                                        "tracking_error_relative")}}


def bound_note(b: dict[str, Any]) -> str:
    """The float build's bounds in one clause of the ``measure-target`` line (README, "Float
    bound"); empty for the double build's record."""
    if "controller_error_over_bound" not in b:
        return ""
    where = "the run" if b["first_event"] is None else f"sample {b['first_event']}"
    return (f" (controller error {b['controller_error_over_bound']:.2g} of its bound; "
            f"{b['before_event']:.2g} before {where}; {b['count_flips']} encoder count flips)")


def record_lines(name: str, rec: dict[str, Any]) -> tuple[list[str], list[str], bool]:
    """The lines ``regfb measure-target`` prints for one ``cortex_m4_instructions`` record.

    Parameters
    ----------
    name : str
        The spec's name.
    rec : dict
        The record of :func:`measure_target`.

    Returns
    -------
    tuple of (list of str, list of str, bool)
        The summary lines per build (standard output), the problems (standard error) and
        whether every build met its contract (no refused vector, the run finished, its bound
        held).
    """
    out: list[str] = []
    err: list[str] = []
    ok = True
    for prec in ("double", "float"):
        g, c = rec[prec]["golden_vectors"], rec[prec]["closed_loop"]
        out.append(f"{name} {prec}: golden vectors {g['mean']:,.0f} / {g['worst']:,} "
                   f"(tau error {g['tau_error']:.2g}); closed loop {c['duration']:g} s "
                   f"{c['mean']:,.0f} / {c['worst']:,} ({100 * c['share_of_period']:.1f} % of "
                   f"the period, estimate); vs host {c['target_vs_host']:.3g}"
                   + bound_note(c["bound"]))
        if g["refused"] or not c["success"] or not c["bound"]["ok"]:
            if c["bound"]["problem"]:
                err.append(f"{name} {prec}: bound not met: {c['bound']['problem']}")
            ok = False
    return out, err, ok


def _version(cmd: list[str]) -> str:
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.strip().splitlines()[0] if out.strip() else "unknown"


def measure_target(model: Any, duration: float = DURATION, log: Any = None) -> dict[str, Any]:
    """The ``cortex_m4_instructions`` record of ``model`` (see the module docstring).

    Parameters
    ----------
    model : Model
        A built model.
    duration : float, optional
        Closed-loop window [s].
    log : callable, optional
        Called with a progress line.

    Returns
    -------
    dict
        ``measured``, ``sources_sha256``, ``compiler``, ``qemu``, ``method``, ``estimate``
        (the CPI model) and per precision ``golden_vectors`` and ``closed_loop``, each with
        ``mean``, ``worst`` and ``share_of_period`` (the estimate of the worst).
    """
    from regfb_codegen.emit.provenance import target_sources_sha256
    from regfb_codegen.run.firmware_loop import source_listing

    for tool in ("qemu-system-arm", "arm-none-eabi-gcc"):
        if shutil.which(tool) is None:
            raise ToolError(f"{tool} not found (scripts/install-system-deps.sh)")
    listing = source_listing(model)
    period_cycles = CLOCK_HZ / float(model.spec.simulation.rate_hz)
    record: dict[str, Any] = {
        "measured": True,
        "sources_sha256": target_sources_sha256(listing),
        "compiler": _version(["arm-none-eabi-gcc", "-dumpfullversion"]),
        "qemu": _version(["qemu-system-arm", "--version"]),
        "method": "QEMU mps2-an386 -icount shift=0: SysTick (25 MHz) read around each step "
                  "call of cortex_m4/fil_main.c, 40 instructions per tick (calibrated); "
                  "instructions to +-40",
        "estimate": {"cycles_per_instruction": CPI, "clock_hz": CLOCK_HZ,
                     "period_cycles": period_cycles},
    }
    for precision in ("double", "float"):
        if log:
            log(f"{model.name}: {precision}: golden vectors")
        golden = golden_counts(model, precision)
        if log:
            log(f"{model.name}: {precision}: closed loop, {duration:g} s")
        loop = _closed_loop(model, precision, duration)
        for part in (golden, loop):
            part["share_of_period"] = round(part["worst"] * CPI / period_cycles, 4)
        record[precision] = {"golden_vectors": golden, "closed_loop": loop}
    return record


def measure_sizes(folder: str | os.PathLike[str], prefix: str) -> dict[str, Any]:
    """The ``cortex_m4`` record (code size and stack, double and float) of the generated
    ``folder``: :func:`regfb_codegen.emit.firmware_report.measure_controller` on the top-level
    C files its manifest lists, with their ``sources_sha256``.

    Raises
    ------
    ToolError
        No regfb manifest in ``folder``, a listed source missing, or the cross tools missing.
    """
    import hashlib

    from regfb_codegen.emit.firmware_report import measure_controller
    from regfb_codegen.emit.provenance import size_sources_sha256

    listing = _read_manifest(Path(folder) / "manifest.json").get("files")
    names = sorted(n for n in (listing if isinstance(listing, dict) else {})
                   if "/" not in n and n.endswith((".c", ".h")))
    try:
        files = {n: (Path(folder) / n).read_bytes() for n in names}
    except OSError as e:
        raise ToolError(f"{folder}: cannot read a generated source ({e})") from None
    record = measure_controller(files, prefix)
    record["sources_sha256"] = size_sources_sha256(
        {n: {"sha256": hashlib.sha256(data).hexdigest()} for n, data in files.items()})
    return record


def _read_manifest(path: Path) -> dict[str, Any]:
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ToolError(f"{path}: cannot read the manifest ({e})") from None
    if not isinstance(manifest, dict) or manifest.get("generator") != "regfb_codegen":
        raise ToolError(f"{path}: not a manifest written by regfb")
    return manifest


def record_in_manifest(folder: str | os.PathLike[str], record: dict[str, Any],
                       key: str = "cortex_m4_instructions") -> Path:
    """Write ``record`` as ``key`` (``cortex_m4_instructions``, or ``cortex_m4`` for
    :func:`measure_sizes`) into ``folder/manifest.json`` (atomic replace; every other entry
    unchanged).

    Raises
    ------
    ToolError
        No regfb manifest in ``folder``, or its sources are not the ones measured (the folder is
        stale: ``regfb generate`` first).
    """
    from regfb_codegen.emit.provenance import dump_manifest, record_valid

    path = Path(folder) / "manifest.json"
    manifest = _read_manifest(path)
    if not record_valid(key, record, manifest.get("files")):
        raise ToolError(f"{path}: the folder's sources are not the ones measured; run 'regfb "
                        "generate' on the spec first")
    manifest[key] = record
    fd, tmp = tempfile.mkstemp(prefix=".manifest-", dir=path.parent)
    with os.fdopen(fd, "wb") as fh:
        fh.write(dump_manifest(manifest))
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path
