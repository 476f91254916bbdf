"""Firmware in the loop (:mod:`regfb_codegen.run.firmware_loop`): the generated
``cortex_m4/fil_main.c`` (``make fil-cortex-m4``) on QEMU's mps2-an386 closes the loop with the
host's plant; its frame checks, its refusals and the host's time-outs.

The reference of the closed-loop tests is the host's double loop in C (``simulate(backend="c",
mode="sampled")``, glibc's libm, x86-64): the target's double build (newlib's libm, soft-float
double on the Cortex-M4) must agree to 1e-9 relative; the float build must meet the bounds of
:func:`regfb_codegen.run.float_bound.closed_loop_check` (README, "Float bound"). Like tests/test_cortex_m4.py these need
the cross tools and QEMU (CI installs them) and fail without them.
"""

from __future__ import annotations

import dataclasses
import struct
import zlib

import numpy as np
import pytest

import regfb_codegen as rc
from regfb_codegen.load import load_spec
from regfb_codegen.run import firmware_loop as fil
from regfb_codegen.run.float_bound import TRAJECTORY_BOUND, closed_loop_check, replay_on_host
from regfb_codegen.run.simulation import simulate

SPEC = "specs/paper_5_1_singularity.yaml"
DURATION = 0.1


@pytest.fixture(scope="module")
def model():
    return rc.build(load_spec(SPEC))


def test_crc_is_the_standard_crc32():
    # the check value of CRC-32/ISO-HDLC (the catalogue of parametrised CRC algorithms)
    assert zlib.crc32(b"123456789") == 0xCBF43926
    frame = fil.encode_frame(b"S", 7, b"abc")
    assert frame[:2] == b"RF" and frame[2] == fil.VERSION and frame[3] == ord("S")
    assert struct.unpack("<IH", frame[4:10]) == (7, 3)
    assert struct.unpack("<I", frame[-4:])[0] == zlib.crc32(frame[:-4])
    with pytest.raises(fil.FirmwareLoopError, match="magic"):
        fil.decode_header(b"XF" + frame[2:10])
    with pytest.raises(fil.FirmwareLoopError, match="version"):
        fil.decode_header(frame[:2] + b"\x09" + frame[3:10])


@pytest.mark.parametrize("precision", ["double", "float"])
def test_target_loop_matches_the_host_loop(model, precision):
    frames: list = []
    res = fil.simulate_on_target(model, precision, duration=DURATION, frames=frames)
    host = simulate(model, backend="c", mode="sampled", duration=DURATION)
    cmp = fil.compare_with_host(res, host)
    assert res.metrics["success"] and cmp["samples"] == host.t.size == len(frames)
    # icount shift=0: 1 ns of virtual time per instruction; SysTick at 25 MHz: 40 per tick
    assert res.metrics["target_insns_per_tick"] == pytest.approx(1e9 / 25e6, rel=1e-3)
    cost = res.metrics["target_instructions_per_step"]
    assert 0 < cost["mean"] <= cost["worst"]
    if precision == "double":  # same Euler update of theta_hat on both sides, bit for bit
        assert cmp["worst"] <= 1e-9, cmp
        assert res.metrics["theta_hat_host_vs_target"] == 0.0
        return
    chk = closed_loop_check(model, res, host, frames)
    assert chk["ok"], chk["problem"]
    if chk["first_event"] is None:  # no encoders here; no region boundary within rounding
        assert chk["whole_run"] <= TRAJECTORY_BOUND
    replay = replay_on_host(model, frames, "float")
    # the instruction list run in NumPy (double) is the host's generated C in double
    plain = ~replay["branched"]
    scale = float(np.max(np.abs(replay["tau"])))
    assert np.max(np.abs(replay["reference"] - replay["tau"])[plain]) <= 1e-12 * scale
    # the check catches an injected error: one sample's torque 1e-3 relative off, or all
    k = len(frames) // 2
    one = [dataclasses.replace(f, tau=f.tau * (1 + 1e-3)) if f.k == k else f for f in frames]
    wrong = closed_loop_check(model, res, host, one)
    assert not wrong["ok"] and "running-error bound" in wrong["problem"]
    assert wrong["controller"]["sample"] == k
    every = [dataclasses.replace(f, tau=f.tau * (1 + 1e-3)) for f in frames]
    assert closed_loop_check(model, res, host, every)["controller"]["violations"] > len(frames)


def test_float_loop_with_encoders_leaves_the_bound_only_at_a_count_flip():
    """2^17-count encoders (MuJoCo plant): the float and the double loop agree to 1e-4 until
    the first sample where their encoder counts differ, by one count; from there one count
    (4.8e-5 rad) steps the filtered qd and tau, and the comparison of the whole run exceeds it."""
    m = rc.build(load_spec("specs/elbow_3dof_realistic.yaml"))
    frames: list = []
    res = fil.simulate_on_target(m, "float", duration=0.15, frames=frames)
    host = simulate(m, backend="c", mode="sampled", duration=0.15)
    chk = closed_loop_check(m, res, host, frames)
    assert chk["ok"], chk["problem"]
    assert chk["first_count_flip"] is not None and chk["first_event"] == chk["first_count_flip"]
    assert chk["before_event"] <= TRAJECTORY_BOUND < chk["whole_run"]
    k = chk["first_count_flip"]
    delta = 2 * np.pi / 131072
    counts = [np.round(r.diagnostics["q_meas"][k] / delta) for r in (res, host)]
    assert np.max(np.abs(counts[0] - counts[1])) == 1


@pytest.mark.parametrize("mangle, message", [
    (lambda f: f[:-1] + bytes([f[-1] ^ 0xFF]), "bad CRC"),
    (lambda f: f[:4] + struct.pack("<I", 5) + f[8:], "bad sequence number"),
    (lambda f: f[:2] + b"\x02" + f[3:], "unsupported version"),
])
def test_target_refuses_a_bad_frame(model, mangle, message):
    target = fil.TargetController(model, "double", timeout=20)
    try:
        good = fil.encode_frame(b"S", 0, bytes(target.sample_length))
        bad = mangle(good)
        if message != "bad CRC":  # keep the CRC right so the check under test is the one hit
            bad = bad[:-4] + struct.pack("<I", zlib.crc32(bad[:-4]))
        target.send_raw(bad)
        with pytest.raises(fil.FirmwareLoopError, match=message):
            target._receive(b"T", 0, 0)
    finally:
        status = target.close()
    assert status is not None and status >= 10  # the firmware exits with 10 + error code


def test_non_finite_sample_is_refused_by_step(model):
    with fil.TargetController(model, "double") as target:
        th = np.asarray(model.theta_hat0, dtype=float)
        tau, _ = target.controller([0.1, 0.2], [0.0, 0.0], 0.0, th)
        assert np.all(np.isfinite(tau))
        with pytest.raises(fil.FirmwareLoopError, match="E_INPUT"):
            target.controller([np.nan, 0.2], [0.0, 0.0], 0.001, th)


def test_host_times_out_on_a_silent_target(model):
    # -S: QEMU starts with the CPU stopped, so no hello frame ever comes
    with pytest.raises(fil.FirmwareLoopError, match="timeout"):
        fil.TargetController(model, "double", timeout=1.0, qemu_args=("-S",))


def test_target_times_out_on_a_silent_host(model, tmp_path):
    # the same program built with a 20 ms receive time-out (FIL_TIMEOUT_MS, SysTick time)
    import shutil
    import subprocess

    elf = fil.build_firmware(model)["double"]
    folder = elf.parents[3]
    work = tmp_path / "fw"
    shutil.copytree(folder, work, ignore=shutil.ignore_patterns("build"))
    subprocess.run(["make", "-s", "-C", str(work), "fil-cortex-m4",
                    "FIL_CPPFLAGS=-I. -Icortex_m4 -DFIL_TIMEOUT_MS=20"], check=True,
                   capture_output=True)
    target = fil.TargetController(model, "double", timeout=120,
                                  elf=work / elf.relative_to(folder))
    try:
        with pytest.raises(fil.FirmwareLoopError, match="timeout: no frame from the host"):
            target._receive(b"T", 0, 0)
    finally:
        status = target.close()
    assert status == 11  # 10 + the time-out code


@pytest.mark.parametrize("precision, bound", [("double", 1e-12), ("float", 1e-4)])
def test_golden_vector_counts_on_the_target(model, precision, bound):
    """The 200 golden steps sent as sample frames: the target's torque is the symbolic model's
    (the vectors of test/<prefix>_vectors.h, CasADi in double) to rounding, every step counted."""
    from regfb_codegen.run.target_cost import golden_counts

    g = golden_counts(model, precision)
    assert g["steps"] == 200 and g["refused"] == 0
    assert g["tau_error"] <= bound, g
    assert 0 < g["mean"] <= g["worst"]
    if precision == "float":  # on the FPU; the double build's arithmetic is libgcc's software
        assert g["mean"] * 5 < golden_counts(model, "double")["mean"]


@pytest.mark.slow
def test_full_sec_5_1_run_on_the_target(model):
    """Sec. 5.1 for the spec's whole duration (60 s, 60,001 control periods) with the double
    firmware: equal to the host double loop to 1e-9 relative, the paper's convergence checks
    of the spec met (``pytest -m slow tests/test_firmware_loop.py``; about an hour of wall time
    on a loaded 2-core machine)."""
    from regfb_codegen.run.results import failed_checks

    res = fil.simulate_on_target(model, "double")
    host = simulate(model, backend="c", mode="sampled")
    cmp = fil.compare_with_host(res, host)
    assert res.metrics["success"] and cmp["samples"] == host.t.size == 60_001
    assert cmp["worst"] <= 1e-9, cmp
    assert failed_checks(model.spec.simulation.checks, res.metrics) == []


def test_measure_target_refuses_a_stale_folder(tmp_path, capsys):
    """Counts are written only into a folder whose sources are the ones measured."""
    from regfb_codegen.cli import main

    (tmp_path / "g").mkdir()
    assert main(["measure-target", SPEC, "-o", str(tmp_path / "g")]) == 2
    assert "not up to date" in capsys.readouterr().err


def test_measure_target_exits_1_with_the_reason_when_a_float_bound_fails(tmp_path, capsys,
                                                                        monkeypatch):
    """The command's verdict and message come from the record's ``bound`` entries (the QEMU
    runs are replaced by a record whose float closed loop failed its check)."""
    from regfb_codegen.cli import main
    from regfb_codegen.run import target_cost

    out = tmp_path / "g"
    assert main(["generate", SPEC, "-o", str(out)]) == 0
    part = {"mean": 1.0, "worst": 1, "steps": 1, "refused": 0, "tau_error": 0.0,
            "share_of_period": 0.0}
    loop = {**part, "duration": 0.5, "target_vs_host": 0.0, "success": True}
    problem = "float torque beyond 2 x its running-error bound at 1 sample-joint entries"
    record = {p: {"golden_vectors": part, "closed_loop": {**loop, "bound": {
        "ok": p == "double", "problem": "" if p == "double" else problem,
        **({} if p == "double" else {"controller_error_over_bound": 5.0, "first_event": None,
                                     "before_event": 0.0, "count_flips": 0})}}}
              for p in ("double", "float")}
    monkeypatch.setattr(target_cost, "measure_target", lambda m, d, log=None: record)
    monkeypatch.setattr(target_cost, "record_in_manifest", lambda folder, rec, key=None: out)
    monkeypatch.setattr(target_cost, "measure_sizes",
                        lambda folder, prefix: {p: {"text": 1} for p in ("double", "float")})
    capsys.readouterr()
    assert main(["measure-target", SPEC, "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"float: bound not met: {problem}" in err
