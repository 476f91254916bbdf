"""One reader per top-level key of a spec (docs/spec.md, Top level): ``sections/<key>.py``
holds ``KEY`` and ``read(value, chk, state)``, which validates that section with a
:class:`~regfb_codegen.load.checker.Checker` and records in the
:class:`~regfb_codegen.load.state.LoadState` what later sections need.
:func:`regfb_codegen.load.builder.build` calls them in the order of the spec's dependencies.
"""

__all__: list[str] = []
