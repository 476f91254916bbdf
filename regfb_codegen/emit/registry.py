"""The ordered list of the writers of a generated folder (:data:`WRITERS`).

The order is the order in which the parts of a model are computed (the C core first, then the
C context, the golden vectors, the Python modules), so that a model with several problems
reports the same one first as before; the files are sorted by path at the end. A writer with
``folder=False`` (the host simulation source) is rendered only on request
(:func:`render_writer`). The manifest (:mod:`regfb_codegen.emit.manifest`) is not a writer: it
runs after them, over their files.
"""

from __future__ import annotations

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.writers import (
    build_files,
    c_api,
    c_core,
    cortex_m4,
    ctypes_module,
    firmware,
    gitignore,
    golden,
    python_module,
    sim_source,
)
from regfb_codegen.emit.writers.base import Writer
from regfb_codegen.errors import GenerationError

__all__ = ["WRITERS", "writer", "render_writer", "folder_files"]

#: Every writer, in the order their parts are computed.
WRITERS: tuple[Writer, ...] = (
    c_core.WRITER,
    c_api.WRITER,
    build_files.WRITER,
    firmware.WRITER,
    golden.WRITER,
    cortex_m4.WRITER,
    python_module.WRITER,
    ctypes_module.WRITER,
    gitignore.WRITER,
    sim_source.WRITER,
)


def writer(name: str) -> Writer:
    """The writer called ``name``.

    Parameters
    ----------
    name : str
        A name of :data:`WRITERS` (``"c_api"``, ``"python_module"``, ``"sim_source"``, ...).

    Returns
    -------
    Writer
        The writer.

    Raises
    ------
    KeyError
        When no writer has that name.
    """
    for w in WRITERS:
        if w.name == name:
            return w
    raise KeyError(f"no writer {name!r}; writers: {', '.join(w.name for w in WRITERS)}")


def render_writer(ctx: RenderContext, name: str) -> dict[str, bytes]:
    """The files of one writer, rendered once per context.

    Parameters
    ----------
    ctx : RenderContext
        The model's context.
    name : str
        The writer's name.

    Returns
    -------
    dict of str to bytes
        Its files (empty when it does not apply to the model).
    """
    w = writer(name)
    return ctx.cached(f"writer:{name}", lambda: w.render(ctx) if w.applies(ctx) else {})


def folder_files(ctx: RenderContext) -> dict[str, bytes]:
    """The files of every folder writer that applies, before the manifest.

    Parameters
    ----------
    ctx : RenderContext
        The model's context.

    Returns
    -------
    dict of str to bytes
        Relative POSIX path -> content, in writer order.

    Raises
    ------
    GenerationError
        When two writers write the same path (a bug of the registry).
    """
    files: dict[str, bytes] = {}
    for w in WRITERS:
        if not w.folder:
            continue
        for path, data in render_writer(ctx, w.name).items():
            if path in files:
                raise GenerationError(f"two writers write {path!r} (the second is {w.name!r})")
            files[path] = data
    return files
