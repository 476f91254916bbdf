"""Code generation: stage 3 of the pipeline (spec -> model -> **generated files**).

:func:`render` turns a built model into the files of ``generated/<spec name>/`` (in memory,
deterministic: the same model gives byte-identical files), :func:`generate` writes them
(:func:`write_files`: never destroying a file regfb did not write, atomically per folder, see
docs/output.md) and :func:`check` lists the differences between a folder and what the model
renders.

The files come from the writers of :data:`regfb_codegen.emit.registry.WRITERS`, each rendering
one family from the shared :class:`regfb_codegen.emit.context.RenderContext`, then the manifest
(:mod:`regfb_codegen.emit.manifest`). Files (``P`` = ``spec.codegen.prefix``), for the functions
of :data:`regfb_codegen.model.GENERATED_FUNCTIONS`:

=================== ===========================================================================
``P.h``, ``P.c``    firmware-facing C99 API: ``int32_t P_controller(const P_real q[2], ...,
                    P_real tau[2], ...)`` (scalar inputs by value), no heap, reentrant
``P_core.c/.h``     the core, printed by :mod:`regfb_codegen.emit.cemit` from CasADi's instruction
                    lists (one source for double and float: ``-DP_SINGLE_PRECISION`` makes
                    ``P_real`` float; the spec's ``codegen.real`` sets the default), internal
``example_main.c``  evaluates ``P_controller`` once and prints its outputs
``Makefile``        ``build/libP.a``, ``build/libP.so`` and ``build/example`` with
                    ``gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2``
``P.py``            pure-Python evaluation (standard library ``math`` only, see
                    :mod:`regfb_codegen.emit.pyemit` for the calling convention)
``P_ctypes.py``     ctypes binding of ``libP.so`` with the same calling convention, plus a
                    preallocated-buffer fast path
``manifest.json``   spec name and sha256, generator and CasADi versions, every other file with
                    its sha256 and size
``.gitignore``      ignores ``build/`` and ``__pycache__/``
=================== ===========================================================================

Models built by :func:`regfb_codegen.build` also get the firmware interface (``P_fw.h``,
``P_fw.c``, ``example/loop.c``), the golden-vector tests (``test/``), ``CMakeLists.txt`` and the
Cortex-M4 target (``cortex_m4/``).

Every file starts with a comment naming the spec, its sha256 and the generator version (no
timestamps). The model may carry ``descriptions``, a mapping from ``"<function>"`` or
``"<function>.<argument>"`` to text, used in the generated documentation instead of the defaults.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.functions import prepare_function
from regfb_codegen.emit.manifest import finalise
from regfb_codegen.emit.output import IGNORED_DIRS, differences, validate_output, write_files
from regfb_codegen.emit.registry import folder_files
from regfb_codegen.emit.text import generator_version, template_env

__all__ = [
    "render",
    "generate",
    "write_files",
    "validate_output",
    "check",
    "template_env",
    "generator_version",
    "default_output_dir",
    "prepare_function",
    "IGNORED_DIRS",
]


def render(model: Any) -> dict[str, bytes]:
    """Render every generated file of ``model`` in memory.

    Parameters
    ----------
    model : Model
        A built model (:class:`regfb_codegen.model.Model` or an object with the same
        attributes: ``spec.name``, ``spec.sha256``, ``spec.codegen.prefix``, ``functions``).

    Returns
    -------
    dict of str to bytes
        Relative POSIX path -> file content, sorted by path. Pure and deterministic: the same
        model gives byte-identical content.

    Raises
    ------
    GenerationError
        When the model cannot be generated (missing function, unsupported operation, names
        that are not identifiers, ...).
    """
    ctx = RenderContext(model)
    return finalise(ctx, folder_files(ctx))


def default_output_dir(model: Any) -> Path:
    """``generated/<spec name>`` relative to the current directory.

    Parameters
    ----------
    model : Model
        A built model.

    Returns
    -------
    pathlib.Path
        The default output folder.
    """
    return Path("generated") / str(model.spec.name)


def check(model: Any, out_dir: str | os.PathLike[str] | None = None) -> list[str]:
    """Differences between ``out_dir`` and what :func:`render` gives for ``model``.

    Parameters
    ----------
    model : Model
        A built model.
    out_dir : path, optional
        Folder to check; default :func:`default_output_dir`.

    Returns
    -------
    list of str
        One line per difference, sorted by path: ``"missing: <path>"``, ``"extra: <path>"`` or
        ``"changed: <path>"`` (entries that are not regular files carry their kind, e.g.
        ``"extra: fifo (FIFO)"``). Empty when the folder is up to date. Build products in
        ``build/`` and ``__pycache__/`` folders are ignored. Symlinks are never followed and only
        regular files are read, at most their expected size plus one byte.
    """
    out = Path(out_dir) if out_dir is not None else default_output_dir(model)
    return differences(render(model), out)


def generate(
    model: Any, out_dir: str | os.PathLike[str] | None = None, *, force: bool = False
) -> Path:
    """Render the files of ``model`` and write them into ``out_dir`` (:func:`write_files`).

    Parameters
    ----------
    model : Model
        A built model.
    out_dir : path, optional
        Target folder; default :func:`default_output_dir`. Its parents are created if needed.
    force : bool, optional
        See :func:`write_files`.

    Returns
    -------
    pathlib.Path
        The real output folder.

    Raises
    ------
    OutputRefused
        When the folder is not one regfb may write into (nothing is written).
    GenerationError
        When rendering or writing fails (the previous folder is then intact).
    """
    files = render(model)
    out = Path(out_dir) if out_dir is not None else default_output_dir(model)
    return write_files(files, out, force=force)
