"""The machine a ``regfb bench`` run was measured on: CPU, cores, OS, load, tool versions."""

from __future__ import annotations

import os
import platform
import re
import shlex
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.tools.bench.common import C_FLAGS, cpu_flags

__all__ = ["machine_info"]


def _first_line(cmd: Sequence[str]) -> str | None:
    try:
        out = subprocess.run(list(cmd), capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    text = (out.stdout or out.stderr).strip()
    return text.splitlines()[0] if text else None


def machine_info() -> dict[str, Any]:
    """CPU model, core counts, OS, load and the versions of the tools that were measured."""
    import casadi

    info: dict[str, Any] = {"cpu_model": None, "cpu_mhz": None, "physical_cores": None}
    try:
        text = Path("/proc/cpuinfo").read_text()
        m = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
        info["cpu_model"] = m.group(1).strip() if m else None
        m = re.search(r"^cpu MHz\s*:\s*(.+)$", text, re.M)
        info["cpu_mhz"] = float(m.group(1)) if m else None
        cores = {(p, c) for p, c in re.findall(
            r"^physical id\s*:\s*(\d+).*?^core id\s*:\s*(\d+)", text, re.M | re.S)}
        info["physical_cores"] = len(cores) or None
    except OSError:
        pass
    info["isa"] = sorted(cpu_flags() & {"sse4_2", "avx", "avx2", "fma", "avx512f"})
    info["logical_cpus"] = os.cpu_count()
    try:
        info["cpus_available"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        info["cpus_available"] = None
    info["platform"] = platform.platform()
    try:
        info["loadavg"] = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        info["loadavg"] = None
    info["python"] = platform.python_version()
    info["casadi"] = casadi.__version__  # type: ignore[attr-defined]
    info["numpy"] = np.__version__
    cc = os.environ.get("CC", "") or "gcc"
    info["cc"] = _first_line([*shlex.split(cc), "--version"])
    info["valgrind"] = _first_line(["valgrind", "--version"])
    info["c_flags"] = " ".join(C_FLAGS)
    return info
