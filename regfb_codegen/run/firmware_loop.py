"""Firmware in the loop: the generated Cortex-M4 program closes the loop with the plant.

The generated folder's ``make fil-cortex-m4`` builds ``cortex_m4/fil_main.c`` with the
controller's own sources and the flags of the ``cortex-m4`` target (double and float ELF
files). :class:`TargetController` runs one of them on QEMU's ``mps2-an386`` board, its UART0
connected to a Unix socket, and is a controller backend of
:func:`regfb_codegen.run.simulation.simulate`: the host's sampled loop (zero-order hold, RK4
plant or MuJoCo, the sensor model) sends one sample frame per control period and gets the
target's torque back. No second closed loop: :func:`simulate_on_target` is ``simulate`` with
this backend.

Protocol (version :data:`VERSION`, little-endian; the firmware's comment is the reference)::

    'R' 'F' | version u8 | type u8 | seq u32 | length u16 | payload | crc32 u32

``crc32`` is zlib's CRC-32 of every byte before it. Types: ``H`` hello (target, seq 0), ``S``
sample (host, seq k), ``T`` torque (target, seq k), ``Q`` quit (host), ``E`` error (target,
then it exits with status 10 + code). Every frame is checked on both sides (magic, version,
type, length, CRC, sequence number); a frame that fails, a step the firmware refuses, QEMU
exiting or no frame within ``timeout`` seconds raises :class:`FirmwareLoopError` with one
clear line, and QEMU is stopped.

Float bound. :attr:`TargetController.frames` keeps every control period as the target saw it
(the frame's reals as received, the reply); :mod:`regfb_codegen.run.float_bound` evaluates the
host's double controller on them and holds the float build to its documented bounds (README,
"Float bound").

Cost per step. QEMU runs with ``-icount shift=0``: the virtual clock advances 1 ns per
executed guest instruction, so the 25 MHz SysTick the firmware reads around each ``step``
call counts one tick per 40 instructions. The firmware also times a loop of a known
100,000 instructions at start-up (the hello frame): :attr:`TargetController.insns_per_tick`
is measured, not assumed. Counts are instructions executed on the emulated target, with a
resolution of one tick.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import GenerationError, ToolError

__all__ = [
    "VERSION",
    "FirmwareLoopError",
    "encode_frame",
    "decode_header",
    "build_firmware",
    "TargetController",
    "simulate_on_target",
    "PRECISIONS",
    "compare_with_host",
    "COMPARED",
    "source_listing",
    "Frame",
    "frame_time",
]

#: Protocol version (byte 2 of every frame).
VERSION = 1
#: Builds of the firmware.
PRECISIONS: tuple[str, ...] = ("double", "float")
#: Instructions of the firmware's calibration loop.
CAL_INSNS = 100_000
#: Error codes of the target's ``E`` frame.
TARGET_ERRORS = {1: "timeout", 2: "bad magic", 3: "unsupported version", 4: "unknown type",
                 5: "bad length", 6: "bad CRC", 7: "bad sequence number"}
_HEADER = struct.Struct("<2sBBIH")
_STATUS = {0: "ok", -1: "E_NULL", -2: "E_FLAG", -3: "E_INPUT (non-finite sample)",
           -4: "E_OUTPUT (non-finite result)", -5: "E_STATE"}


class FirmwareLoopError(ToolError):
    """The firmware-in-the-loop run stopped: a bad or missing frame, a refused step, QEMU."""


def encode_frame(kind: bytes, seq: int, payload: bytes, version: int = VERSION) -> bytes:
    """One frame: header, payload, CRC-32.

    Parameters
    ----------
    kind : bytes
        The type, one byte (``b"S"``, ``b"Q"``, ...).
    seq : int
        Sequence number.
    payload : bytes
        At most 65535 bytes.
    version : int, optional
        Protocol version (tests send others).

    Returns
    -------
    bytes
        The frame.
    """
    head = _HEADER.pack(b"RF", version, kind[0], seq & 0xFFFFFFFF, len(payload))
    body = head + payload
    return body + struct.pack("<I", zlib.crc32(body))


def decode_header(head: bytes) -> tuple[bytes, int, int]:
    """``(type, seq, length)`` of a 10-byte header, checked.

    Raises
    ------
    FirmwareLoopError
        Bad magic or version.
    """
    magic, version, kind, seq, length = _HEADER.unpack(head)
    if magic != b"RF":
        raise FirmwareLoopError(f"bad frame from the target: magic {magic!r}")
    if version != VERSION:
        raise FirmwareLoopError(f"bad frame from the target: protocol version {version}, "
                                f"expected {VERSION}")
    return bytes([kind]), seq, length


def _cache_root() -> Path:
    from regfb_codegen.run.backends import cache_dir

    return cache_dir()


def build_firmware(model: Any) -> dict[str, Path]:
    """The firmware-in-the-loop ELF files of ``model``, built with ``make fil-cortex-m4``.

    The generated folder's files (rendered in memory, as ``regfb generate`` writes them; the
    manifest is not needed) are written to a cache folder named by their hash and built there
    once.

    Returns
    -------
    dict
        ``{"double": path, "float": path}``.

    Raises
    ------
    ToolError
        ``make`` or the cross compiler is missing, or the build fails.
    """
    from regfb_codegen.emit.context import RenderContext
    from regfb_codegen.emit.registry import folder_files

    for tool in ("make", "arm-none-eabi-gcc"):
        if shutil.which(tool) is None:
            raise ToolError(f"{tool} not found: apt-get install -y make gcc-arm-none-eabi "
                            "libnewlib-arm-none-eabi (scripts/install-system-deps.sh)")
    built = _BUILT.get(id(model))
    if built is not None and built[0] is model and all(e.is_file() for e in built[1].values()):
        return built[1]
    ctx = RenderContext(model)
    files = folder_files(ctx)
    h = hashlib.sha256()
    listing = {}
    for name in sorted(files):
        digest = hashlib.sha256(files[name])
        listing[name] = {"sha256": digest.hexdigest(), "size": len(files[name])}
        h.update(name.encode() + b"\0" + digest.digest())
    LISTINGS[id(model)] = (model, listing)
    folder = _cache_root() / f"fil-{h.hexdigest()[:32]}"
    elf = {p: folder / "build" / "cm4-fil" / p / f"{ctx.prefix}_fil.elf" for p in PRECISIONS}
    if not all(e.is_file() for e in elf.values()):
        _make(folder, files)
    _BUILT[id(model)] = (model, elf)
    return elf


#: Models of this process whose firmware is built: id -> (model, ELF files).
_BUILT: dict[int, tuple[Any, dict[str, Path]]] = {}
#: The ``files`` listing (as in ``manifest.json``) of the folders built: id -> (model, listing).
LISTINGS: dict[int, tuple[Any, dict[str, dict[str, Any]]]] = {}


def source_listing(model: Any) -> dict[str, dict[str, Any]]:
    """The manifest's ``files`` listing of the folder whose firmware :func:`build_firmware`
    built for ``model`` (building it if needed)."""
    entry = LISTINGS.get(id(model))
    if entry is None or entry[0] is not model:
        _BUILT.pop(id(model), None)
        build_firmware(model)
        entry = LISTINGS[id(model)]
    return entry[1]


def _make(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a fresh folder, run ``make fil-cortex-m4`` there and rename it to
    ``folder`` (a concurrent build of the same files loses the race harmlessly)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".fil-build-", dir=folder.parent))
    try:
        for name, data in files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        proc = subprocess.run(["make", "-s", "-C", str(tmp), "fil-cortex-m4"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise ToolError(f"make fil-cortex-m4 failed in {tmp}:\n{proc.stderr[-2000:]}")
        if folder.exists():
            shutil.rmtree(folder, ignore_errors=True)  # an unfinished build of an older run
        try:
            os.rename(tmp, folder)
        except OSError:
            if not folder.is_dir():  # not a concurrent build that won the race
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@dataclass(frozen=True)
class Frame:
    """One control period as the target saw it: the sample frame's reals as received (rounded
    to the build's precision, as float64) and the target's reply."""

    k: int
    q: np.ndarray
    qd: np.ndarray
    x_meas: np.ndarray | None
    visible: np.ndarray | None
    r_meas: np.ndarray | None
    tau: np.ndarray
    theta_hat_dot: np.ndarray
    theta_hat_next: np.ndarray


class TargetController:
    """The firmware on QEMU as a controller backend (``controller``, ``controller_measured``).

    Parameters
    ----------
    model : Model
        The model (sizes, control period).
    precision : {"double", "float"}
        Which build runs.
    timeout : float, optional
        Seconds the host waits for a frame (the firmware waits 20 s).
    elf : path, optional
        The program; default :func:`build_firmware`'s.
    qemu_args : sequence of str, optional
        Extra QEMU arguments (tests).

    Attributes
    ----------
    ticks : list of int
        SysTick ticks of each step call.
    insns_per_tick : float
        Instructions per SysTick tick measured by the calibration loop.
    theta_hat : list of numpy.ndarray
        The target's theta_hat after each step.
    frames : list of Frame
        Every control period of :meth:`controller` and :meth:`controller_measured`: what the
        target received and returned (:func:`replay_on_host` evaluates the host's controller
        on them).
    """

    def __init__(self, model: Any, precision: str = "double", timeout: float = 20.0,
                 elf: str | os.PathLike[str] | None = None,
                 qemu_args: tuple[str, ...] = ()) -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got "
                             f"{precision!r}")
        if getattr(model.spec.codegen, "integrator", "euler") != "euler":
            raise GenerationError("firmware in the loop follows the host loop's Euler update of "
                                  "theta_hat: codegen.integrator must be euler")
        ctrl = model.functions["controller"]
        self.n, self.p = int(ctrl.size1_in(0)), int(ctrl.size1_in(3))
        self.kind = f"cortex-m4-{precision}"
        self.precision = precision
        self.timeout = float(timeout)
        self.period = 1.0 / float(model.spec.simulation.rate_hz)
        self._dtype = np.dtype("<f8" if precision == "double" else "<f4")
        self.elf = Path(elf) if elf is not None else build_firmware(model)[precision]
        self.ticks: list[int] = []
        self.theta_hat: list[np.ndarray] = []
        self.theta_hat_mismatch = 0.0
        self.frames: list[Frame] = []
        self._seq = 0
        self._dir = tempfile.mkdtemp(prefix="regfb-fil-")
        self._log = open(os.path.join(self._dir, "qemu.log"), "w+b")  # noqa: SIM115
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        path = os.path.join(self._dir, "uart0")
        self._sock.bind(path)
        self._sock.listen(1)
        qemu = shutil.which("qemu-system-arm")
        if qemu is None:
            raise ToolError("qemu-system-arm not found: apt-get install -y qemu-system-arm")
        cmd = [qemu, "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
               "-semihosting-config", "enable=on,target=native",
               "-icount", "shift=0,align=off,sleep=off",
               "-chardev", f"socket,id=fil,path={path}", "-serial", "chardev:fil",
               *qemu_args, "-kernel", str(self.elf)]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log,
                                      stderr=subprocess.STDOUT)
        self._conn: socket.socket | None = None
        try:
            self._sock.settimeout(self.timeout)
            try:
                self._conn, _ = self._sock.accept()
            except TimeoutError:
                self._fail(f"QEMU did not connect to the UART within {self.timeout:g} s")
            self._hello()
        except BaseException:
            self.close()
            raise

    # ---- frames ------------------------------------------------------------------------
    def _qemu_output(self) -> str:
        self._log.flush()
        self._log.seek(0)
        text = self._log.read().decode(errors="replace").strip()
        return f"; QEMU output: {text[-500:]}" if text else ""

    def _fail(self, message: str) -> None:
        self.close()
        raise FirmwareLoopError(message + self._qemu_output())

    def _read(self, count: int, what: str) -> bytes:
        assert self._conn is not None
        data = b""
        deadline = time.monotonic() + self.timeout
        while len(data) < count:
            left = deadline - time.monotonic()
            if left <= 0:
                self._fail(f"timeout: no {what} from the target within {self.timeout:g} s "
                           f"(frame {self._seq})")
            self._conn.settimeout(left)
            try:
                chunk = self._conn.recv(count - len(data))
            except TimeoutError:
                continue
            if not chunk:
                self._proc.wait(timeout=5)
                self._fail(f"the target closed the UART (QEMU exit status "
                           f"{self._proc.returncode}) while the host waited for {what} "
                           f"(frame {self._seq})")
            data += chunk
        return data

    def _receive(self, expect: bytes, seq: int, length: int) -> bytes:
        head = self._read(_HEADER.size, "frame")
        try:
            kind, got_seq, got_len = decode_header(head)
        except FirmwareLoopError as e:
            self._fail(str(e))
        if got_len > 65535 or (kind != b"E" and got_len != length):
            self._fail(f"bad frame from the target: type {kind!r} length {got_len}, expected "
                       f"{length}")
        rest = self._read(got_len + 4, "frame payload")
        payload, crc = rest[:-4], struct.unpack("<I", rest[-4:])[0]
        if zlib.crc32(head + payload) != crc:
            self._fail(f"bad CRC in frame {got_seq} from the target")
        if kind == b"E":
            code, want = payload[0], struct.unpack("<I", payload[1:5])[0]
            self._fail(f"the target refused frame {want}: "
                       f"{TARGET_ERRORS.get(code, code)} ({payload[5:].decode(errors='replace')})")
        if kind != expect:
            self._fail(f"bad frame from the target: type {kind!r}, expected {expect!r}")
        if got_seq != seq:
            self._fail(f"bad frame from the target: sequence number {got_seq}, expected {seq}")
        return payload

    def _hello(self) -> None:
        payload = self._receive(b"H", 0, 11)
        real, n, nx, nf, nr, p, cal = struct.unpack("<BBBBBHI", payload)
        if real != self._dtype.itemsize or n != self.n or p != self.p:
            self._fail(f"the firmware does not match the model: reals of {real} bytes, n = {n}, "
                       f"p = {p}; expected {self._dtype.itemsize}, {self.n}, {self.p}")
        self.n_x, self.n_features, self.n_r = nx, nf, nr
        self.cal_ticks = cal
        self.insns_per_tick = CAL_INSNS / cal if cal else float("nan")
        self.sample_length = self._dtype.itemsize * (2 * n + nx + nr) + 1 + nf

    def send_raw(self, data: bytes) -> None:
        """Send bytes as they are (tests of the firmware's checks)."""
        assert self._conn is not None
        self._conn.sendall(data)

    # ---- controller interface ------------------------------------------------------------
    def step_frame(self, q: Any, qd: Any, measured: int = 0, visible: Any = (),
                   x_meas: Any = None, r_meas: Any = None) -> tuple[int, int, np.ndarray,
                                                                   np.ndarray, np.ndarray]:
        """One sample frame as it is (no check of the time): ``(status, ticks, tau,
        d theta_hat/dt, theta_hat after the step)``; a refused step is returned, not raised.

        ``visible`` holds the flag bytes as given (0, 1, or another value that ``step`` must
        not read when ``measured`` is 0); ``x_meas`` and ``r_meas`` default to zeros.
        """
        if self._conn is None:
            raise FirmwareLoopError("the target is not running")
        k = self._seq
        d = self._dtype
        vis = np.atleast_1d(np.asarray(visible, dtype=float)).ravel()
        if vis.size == 0:
            vis = np.zeros(self.n_features)
        x = np.zeros(self.n_x) if x_meas is None else np.asarray(x_meas, dtype=float)
        parts = [np.asarray(q, dtype=float).astype(d).tobytes(),
                 np.asarray(qd, dtype=float).astype(d).tobytes(),
                 bytes([int(measured) & 0xFF]), bytes(int(v) & 0xFF for v in vis),
                 x.astype(d).tobytes()]
        if self.n_r:
            r = np.zeros(self.n_r) if r_meas is None else np.asarray(r_meas, dtype=float)
            parts.append(r.astype(d).tobytes())
        payload = b"".join(parts)
        if len(payload) != self.sample_length:
            raise ValueError(f"sample of {len(payload)} bytes, expected {self.sample_length}")
        self.send_raw(encode_frame(b"S", k, payload))
        reply = self._receive(b"T", k, 8 + d.itemsize * (self.n + 2 * self.p))
        status, ticks = struct.unpack("<iI", reply[:8])
        vals = np.frombuffer(reply[8:], dtype=d).astype(float)
        self._seq = k + 1
        return (status, ticks, vals[:self.n], vals[self.n:self.n + self.p],
                vals[self.n + self.p:])

    def _step(self, q: Any, qd: Any, t: float, theta_hat: Any, meas: tuple | None
              ) -> tuple[np.ndarray, np.ndarray]:
        k = self._seq
        if abs(float(t) - k * self.period) > 1e-9 * max(1.0, abs(float(t))):
            self._fail(f"the host loop's sample at t = {float(t):.9g} s is not frame {k}")
        if meas is None:
            x, vis, r = None, None, None
            status, ticks, tau, thd, th_next = self.step_frame(q, qd)
        else:
            x, vis, r = meas
            status, ticks, tau, thd, th_next = self.step_frame(q, qd, 1, vis, x, r)
        if status != 0:
            self._fail(f"the firmware's step refused frame {k} (t = {float(t):.6g} s): status "
                       f"{status} {_STATUS.get(status, '')}")
        host_next = np.asarray(theta_hat, dtype=float) + self.period * thd
        scale = max(1.0, float(np.max(np.abs(th_next))))
        self.theta_hat_mismatch = max(self.theta_hat_mismatch,
                                      float(np.max(np.abs(host_next - th_next))) / scale)
        self.ticks.append(ticks)
        self.frames.append(Frame(k, self._real(q), self._real(qd), None if x is None else
                                 self._real(x), None if vis is None else
                                 np.asarray(vis, dtype=float).ravel().copy(),
                                 None if r is None else self._real(r), tau, thd, th_next))
        self.theta_hat.append(th_next)
        return tau, thd

    def _real(self, v: Any) -> np.ndarray:
        """``v`` as the target received it (rounded to its reals), as float64."""
        return np.asarray(v, dtype=float).ravel().astype(self._dtype).astype(float)

    def controller(self, q: Any, qd: Any, t: float, theta_hat: Any
                   ) -> tuple[np.ndarray, np.ndarray]:
        """One control period on the target: ``(tau, d theta_hat/dt)``."""
        return self._step(q, qd, t, theta_hat, None)

    def controller_measured(self, q: Any, qd: Any, t: float, theta_hat: Any, x_meas: Any,
                            visible: Any, r_meas: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """One control period with the sensor's x (and r): ``(tau, d theta_hat/dt)``."""
        return self._step(q, qd, t, theta_hat, (x_meas, visible, r_meas))

    def instructions(self) -> np.ndarray:
        """Instructions of each step call (ticks times :attr:`insns_per_tick`)."""
        return np.asarray(self.ticks, dtype=float) * self.insns_per_tick

    def close(self) -> int | None:
        """Send quit, wait for QEMU (killed after ``timeout``), remove the socket folder.

        Returns
        -------
        int or None
            QEMU's exit status (0: the firmware ended on the quit frame).
        """
        if self._conn is not None:
            try:
                self._conn.sendall(encode_frame(b"Q", self._seq, b""))
            except OSError:
                pass
        try:
            self._proc.wait(timeout=min(self.timeout, 10.0))
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        for s in (self._conn, self._sock):
            if s is not None:
                s.close()
        self._conn = None
        shutil.rmtree(self._dir, ignore_errors=True)
        return self._proc.returncode

    def __enter__(self) -> TargetController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _stats(x: np.ndarray) -> dict[str, float]:
    if x.size == 0:
        return {}
    return {"mean": float(np.mean(x)), "worst": float(np.max(x))}


def simulate_on_target(model: Any, precision: str = "double", *, duration: float | None = None,
                       engine: str | None = None, q0: Any = None, substeps: int = 4,
                       timeout: float = 20.0, frames: list[Frame] | None = None) -> Any:
    """:func:`regfb_codegen.run.simulation.simulate` (sampled mode) with the firmware on QEMU.

    Returns
    -------
    SimulationResult
        ``simulate``'s result; its metrics add ``controller`` ("cortex-m4"), ``precision``,
        ``target_instructions_per_step`` (mean and worst over the run's step calls),
        ``target_insns_per_tick`` (the calibration) and ``theta_hat_host_vs_target`` (largest
        relative difference of the host's theta_hat update and the target's). A ``frames``
        list is extended with the run's :attr:`TargetController.frames`.
    """
    from regfb_codegen.run.simulation import simulate

    with TargetController(model, precision, timeout=timeout) as target:
        res = simulate(model, backend=target, mode="sampled", duration=duration,
                       engine=engine, q0=q0, substeps=substeps)
        insns = target.instructions()
        res.metrics.update(controller="cortex-m4", precision=precision,
                           target_instructions_per_step=_stats(insns),
                           target_insns_per_tick=target.insns_per_tick,
                           theta_hat_host_vs_target=target.theta_hat_mismatch)
        if frames is not None:
            frames.extend(target.frames)
    return res


def frame_time(k: int, period: float, precision: str) -> float:
    """The time ``step`` computes for its ``k``-th call in the first trajectory period,
    ``(real)k * T`` in the build's reals (exact in double; one float product in float)."""
    if precision == "float":
        return float(np.float32(k) * np.float32(period))
    return float(k) * float(period)


#: The series :func:`compare_with_host` compares.
COMPARED = ("q", "qd", "theta_hat", "tau")


def compare_with_host(target: Any, host: Any) -> dict[str, Any]:
    """How far a target run is from the host run of the same loop.

    Parameters
    ----------
    target, host : SimulationResult
        The firmware-in-the-loop run and the host run (``simulate(model, backend="c",
        mode="sampled")``) over the same duration.

    Returns
    -------
    dict
        ``relative``: per series of :data:`COMPARED`, ``max_k |a_k - b_k|_inf / max_k
        |b_k|_inf`` over the common samples, and ``worst`` (the largest);
        ``tracking_error_final`` of both runs and their difference.
    """
    k = min(target.t.size, host.t.size)
    rel: dict[str, float] = {}
    for name in COMPARED:
        a, b = getattr(target, name)[:k], getattr(host, name)[:k]
        scale = float(np.max(np.abs(b))) if b.size else 0.0
        rel[name] = float(np.max(np.abs(a - b))) / scale if scale > 0 else float(
            np.max(np.abs(a - b), initial=0.0))
    te_t = float(target.metrics.get("tracking_error_final", float("nan")))
    te_h = float(host.metrics.get("tracking_error_final", float("nan")))
    return {"relative": rel, "worst": max(rel.values()), "samples": int(k),
            "tracking_error_final_target": te_t, "tracking_error_final_host": te_h,
            "tracking_error_final_difference": abs(te_t - te_h)}
