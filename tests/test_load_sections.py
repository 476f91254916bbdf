"""Every top-level key of a spec has exactly one section reader (regfb_codegen.load.sections).

The list of keys comes from the reference, docs/spec.md ("Top level": one table row per key,
Default "—" meaning required), read here independently of the code. Then: every documented key
has one module of ``regfb_codegen.load.sections`` whose ``KEY`` it is, every such module's key
is documented, the builder requires exactly the keys documented as required, and a wrong value
under each key is refused by that key's own reader, located at the key.
"""

from __future__ import annotations

import collections
import importlib
import pkgutil
import re
from pathlib import Path

import pytest
import yaml

from regfb_codegen.errors import SpecError
from regfb_codegen.load import builder, load_spec
from regfb_codegen.load import sections as sections_pkg
from regfb_codegen.load.sections import trajectory as trajectory_section

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "spec.md"
BASE_SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"


def _documented() -> dict[str, bool]:
    """Top-level key -> required, from the table under '## Top level' of docs/spec.md."""
    text = DOC.read_text(encoding="utf-8")
    m = re.search(r"^## Top level\n(.*?)(?=^## )", text, flags=re.M | re.S)
    assert m, "docs/spec.md has no '## Top level' section"
    out: dict[str, bool] = {}
    for line in m.group(1).splitlines():
        row = re.match(r"^\|\s*`([A-Za-z_]+)`\s*\|(.*)\|\s*$", line)
        if row:
            default = row.group(2).split("|")[-1].strip()
            assert row.group(1) not in out, f"{row.group(1)} documented twice"
            out[row.group(1)] = default == "—"
    return out


def _readers() -> dict[str, list[str]]:
    """KEY -> the section modules that declare it."""
    out: dict[str, list[str]] = collections.defaultdict(list)
    for info in pkgutil.iter_modules(sections_pkg.__path__):
        mod = importlib.import_module(f"{sections_pkg.__name__}.{info.name}")
        assert callable(getattr(mod, "read", None)), f"{mod.__name__} has no read()"
        assert isinstance(getattr(mod, "KEY", None), str), f"{mod.__name__} has no KEY"
        out[mod.KEY].append(mod.__name__)
    return out


def test_the_reference_lists_the_top_level_keys():
    # the parse itself: the table is found and holds the keys a spec starts with
    doc = _documented()
    assert {"name", "robot", "simulation", "codegen"} <= set(doc)
    assert doc["name"] and not doc["codegen"]
    base = yaml.safe_load(BASE_SPEC.read_text(encoding="utf-8"))
    assert {k for k, req in doc.items() if req} <= set(base) <= set(doc)


def test_every_documented_key_has_exactly_one_reader_and_every_reader_is_documented():
    doc, readers = _documented(), _readers()
    missing = sorted(set(doc) - set(readers))
    undocumented = sorted(set(readers) - set(doc))
    doubled = {k: v for k, v in readers.items() if len(v) > 1}
    assert not missing, f"documented top-level keys without a section reader: {missing}"
    assert not undocumented, f"section readers of keys docs/spec.md does not list: {undocumented}"
    assert not doubled, f"keys with more than one section reader: {doubled}"


def test_the_builder_requires_exactly_the_keys_documented_as_required():
    doc = _documented()
    assert set(builder.TOP_REQUIRED) == {k for k, req in doc.items() if req}
    assert set(builder.TOP_OPTIONAL) == {k for k, req in doc.items() if not req}


@pytest.fixture
def write_spec(tmp_path, monkeypatch):
    # the base trajectory is a smooth circle well inside its task region: 50 samples decide the
    # same as 2000 and keep the loads fast
    monkeypatch.setattr(trajectory_section, "TRAJECTORY_SAMPLES", 50)

    def write(data: dict) -> Path:
        path = tmp_path / "spec.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        return path

    return write


@pytest.mark.parametrize("key", sorted(_documented()))
def test_a_wrong_value_is_refused_by_its_own_reader_at_its_key(key, write_spec):
    data = yaml.safe_load(BASE_SPEC.read_text(encoding="utf-8"))
    data[key] = []  # a list: no section of the reference is one that may be empty
    with pytest.raises(SpecError) as info:
        load_spec(write_spec(data))
    assert info.value.key == key, str(info.value)
    assert info.value.line is not None and info.value.file is not None
    readers = {mod for mods in _readers().values() for mod in mods}
    on_stack = []
    tb = info.value.__traceback__
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_globals.get("__name__") in readers and frame.f_code.co_name == "read":
            on_stack.append(frame.f_globals["__name__"])
        tb = tb.tb_next
    assert on_stack == _readers()[key], on_stack


@pytest.mark.parametrize("key", sorted(k for k, req in _documented().items() if not req))
def test_an_optional_key_may_be_left_out(key, write_spec):
    data = yaml.safe_load(BASE_SPEC.read_text(encoding="utf-8"))
    data.pop(key, None)
    assert load_spec(write_spec(data)).name == data["name"]
