"""Firmware metrics of a cross-compiled controller: section sizes and stack use.

For the Cortex-M4 build (``templates/cortex_m4/``: startup code and linker script for QEMU's
``mps2-an386`` board, run under semihosting):

* :func:`parse_size` -- ``.text``/``.data``/``.bss`` of an ELF file or object (``size -B``),
  plus every allocated section (``size -A``);
* :func:`parse_stack_usage` -- each function's own frame from GCC's ``-fstack-usage`` files
  (``*.su``);
* :func:`worst_stack` -- the deepest call chain from a root function, from GCC's
  ``-fcallgraph-info=su`` files (``*.ci``): frame sizes summed along the call graph.
  Callees without a frame (library code such as newlib's ``sin``, libgcc's ``__aeabi_dmul``,
  indirect calls) are listed as unresolved: for them the figure is a lower bound, and the
  stack high-water mark measured on the target (``[cm4] stack high-water: N of M bytes``,
  :func:`parse_stack_high_water`) is the figure that includes them;
* :func:`double_math_symbols` -- double-precision helpers and libm calls an object file
  needs (``nm -u``): a single-precision build must need none;
* :func:`qemu_command` / :func:`run_qemu` -- the emulator command line, with a time-out;
* :func:`measure_controller` -- sizes and worst stack of a generated controller, double and
  float: the ``cortex_m4`` record of ``manifest.json``, written by ``regfb measure-target``.

The tools are ``$CROSS``-prefixed (default ``arm-none-eabi-``) and ``$QEMU`` (default
``qemu-system-arm``); :func:`require_tools` fails with the Debian packages to install.

Command line: ``python -m regfb_codegen.emit.firmware_report ELF [--su DIR] [--root FUNC]`` prints
the sizes and stack figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

from regfb_codegen.errors import GenerationError, ToolError

__all__ = [
    "DEBIAN_PACKAGES",
    "FAULT_EXIT_CODE",
    "FirmwareToolError",
    "cross_tool",
    "double_math_symbols",
    "measure_controller",
    "parse_callgraph",
    "parse_size",
    "parse_stack_high_water",
    "parse_stack_usage",
    "qemu_command",
    "require_tools",
    "run_qemu",
    "summary",
    "unbounded_functions",
    "worst_stack",
]

DEBIAN_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
"""What provides the cross compiler, newlib (with librdimon) and the emulator."""

FAULT_EXIT_CODE = 99
"""QEMU's exit status when the startup code reports a fault (``CM4_FAULT_EXIT_CODE``)."""

QEMU_MACHINE_ARGS = (
    "-M", "mps2-an386", "-cpu", "cortex-m4",
    "-nographic", "-monitor", "none", "-serial", "none",
    "-semihosting-config", "enable=on,target=native",
)  # fmt: skip


class FirmwareToolError(ToolError):
    """A cross tool or the emulator is missing or failed (a :class:`~regfb_codegen.errors.ToolError`:
    ``regfb`` exits 2 and names the tool)."""


def _cross() -> str:
    return os.environ.get("CROSS", "arm-none-eabi-")


def cross_tool(name: str) -> str:
    """``$CROSS`` + *name* (``gcc``, ``size``, ``nm``...), e.g. ``arm-none-eabi-size``."""
    return _cross() + name


def _qemu() -> str:
    return os.environ.get("QEMU", "qemu-system-arm")


def require_tools(names: Sequence[str] = ("gcc", "size", "nm"), qemu: bool = True) -> None:
    """Raise :class:`FirmwareToolError` naming what is missing and the packages to install."""
    wanted = [cross_tool(n) for n in names] + ([_qemu()] if qemu else [])
    missing = [t for t in wanted if shutil.which(t) is None]
    if missing:
        raise FirmwareToolError(
            f"missing Cortex-M4 tools: {', '.join(missing)}; install them with "
            f"`apt-get install -y {' '.join(DEBIAN_PACKAGES)}` (set CROSS=/QEMU= for others)"
        )


def _run(cmd: Sequence[str]) -> str:
    try:
        proc = subprocess.run(list(cmd), capture_output=True, text=True, check=False)
    except FileNotFoundError as exc:
        raise FirmwareToolError(
            f"{cmd[0]} not found; install `{' '.join(DEBIAN_PACKAGES)}`"
        ) from exc
    if proc.returncode != 0:
        raise FirmwareToolError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr}")
    return proc.stdout


# --------------------------------------------------------------------------------------------
# sizes


def parse_size(path: str | os.PathLike[str]) -> dict[str, object]:
    """Section sizes of an ELF file or object file.

    Returns
    -------
    dict
        ``text``, ``data``, ``bss``, ``total`` (bytes, Berkeley format of ``size -B``:
        ``text`` counts code, read-only data, the vector table and the init arrays; ``data``
        initialised RAM, which also takes its size again in flash; ``bss`` zeroed RAM) and
        ``sections``: ``{name: bytes}`` of every section with an address (``size -A``; debug
        and attribute sections, at address 0 and not loaded, are left out unless allocated).
    """
    path = os.fspath(path)
    out = _run([cross_tool("size"), "-B", path]).splitlines()
    if len(out) < 2:
        raise FirmwareToolError(f"unexpected output of size -B {path}: {out!r}")
    fields = out[1].split()
    text, data, bss, total = (int(v) for v in fields[:4])
    sections: dict[str, int] = {}
    for line in _run([cross_tool("size"), "-A", path]).splitlines():
        parts = line.split()
        if len(parts) != 3 or not parts[0].startswith("."):
            continue
        name, size = parts[0], int(parts[1])
        if not name.startswith((".debug", ".comment", ".ARM.attributes", ".note")):
            sections[name] = size
    return {"text": text, "data": data, "bss": bss, "total": total, "sections": sections}


# --------------------------------------------------------------------------------------------
# stack

_SU_LOC = re.compile(r"^(?P<file>.*):(?P<line>\d+):(?P<col>\d+):(?P<func>.+)$")


def _su_lines(su_files: Iterable[str | os.PathLike[str]]) -> Iterable[tuple[str, int, str]]:
    for su in su_files:
        for raw in Path(su).read_text(encoding="utf-8").splitlines():
            if not raw.strip():
                continue
            parts = raw.split("\t")
            if len(parts) < 3:
                raise ValueError(f"{su}: not a -fstack-usage line: {raw!r}")
            m = _SU_LOC.match(parts[0])
            func = m.group("func") if m else parts[0]
            yield func, int(parts[1]), parts[2].strip()


def parse_stack_usage(su_files: Iterable[str | os.PathLike[str]]) -> dict[str, int]:
    """Each function's own stack frame, in bytes, from GCC ``-fstack-usage`` files.

    A ``.su`` line is ``file:line:col:function<TAB>bytes<TAB>qualifier`` with qualifier
    ``static`` (exact), ``dynamic,bounded`` (at most that) or ``dynamic`` (a VLA or alloca:
    the figure is not a bound; :func:`unbounded_functions` lists those). A name found in
    several files (``static`` functions) keeps its largest frame. Callees are not included:
    see :func:`worst_stack`.
    """
    frames: dict[str, int] = {}
    for func, size, _qual in _su_lines(su_files):
        frames[func] = max(size, frames.get(func, 0))
    return frames


def unbounded_functions(su_files: Iterable[str | os.PathLike[str]]) -> list[str]:
    """Functions whose frame size is ``dynamic`` (no bound known at compile time)."""
    return sorted({f for f, _s, q in _su_lines(su_files) if q == "dynamic"})


_CI_NODE = re.compile(r'node:\s*\{\s*title:\s*"(?P<title>[^"]*)"\s*label:\s*"(?P<label>[^"]*)"')
_CI_EDGE = re.compile(
    r'edge:\s*\{\s*sourcename:\s*"(?P<src>[^"]*)"\s*targetname:\s*"(?P<dst>[^"]*)"'
)
_CI_BYTES = re.compile(r"\\n(\d+) bytes \(([^)]*)\)")


def parse_callgraph(
    ci_files: Iterable[str | os.PathLike[str]],
) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Frames and call edges from GCC ``-fcallgraph-info=su`` files (``*.ci``, VCG).

    Returns ``(frames, calls)``: ``frames[f]`` is the frame of each function compiled with the
    option (largest if several), ``calls[f]`` the set of functions *f* calls (library
    functions and ``__indirect_call`` appear as callees without a frame).
    """
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    for ci in ci_files:
        text = Path(ci).read_text(encoding="utf-8")
        for m in _CI_NODE.finditer(text):
            b = _CI_BYTES.search(m.group("label"))
            if b:
                title = m.group("title")
                frames[title] = max(int(b.group(1)), frames.get(title, 0))
        for m in _CI_EDGE.finditer(text):
            calls.setdefault(m.group("src"), set()).add(m.group("dst"))
    return frames, calls


def worst_stack(root: str, ci_files: Iterable[str | os.PathLike[str]]) -> dict[str, object]:
    """Deepest stack use of *root* and everything it calls, from ``*.ci`` files.

    Returns
    -------
    dict
        ``bytes`` (frames summed along the deepest chain), ``path`` (that chain, root first),
        ``unresolved`` (callees reachable from *root* with no frame information: library
        code, indirect calls; the figure excludes them, so it is a lower bound when the
        list is not empty) and ``recursive`` (a cycle was found: the figure covers one
        pass round it and is no bound).
    """
    frames, calls = parse_callgraph(ci_files)
    if root not in frames:
        raise KeyError(f"{root!r} has no frame in the call-graph files")
    unresolved: set[str] = set()
    memo: dict[str, tuple[int, list[str]]] = {}
    recursive = False

    def visit(f: str, stack: tuple[str, ...]) -> tuple[int, list[str]]:
        nonlocal recursive
        if f in memo:
            return memo[f]
        if f not in frames:
            unresolved.add(f)
            return 0, []
        best, best_path = 0, []
        for g in sorted(calls.get(f, ())):
            if g in stack:
                recursive = True
                continue
            n, p = visit(g, stack + (g,))
            if n > best:
                best, best_path = n, p
        memo[f] = (frames[f] + best, [f, *best_path])
        return memo[f]

    total, path = visit(root, (root,))
    return {
        "bytes": total,
        "path": path,
        "unresolved": sorted(unresolved),
        "recursive": recursive,
    }


_HIGH_WATER = re.compile(r"\[cm4\] stack high-water: (\d+) of (\d+) bytes")


def parse_stack_high_water(output: str) -> tuple[int, int] | None:
    """``(used, size)`` from the startup code's ``[cm4] stack high-water`` line, if any."""
    m = _HIGH_WATER.search(output)
    return (int(m.group(1)), int(m.group(2))) if m else None


# --------------------------------------------------------------------------------------------
# double precision left in a float build

_DOUBLE_LIBM = {
    "acos", "asin", "atan", "atan2", "cbrt", "ceil", "cos", "cosh", "exp", "exp2", "expm1",
    "fabs", "floor", "fma", "fmax", "fmin", "fmod", "hypot", "log", "log10", "log1p", "log2",
    "pow", "round", "sin", "sinh", "sqrt", "tan", "tanh", "trunc", "copysign", "ldexp",
    "frexp", "nan", "remainder",
}  # fmt: skip
_DOUBLE_HELPER = re.compile(r"^__aeabi_(d\w+|[fil]2d|ul2d|l2d|ui2d)$")


def double_math_symbols(objects: Iterable[str | os.PathLike[str]]) -> list[str]:
    """Double-precision symbols the objects need: libm's double functions (``sin``, not
    ``sinf``) and libgcc's soft-double helpers (``__aeabi_dadd``, ``__aeabi_f2d``...).

    On a Cortex-M4F (single-precision FPU) every double operation is such a call; a float
    build of the controller should need none.
    """
    found: set[str] = set()
    for obj in objects:
        for line in _run([cross_tool("nm"), "-u", os.fspath(obj)]).splitlines():
            sym = line.split()[-1] if line.split() else ""
            if sym in _DOUBLE_LIBM or _DOUBLE_HELPER.match(sym):
                found.add(sym)
    return sorted(found)


# --------------------------------------------------------------------------------------------
# emulator


def qemu_command(elf: str | os.PathLike[str]) -> list[str]:
    """The command that runs *elf* bare-metal on QEMU's mps2-an386 with semihosting."""
    return [_qemu(), *QEMU_MACHINE_ARGS, "-kernel", os.fspath(elf)]


def run_qemu(
    elf: str | os.PathLike[str], timeout: float = 120.0
) -> subprocess.CompletedProcess[str]:
    """Run *elf* in QEMU; its exit status is the program's (``FAULT_EXIT_CODE`` on a fault).

    Raises :class:`FirmwareToolError` when the program has not exited after *timeout*
    seconds (QEMU is killed).
    """
    cmd = qemu_command(elf)
    try:
        return subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
        )
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        raise FirmwareToolError(f"{' '.join(cmd)} did not exit within {timeout} s:\n{out}") from exc
    except FileNotFoundError as exc:
        raise FirmwareToolError(
            f"{cmd[0]} not found; install `{' '.join(DEBIAN_PACKAGES)}`"
        ) from exc


# --------------------------------------------------------------------------------------------
# command line


def summary(
    elf: str | os.PathLike[str],
    su_dir: str | os.PathLike[str] | None = None,
    roots: Sequence[str] = (),
) -> dict[str, object]:
    """Sizes of *elf* and, with *su_dir*, the largest frames and each root's worst stack."""
    report: dict[str, object] = {"elf": os.fspath(elf), "size": parse_size(elf)}
    if su_dir is not None:
        su_files = sorted(Path(su_dir).rglob("*.su"))
        ci_files = sorted(Path(su_dir).rglob("*.ci"))
        frames = parse_stack_usage(su_files)
        report["largest_frames"] = dict(sorted(frames.items(), key=lambda kv: -kv[1])[:10])
        report["unbounded"] = unbounded_functions(su_files)
        if ci_files:
            report["worst_stack"] = {r: worst_stack(r, ci_files) for r in roots}
    return report


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regfb_codegen.emit.firmware_report")
    parser.add_argument("elf")
    parser.add_argument("--su", help="folder searched for *.su / *.ci files")
    parser.add_argument("--root", action="append", default=[], help="call-graph root(s)")
    args = parser.parse_args(argv)
    try:
        print(json.dumps(summary(args.elf, args.su, args.root), indent=2, default=sorted))
    except (FirmwareToolError, KeyError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


# --------------------------------------------------------------------------------------------
# measurement of a generated controller (manifest.json, README)

#: Flags of the Cortex-M4 size/stack measurement (those of ``make test-cortex-m4``).
CM4_MEASURE_FLAGS = (
    "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-std=c99", "-O2",
    "-ffunction-sections", "-fdata-sections", "-fstack-usage", "-fcallgraph-info=su",
)


_PRECISIONS = ("double", "float")


def _precision_flags(prefix: str, precision: str) -> list[str]:
    return [] if precision == "double" else [f"-D{prefix.upper()}_SINGLE_PRECISION"]


def measure_controller(files: dict[str, bytes], prefix: str) -> dict[str, object]:
    """``.text/.data/.bss`` of the controller's own objects (``<prefix>.c``, ``_core.c``,
    ``_fw.c``) cross-compiled for Cortex-M4, double and float, and the worst stack use of
    ``<prefix>_step`` and ``<prefix>_controller`` (frames along the deepest call chain, from
    ``-fcallgraph-info``; library callees such as ``sinf`` are not included).

    ``regfb measure-target`` runs it (:func:`regfb_codegen.run.target_cost.measure_sizes`), not
    ``regfb generate``: the figures are a function of the C sources, the flags and the cross
    compiler, recorded in ``manifest.json`` as ``cortex_m4`` with the digest of the sources
    (:mod:`regfb_codegen.emit.provenance`).

    Parameters
    ----------
    files : dict of str to bytes
        The folder's files; the top-level ``.c`` and ``.h`` files are used.
    prefix : str
        ``codegen.prefix``.

    Returns
    -------
    dict
        ``measured`` (True), ``flags``, ``compiler`` and per precision (``double``, ``float``)
        ``text``, ``data``, ``bss`` (bytes, summed over the three objects) and ``stack``.

    Raises
    ------
    FirmwareToolError
        The cross compiler or ``size`` is missing, or does not compile for Cortex-M4.
    GenerationError
        The sources do not cross-compile.
    """
    require_tools(("gcc", "size"), qemu=False)
    return _measure_controller(files, prefix, cross_tool("gcc"))


def _probe_compiler(gcc: str, folder: str) -> None:
    """Raise :class:`FirmwareToolError` unless *gcc* compiles an empty file with
    :data:`CM4_MEASURE_FLAGS` (``CROSS`` naming a host compiler, a broken install)."""
    src = os.path.join(folder, "regfb_probe.c")
    with open(src, "w", encoding="ascii") as fh:
        fh.write("int regfb_probe(void) { return 0; }\n")
    try:
        _run([gcc, *CM4_MEASURE_FLAGS, "-c", src, "-o", os.path.join(folder, "regfb_probe.o")])
    except FirmwareToolError as exc:
        found = re.search(r"[^\s:]*:? ?(?:fatal )?error: [^\n]*", str(exc))
        first = found.group(0).strip() if found else ""
        raise FirmwareToolError(
            f"{gcc} (CROSS={_cross()!r}) is not a working Cortex-M4 cross compiler"
            + (f" ({first})" if first else "")
            + f"; install `{' '.join(DEBIAN_PACKAGES)}` or set CROSS to its prefix"
        ) from exc
    finally:
        for name in ("regfb_probe.c", "regfb_probe.o", "regfb_probe.su", "regfb_probe.ci"):
            try:
                os.remove(os.path.join(folder, name))
            except OSError:
                pass


def _measure_controller(files: dict[str, bytes], prefix: str, gcc: str) -> dict[str, object]:
    import tempfile
    from concurrent.futures import ThreadPoolExecutor

    sources = [f"{prefix}.c", f"{prefix}_core.c", f"{prefix}_fw.c"]
    out: dict[str, object] = {"measured": True, "flags": " ".join(CM4_MEASURE_FLAGS),
                              "compiler": _run([gcc, "-dumpfullversion"]).strip()}
    precisions: tuple[tuple[str, list[str]], ...] = tuple(
        (p, _precision_flags(prefix, p)) for p in _PRECISIONS)
    with tempfile.TemporaryDirectory(prefix="regfb-cm4-") as tmp:
        for name, data in files.items():
            if "/" not in name and name.endswith((".c", ".h")):
                with open(os.path.join(tmp, name), "wb") as fh:
                    fh.write(data)
        jobs = []
        objects: dict[str, list[str]] = {}
        for precision, extra in precisions:
            sub = os.path.join(tmp, precision)
            os.makedirs(sub)
            objects[precision] = []
            for src in sources:
                obj = os.path.join(sub, src[:-2] + ".o")
                jobs.append([gcc, *CM4_MEASURE_FLAGS, *extra, "-I", tmp,
                             "-c", os.path.join(tmp, src), "-o", obj])
                objects[precision].append(obj)
        _probe_compiler(gcc, tmp)
        try:
            with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as ex:
                list(ex.map(_run, jobs))
        except FirmwareToolError as exc:  # the compiler works (probed): the sources are at fault
            raise GenerationError(f"the generated C does not cross-compile for Cortex-M4: {exc}") \
                from exc
        for precision, _ in precisions:
            objs = objects[precision]
            sizes = [parse_size(o) for o in objs]
            ci = [o[:-2] + ".ci" for o in objs]
            stack = {}
            for root in (f"{prefix}_step", f"{prefix}_controller"):
                ws = worst_stack(root, ci)
                stack[root] = {"bytes": ws["bytes"], "path": ws["path"],
                               "library_callees_not_counted": ws["unresolved"]}
            out[precision] = {
                "text": sum(int(s["text"]) for s in sizes),  # type: ignore[call-overload]
                "data": sum(int(s["data"]) for s in sizes),  # type: ignore[call-overload]
                "bss": sum(int(s["bss"]) for s in sizes),  # type: ignore[call-overload]
                "stack": stack,
            }
    return out
