"""regfb: regional feedback task-space adaptive robot control (Li & Cheah), from a YAML spec to a
symbolic CasADi model, generated C and Python, and a validated simulation.

Pipeline: :func:`load_spec` (validate) -> :func:`build` (frozen :class:`Model` of named CasADi
functions) -> :func:`generate` (C + Python files) -> :func:`simulate`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from regfb_codegen._version import __version__
from regfb_codegen.errors import (
    CheckFailed,
    ExpressionError,
    GenerationError,
    RegfbError,
    SpecError,
)
from regfb_codegen.load import load_spec
from regfb_codegen.model import Model, build
from regfb_codegen.spec import Spec

__all__ = [
    "__version__",
    "load_spec",
    "build",
    "generate",
    "simulate",
    "load_backend",
    "Spec",
    "Model",
    "RegfbError",
    "SpecError",
    "ExpressionError",
    "GenerationError",
    "CheckFailed",
]

if TYPE_CHECKING:  # pragma: no cover
    import os
    from pathlib import Path

    from regfb_codegen.run.backends import Backend
    from regfb_codegen.run.simulation import SimulationResult


def generate(model: Model, out_dir: str | Path | None = None, *, force: bool = False) -> Path:
    """Render the generated C and Python of ``model`` into ``out_dir`` (atomically).

    Default ``out_dir``: ``generated/<spec name>``. A folder that exists must be empty or one
    regfb generated (``force``: see :func:`regfb_codegen.emit.codegen.write_files`); files regfb did
    not write are never replaced or removed (docs/output.md).
    """
    from pathlib import Path

    from regfb_codegen.emit import codegen

    return codegen.generate(model, Path(out_dir) if out_dir else Path("generated") / model.name,
                            force=force)


def simulate(model: Model, **kwargs: Any) -> SimulationResult:
    """Closed-loop simulation; see :func:`regfb_codegen.run.simulation.simulate`."""
    from regfb_codegen.run.simulation import simulate as _simulate

    return _simulate(model, **kwargs)


def load_backend(model: Model, kind: str,
                 generated_dir: str | os.PathLike[str] | None = None) -> Backend:
    """A controller backend (``symbolic``, ``python`` or ``c``); see :mod:`regfb_codegen.run.backends`."""
    from regfb_codegen.run.backends import load_backend as _load

    return _load(model, kind, generated_dir)
