"""The package is typed: mypy (configured in pyproject.toml ``[tool.mypy]``) reports no error, and
every public function and method of the public API (the ``__all__`` of :mod:`regfb_codegen`,
:mod:`regfb_codegen.testing` and of every public module of the stage subpackages) annotates all
its parameters and its return, so a user's type checker sees a complete signature.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest

import regfb_codegen

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("core", "spec", "symbolic", "load", "model", "emit", "run", "checks", "tools")


def test_mypy_reports_no_error():
    """``mypy`` with the project's configuration (the package, every body checked)."""
    proc = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success: no issues found" in proc.stdout


def test_py_typed_marks_the_package():
    """PEP 561: the marker file sits in the package and the wheel ships it (package-data)."""
    assert (Path(regfb_codegen.__file__).parent / "py.typed").is_file()
    text = (ROOT / "pyproject.toml").read_text()
    package_data = text.split("[tool.setuptools.package-data]", 1)[1].split("\n[", 1)[0]
    assert re.search(r'^"regfb_codegen" = \[[^]]*"py\.typed"', package_data, re.M), package_data


def public_modules() -> Iterator[ModuleType]:
    """The top-level package, :mod:`regfb_codegen.testing` and every module of a stage
    subpackage whose dotted name has no part starting with ``_``."""
    yield regfb_codegen
    yield importlib.import_module("regfb_codegen.testing")
    for stage in STAGES:
        package = importlib.import_module(f"regfb_codegen.{stage}")
        yield package
        for info in pkgutil.walk_packages(package.__path__, f"{package.__name__}."):
            if not any(part.startswith("_") for part in info.name.split(".")):
                yield importlib.import_module(info.name)


def missing_annotations(fun: Callable[..., object], skip_first: bool) -> list[str]:
    """Names of the parameters of ``fun`` without an annotation, and ``return`` if its return
    is not annotated (``skip_first``: the ``self`` or ``cls`` of a method)."""
    try:
        sig = inspect.signature(fun)
    except (TypeError, ValueError):  # a builtin without a signature: not ours to annotate
        return []
    params = list(sig.parameters.values())[1 if skip_first else 0:]
    missing = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    if sig.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


def is_public_method(name: str) -> bool:
    return not name.startswith("_") or name in ("__init__", "__call__")


def class_problems(cls: type) -> Iterator[tuple[str, list[str]]]:
    """Unannotated parameters or returns of the methods ``cls`` defines or inherits from a regfb
    class (not those of Python's or a library's bases) and, for a dataclass, fields without a
    type."""
    if dataclasses.is_dataclass(cls):
        untyped = [f.name for f in dataclasses.fields(cls) if f.type in ("", None)]
        if untyped:
            yield "fields", untyped
    own = [k for k in cls.__mro__ if k.__module__.startswith("regfb_codegen")] or [cls]
    members = {name: raw for k in reversed(own) for name, raw in vars(k).items()}
    for name, raw in members.items():
        if not is_public_method(name):
            continue
        if isinstance(raw, property):
            if raw.fget is not None and (gaps := missing_annotations(raw.fget, True)):
                yield name, gaps
        elif isinstance(raw, staticmethod):
            if gaps := missing_annotations(raw.__func__, False):
                yield name, gaps
        elif isinstance(raw, classmethod):
            if gaps := missing_annotations(raw.__func__, True):
                yield name, gaps
        elif inspect.isfunction(raw):
            if dataclasses.is_dataclass(cls) and name == "__init__":
                continue  # written by @dataclass from the fields (checked above)
            if gaps := missing_annotations(raw, True):
                yield name, gaps


def api_problems() -> list[str]:
    seen: set[int] = set()
    problems = []
    for module in public_modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            where = f"{getattr(obj, '__module__', module.__name__)}.{name}"
            if inspect.isclass(obj):
                if not obj.__module__.startswith("regfb_codegen"):
                    continue
                problems += [f"{where}.{meth}: {', '.join(gaps)}"
                             for meth, gaps in class_problems(obj)]
            elif inspect.isfunction(obj) and (gaps := missing_annotations(obj, False)):
                problems.append(f"{where}: {', '.join(gaps)}")
    return problems


def test_every_public_module_declares_all():
    """The public API is what ``__all__`` lists, so every public module has one."""
    missing = [m.__name__ for m in public_modules() if not hasattr(m, "__all__")
               and m.__name__.count(".") > 1]
    assert missing == []


def test_the_public_api_is_fully_annotated():
    problems = api_problems()
    assert problems == [], "\n".join(problems)


def test_the_annotation_walk_finds_gaps():
    """The checker itself: it reports an unannotated parameter, a missing return and a method
    of a class, and accepts a fully annotated function."""

    def bare(x, y: int):  # deliberately unannotated x and return
        return x

    def full(x: int, *args: float, **kw: str) -> int:
        return x

    class Thing:
        def method(self, z) -> None:  # deliberately unannotated parameter
            pass

        @property
        def value(self):  # deliberately unannotated return
            return 1

        def _private(self, w):
            pass

    assert missing_annotations(bare, False) == ["x", "return"]
    assert missing_annotations(full, False) == []
    assert dict(class_problems(Thing)) == {"method": ["z"], "value": ["return"]}


@pytest.mark.parametrize("stage", STAGES)
def test_stage_packages_are_walked(stage):
    """Every stage subpackage contributes its modules to the walk (none is skipped silently)."""
    names = {m.__name__ for m in public_modules()}
    assert any(n.startswith(f"regfb_codegen.{stage}.") for n in names)


def test_links_typed_by_the_robot_kind():
    """``Robot.planar_links`` / ``dh_links`` (the typed views of ``links``) are the links of a
    robot of that kind and raise ``TypeError`` for the other kind."""
    from regfb_codegen import load_spec
    from regfb_codegen.spec.types import DHLink, Link

    planar = load_spec(ROOT / "specs" / "paper_5_1_singularity.yaml").robot
    spatial = load_spec(ROOT / "specs" / "dh_6dof_cartesian.yaml").robot
    assert planar.kind == "planar" and spatial.kind == "dh"
    assert planar.planar_links == planar.links and len(planar.links) == 2
    assert all(isinstance(lk, Link) for lk in planar.planar_links)
    assert spatial.dh_links == spatial.links and len(spatial.links) == 6
    assert all(isinstance(lk, DHLink) for lk in spatial.dh_links)
    with pytest.raises(TypeError, match="'planar' robot"):
        planar.dh_links  # noqa: B018 - the property raises
    with pytest.raises(TypeError, match="'dh' robot"):
        spatial.planar_links  # noqa: B018 - the property raises


def test_standard_parameters_reject_the_other_inertia_kind():
    """A planar link has one moment of inertia, a spatial one a tensor of 6 entries: the
    parameter vectors refuse the other kind instead of computing with it."""
    from regfb_codegen.spec.types import PlantLink
    from regfb_codegen.symbolic.robot import dh_standard_parameters, standard_parameters

    tensor = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    # pi = [m, m cx, m cy, I_c + m |c|^2] (the module docstring of symbolic.robot)
    planar = PlantLink(mass=2.0, com=(0.5, 0.0), inertia=0.25)
    assert standard_parameters([planar]).tolist() == [2.0, 1.0, 0.0, 0.25 + 2.0 * 0.25]
    with pytest.raises(TypeError, match="one moment of inertia"):
        standard_parameters([PlantLink(mass=2.0, com=(0.5, 0.0), inertia=tensor)])
    spatial = PlantLink(mass=2.0, com=(0.5, 0.0, 0.0), inertia=tensor)
    assert dh_standard_parameters([spatial]).shape == (10,)
    with pytest.raises(TypeError, match="inertia tensor"):
        dh_standard_parameters([PlantLink(mass=2.0, com=(0.5, 0.0, 0.0), inertia=0.25)])
