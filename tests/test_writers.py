"""The writer registry (regfb_codegen.emit.registry) covers every file of a generated folder
exactly once.

The expected files are not taken from the writers: for the committed folders they are the
listing of ``generated/<spec>/`` on disk and the ``files`` of its committed ``manifest.json``;
for a stand-in model (not built by ``regfb_codegen.build``) they are the plain C and Python files
of the table in the docstring of :mod:`regfb_codegen.emit.codegen`, written out here.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from regfb_codegen.emit import registry
from regfb_codegen.emit.context import RenderContext
from regfb_codegen.load import load_spec
from regfb_codegen.model.build import build

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = sorted(p.name for p in (ROOT / "generated").iterdir() if (p / "manifest.json").is_file())


def _listing(folder: Path) -> set[str]:
    """Every regular file under ``folder`` but build products (``build/``, ``__pycache__/``)."""
    out = set()
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames[:] = [d for d in dirnames if d not in ("build", "__pycache__")]
        for name in filenames:
            out.add((Path(dirpath) / name).relative_to(folder).as_posix())
    return out


def _produced(ctx: RenderContext) -> dict[str, list[str]]:
    """Path -> the names of the folder writers that write it."""
    by_path: dict[str, list[str]] = {}
    for w in registry.WRITERS:
        if w.folder and w.applies(ctx):
            for path in w.render(ctx):
                by_path.setdefault(path, []).append(w.name)
    return by_path


def test_writer_names_are_unique_and_found():
    names = [w.name for w in registry.WRITERS]
    assert len(names) == len(set(names)), names
    for name in names:
        assert registry.writer(name).name == name
    with pytest.raises(KeyError, match="no writer 'P.h'"):
        registry.writer("P.h")


@pytest.mark.parametrize("folder", FOLDERS)
def test_every_committed_file_has_exactly_one_writer(folder):
    # one committed folder per committed spec: none silently skipped
    assert FOLDERS == sorted(p.stem for p in (ROOT / "specs").glob("*.yaml")), FOLDERS
    model = build(load_spec(ROOT / "specs" / f"{folder}.yaml"))
    ctx = RenderContext(model)
    by_path = _produced(ctx)
    twice = {p: ws for p, ws in by_path.items() if len(ws) != 1}
    assert not twice, f"written by more than one writer: {twice}"
    on_disk = _listing(ROOT / "generated" / folder)
    assert "manifest.json" not in by_path  # the finaliser's, not a writer's
    assert set(by_path) == on_disk - {"manifest.json"}
    listed = json.loads((ROOT / "generated" / folder / "manifest.json").read_text())["files"]
    assert set(listed) == set(by_path)
    # the host simulation source is rendered on request only, never into the folder
    sim = registry.writer("sim_source")
    assert not sim.folder and set(sim.render(ctx)) == {f"{ctx.prefix}_sim.c"}
    assert f"{ctx.prefix}_sim.c" not in on_disk


def test_stand_in_model_gets_the_plain_files_once():
    from test_codegen import make_model  # the stand-in model of the code generation tests

    ctx = RenderContext(make_model(prefix="fakefb"))
    by_path = _produced(ctx)
    assert all(len(ws) == 1 for ws in by_path.values()), by_path
    assert set(by_path) == {
        "fakefb.h", "fakefb.c", "fakefb_core.c", "fakefb_core.h", "example_main.c",
        "Makefile", "fakefb.py", "fakefb_ctypes.py", ".gitignore",
    }
    assert registry.render_writer(ctx, "sim_source") == {}  # stand-ins have no firmware


def test_render_writer_renders_once_per_context():
    from test_codegen import make_model

    ctx = RenderContext(make_model())
    first = registry.render_writer(ctx, "python_module")
    assert registry.render_writer(ctx, "python_module") is first
    assert RenderContext(ctx.model) is not ctx
    assert RenderContext.for_model(ctx.model) is RenderContext.for_model(ctx.model)
