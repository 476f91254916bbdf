"""The package tree is the pipeline, and stays so.

- The import contract of ``pyproject.toml`` (``[tool.importlinter]``: stages layered, no cycle
  between sibling modules, heavy dependencies kept out of the lower stages) holds, checked by
  import-linter itself, an engine independent of regfb.
- Size limits that keep each unit small enough to read: a module at most 800 lines, a class at
  most 400, a function at most 120. ``EXCEPTIONS`` lists what is allowed to exceed them, each with
  its reason; an entry that no longer exceeds its limit must be removed (the table cannot rot).
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "regfb_codegen"
LIMITS = {"module": 800, "class": 400, "function": 120}

#: (kind, "path:qualified name" or "path" for modules) -> reason
EXCEPTIONS: dict[tuple[str, str], str] = {
}


def _units() -> dict[tuple[str, str], int]:
    """Every module, class and function of the package with its length in lines."""
    out: dict[tuple[str, str], int] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        out[("module", rel)] = len(text.splitlines())

        def visit(node: ast.AST, prefix: str, rel: str = rel) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
                    kind = "class" if isinstance(child, ast.ClassDef) else "function"
                    name = f"{prefix}{child.name}"
                    assert child.end_lineno is not None
                    out[(kind, f"{rel}:{name}")] = child.end_lineno - child.lineno + 1
                    visit(child, name + ".", rel)
                else:
                    visit(child, prefix, rel)

        visit(ast.parse(text), "")
    return out


def test_the_size_checker_measures_lines(tmp_path):
    # independent check of the measuring: a known source parsed by hand
    src = "class A:\n    def f(self):\n        return 1\n\n\ndef g():\n    pass\n"
    tree = ast.parse(src)
    cls, fun = tree.body
    assert (cls.end_lineno - cls.lineno + 1, fun.end_lineno - fun.lineno + 1) == (3, 2)


def test_units_within_their_size_limits():
    units = _units()
    over = {k: n for k, n in units.items() if n > LIMITS[k[0]]}
    unlisted = {k: n for k, n in over.items() if k not in EXCEPTIONS}
    assert not unlisted, "\n".join(
        f"{kind} {name}: {n} lines (limit {LIMITS[kind]})" for (kind, name), n in sorted(unlisted.items()))
    stale = [k for k in EXCEPTIONS if k not in over]
    assert not stale, f"exceptions that no longer exceed their limit (remove them): {stale}"


def test_the_import_contract_holds():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    if not Path(exe).exists():
        pytest.fail("lint-imports (import-linter) is not installed: pip install '.[test]'")
    res = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    declared = (ROOT / "pyproject.toml").read_text(encoding="utf-8").count(
        "[[tool.importlinter.contracts]]")
    assert "BROKEN" not in res.stdout and res.stdout.count("KEPT") == declared >= 3


def test_every_subpackage_ships_in_the_wheel():
    # pyproject.toml lists the packages explicitly (the templates are mapped from templates/),
    # so a new stage subpackage must be added there: compare with the folders on disk
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
                 ["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")}
    assert on_disk | {"regfb_codegen.templates"} == listed
