"""``.gitignore`` of a generated folder: the build products ``build/`` and ``__pycache__/``."""

from __future__ import annotations

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.text import comment_hash
from regfb_codegen.emit.writers.base import Writer, always, render_template

__all__ = ["WRITER"]


def _render(ctx: RenderContext) -> dict[str, bytes]:
    return {".gitignore": render_template(ctx, "gitignore.j2",
                                          {"header_sh": comment_hash(ctx.header)})}


#: ``.gitignore``, for every model.
WRITER = Writer("gitignore", always, _render)
