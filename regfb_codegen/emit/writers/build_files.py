"""The build files: ``Makefile`` (libraries, example, tests; every model) and ``CMakeLists.txt``
(models built by :func:`regfb_codegen.build`)."""

from __future__ import annotations

from regfb_codegen.emit.writers.base import TemplateRow, regfb_only, template_writer

__all__ = ["WRITER"]

#: ``Makefile`` and ``CMakeLists.txt``.
WRITER = template_writer("build_files", (
    TemplateRow("Makefile.j2", "Makefile"),
    TemplateRow("CMakeLists.txt.j2", "CMakeLists.txt", regfb_only),
))
