"""``P_sim.c``: the sampled closed loop in C (``templates/c_sim.c.j2``), host-only.

Not a file of the generated folder: :mod:`regfb_codegen.run.backends` asks for it by name and
compiles it into the ``c`` backend's shared library, where
:func:`regfb_codegen.run.simulation.simulate` runs it in sampled mode.
"""

from __future__ import annotations

from regfb_codegen.emit.writers.base import TemplateRow, regfb_only, template_writer

__all__ = ["WRITER"]

#: ``P_sim.c`` on request (``folder=False``), for models built by :func:`regfb_codegen.build`.
WRITER = template_writer(
    "sim_source", (TemplateRow("c_sim.c.j2", "{prefix}_sim.c", regfb_only),), folder=False
)
