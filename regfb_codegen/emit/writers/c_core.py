"""The C core ``P_core.c`` / ``P_core.h``, printed by :mod:`regfb_codegen.emit.cemit` from
CasADi's instruction lists (one source for the double and the float build)."""

from __future__ import annotations

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.writers.base import Writer, always

__all__ = ["WRITER"]


def _render(ctx: RenderContext) -> dict[str, bytes]:
    core_c, core_h = ctx.core
    return {f"{ctx.prefix}_core.c": core_c, f"{ctx.prefix}_core.h": core_h}


#: ``P_core.c``, ``P_core.h``, for every model.
WRITER = Writer("c_core", always, _render)
