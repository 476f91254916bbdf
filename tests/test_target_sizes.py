"""The Cortex-M4 code size and stack figures (manifest key ``cortex_m4``): measured by ``regfb
measure-target``, never by ``regfb generate``.

* ``regfb generate`` runs no cross tool: with fake ``arm-none-eabi-*`` and ``qemu-system-arm``
  first on ``PATH`` (each one logs its call), a generation logs nothing, while the size
  measurement of ``measure-target`` does call the fake compiler (the fakes are on the path);
* ``regfb measure-target --sizes-only`` records text/data/bss equal to an independent
  ``arm-none-eabi-size -B -t`` run over objects this test compiles itself (flags of ``make
  test-cortex-m4`` written out here), and stack figures that are the sum of the own frames,
  read from this test's ``-fstack-usage`` files, along the call chain the record names;
* every committed folder's record measured the folder's own sources.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from regfb_codegen.cli import main
from regfb_codegen.emit.provenance import SIZE_KEY, record_valid

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"
PREFIX = "regfb_p51"
#: The Cortex-M4 flags of the generated Makefile's test-cortex-m4 (README, firmware targets),
#: with one function per section as the footprint table says.
CM4 = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-std=c99", "-O2",
       "-ffunction-sections", "-fdata-sections", "-fstack-usage"]
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")


def _regfb(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    full = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    full.update(env)
    return subprocess.run([sys.executable, "-m", "regfb_codegen", *args], capture_output=True,
                          text=True, cwd=ROOT, env=full, timeout=600)


def test_generate_runs_no_cross_tool(tmp_path):
    bin_dir, log = tmp_path / "bin", tmp_path / "calls.log"
    bin_dir.mkdir()
    for tool in TOOLS:
        fake = bin_dir / tool
        fake.write_text(f"#!/bin/sh\necho {tool} \"$@\" >> '{log}'\nexit 1\n")
        fake.chmod(0o755)
    env = {"PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    out = tmp_path / "g"
    p = _regfb("generate", str(SPEC), "-o", str(out), env=env)
    assert p.returncode == 0, p.stderr
    assert not log.exists(), log.read_text()
    assert SIZE_KEY not in json.loads((out / "manifest.json").read_text())
    p = _regfb("generate", "--check", str(SPEC), "-o", str(out), env=env)
    assert p.returncode == 0 and not log.exists(), p.stderr
    # the fakes are what a cross compile would run: the size measurement calls the compiler
    p = _regfb("measure-target", "--sizes-only", str(SPEC), "-o", str(out), env=env)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert log.read_text().startswith("arm-none-eabi-gcc ")


def _size_totals(objects: list[Path]) -> dict[str, int]:
    """text, data, bss of the TOTALS line of ``arm-none-eabi-size -B -t``."""
    out = subprocess.run(["arm-none-eabi-size", "-B", "-t", *map(str, objects)],
                         capture_output=True, text=True, check=True).stdout
    (totals,) = [line.split() for line in out.splitlines() if line.rstrip().endswith("(TOTALS)")]
    return {"text": int(totals[0]), "data": int(totals[1]), "bss": int(totals[2])}


def _frames(su_files: list[Path]) -> dict[str, int]:
    """Own frame of each function: ``file:line:col:name<TAB>bytes<TAB>kind`` lines."""
    frames: dict[str, int] = {}
    for su in su_files:
        for line in su.read_text().splitlines():
            loc, size, _kind = line.split("\t")
            name = loc.rsplit(":", 1)[1]
            frames[name] = max(frames.get(name, 0), int(size))
    return frames


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    out = tmp_path_factory.mktemp("sizes") / "g"
    assert main(["generate", str(SPEC), "-o", str(out)]) == 0
    assert main(["measure-target", "--sizes-only", str(SPEC), "-o", str(out)]) == 0
    return out, json.loads((out / "manifest.json").read_text())


def test_measure_target_records_the_figures_of_an_independent_size_run(measured, tmp_path):
    out, man = measured
    rec = man[SIZE_KEY]
    assert rec["measured"] and record_valid(SIZE_KEY, rec, man["files"])
    assert "cortex_m4_instructions" not in man  # --sizes-only: no QEMU run
    assert main(["generate", "--check", str(SPEC), "-o", str(out)]) == 0
    version = subprocess.run(["arm-none-eabi-gcc", "-dumpfullversion"], capture_output=True,
                             text=True, check=True).stdout.strip()
    assert rec["compiler"] == version
    for precision, extra in (("double", []), ("float", [f"-D{PREFIX.upper()}_SINGLE_PRECISION"])):
        build = tmp_path / precision
        build.mkdir()
        objects = []
        for src in (f"{PREFIX}.c", f"{PREFIX}_core.c", f"{PREFIX}_fw.c"):
            obj = build / src.replace(".c", ".o")
            subprocess.run(["arm-none-eabi-gcc", *CM4, *extra, "-I", str(out), "-c",
                            str(out / src), "-o", str(obj)], check=True, cwd=build)
            objects.append(obj)
        assert {k: rec[precision][k] for k in ("text", "data", "bss")} == _size_totals(objects)
        frames = _frames(sorted(build.glob("*.su")))
        for root in (f"{PREFIX}_step", f"{PREFIX}_controller"):
            stack = rec[precision]["stack"][root]
            assert stack["path"][0] == root
            assert stack["bytes"] == sum(frames[f] for f in stack["path"])
            assert stack["bytes"] >= frames[root] > 0


def test_every_committed_folder_has_size_figures_of_its_own_sources():
    folders = sorted(p.parent for p in (ROOT / "generated").glob("*/manifest.json"))
    assert folders
    for folder in folders:
        man = json.loads((folder / "manifest.json").read_text())
        assert record_valid(SIZE_KEY, man.get(SIZE_KEY), man["files"]), folder.name
        assert man[SIZE_KEY]["double"]["text"] > man[SIZE_KEY]["float"]["text"] > 0
