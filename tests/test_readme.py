"""The README's embedding example compiles against the committed generated folder."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_c_example_compiles(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", text, re.S)
    assert blocks, "no C example in the README"
    src = tmp_path / "embed.c"
    src.write_text(blocks[0])
    gen = ROOT / "generated" / "paper_5_1_singularity"
    for prec in ("DOUBLE", "SINGLE"):
        p = subprocess.run(
            ["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow",
             "-Wdouble-promotion", "-Werror", f"-DREGFB_P51_{prec}_PRECISION", "-I", str(gen),
             "-c", str(src), "-o", str(tmp_path / "embed.o")],
            capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
