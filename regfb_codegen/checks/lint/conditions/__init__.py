"""The lint's checks, one module per check; each exports ``CHECK``
(:class:`~regfb_codegen.checks.lint.context.Check`) and knows only the context, never another
check (:mod:`regfb_codegen.checks.lint.registry` puts them in order)."""

__all__: list[str] = []  # the modules are the API: each exports its WRITER / CHECK
