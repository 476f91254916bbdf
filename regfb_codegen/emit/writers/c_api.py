"""The firmware-facing C99 API: ``P.h``, ``P.c`` and ``example_main.c`` (one call of the
controller, the control law (54) and adaptation law (55))."""

from __future__ import annotations

from regfb_codegen.emit.writers.base import TemplateRow, template_writer

__all__ = ["WRITER"]

#: ``P.h``, ``P.c``, ``example_main.c``, for every model.
WRITER = template_writer("c_api", (
    TemplateRow("c_header.h.j2", "{prefix}.h"),
    TemplateRow("c_source.c.j2", "{prefix}.c"),
    TemplateRow("example_main.c.j2", "example_main.c"),
))
