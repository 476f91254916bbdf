"""The firmware interface ``P_fw.h`` / ``P_fw.c`` (``P_init``, ``P_step``: the law (54)-(55)
at a fixed period, see :mod:`regfb_codegen.emit.firmware_context`) and ``example/loop.c``."""

from __future__ import annotations

from regfb_codegen.emit.writers.base import TemplateRow, regfb_only, template_writer

__all__ = ["WRITER"]

#: ``P_fw.h``, ``P_fw.c``, ``example/loop.c``, for models built by :func:`regfb_codegen.build`.
WRITER = template_writer("firmware", (
    TemplateRow("c_firmware.h.j2", "{prefix}_fw.h", regfb_only),
    TemplateRow("c_firmware.c.j2", "{prefix}_fw.c", regfb_only),
    TemplateRow("example_loop.c.j2", "example/loop.c", regfb_only),
))
