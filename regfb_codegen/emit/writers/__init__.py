"""The writers of a generated folder, one module per family of files.

Each module exports ``WRITER``, a :class:`regfb_codegen.emit.writers.base.Writer`: a name, whether
it applies to a model (``applies(ctx)``) and ``render(ctx)``, the files it writes (relative path
-> bytes) from the shared :class:`regfb_codegen.emit.context.RenderContext`. Writers that only
fill templates are rows of ``(template, path pattern, applies)``
(:class:`~regfb_codegen.emit.writers.base.TemplateRow`). :mod:`regfb_codegen.emit.registry`
lists them in order.
"""

__all__: list[str] = []  # the modules are the API: each exports its WRITER / CHECK
