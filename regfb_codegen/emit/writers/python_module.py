"""``P.py``: pure-Python evaluation of the generated functions (standard library ``math`` only).

Each function is printed by :func:`regfb_codegen.emit.pyemit.emit_function` from CasADi's
instruction list (the same IEEE operations in the same order as the C), with the runtime of
:data:`regfb_codegen.emit.pyemit.RUNTIME` and the model's constants (``THETA_NAMES``,
``THETA_HAT0``, ...).
"""

from __future__ import annotations

from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.pyemit import RUNTIME, emit_function
from regfb_codegen.emit.text import indent_docstring, py_block_dict, py_literal, py_literal_list
from regfb_codegen.emit.writers.base import Writer, always, py_header, render_template

__all__ = ["WRITER"]


def _module(ctx: RenderContext) -> bytes:
    sources = {
        f.name: emit_function(f.function, f.name, docstring=f.py_docstring())
        for f in ctx.functions
    }
    names = [f.name for f in ctx.functions]
    doc = "\n".join(
        [
            f'Pure-Python evaluation of the regional feedback controller "{ctx.spec_name}".',
            "",
            "Needs only the standard library (``math``); NumPy arrays are accepted as inputs.",
            "",
            "Calling convention: one argument per input, a number for a scalar input, else a",
            "flat sequence in column-major order; the result is a tuple with a float per",
            "scalar output and a list of floats per other output. Evaluation follows C/IEEE",
            "semantics (division by zero gives inf or nan, never an exception). An argument",
            "the C would not take (another length, a 2-D array for a vector, strings, None,",
            "complex or bool entries) raises InputError, a ValueError and a TypeError.",
            "",
            "Functions: " + ", ".join(names) + ".",
        ]
    )
    constants = []
    m = ctx.model
    for const, attr in (("THETA_NAMES", "theta_names"), ("PI_NAMES", "pi_names")):
        v = tuple(getattr(m, attr, ()) or ())
        if v:
            constants.append((const, py_literal(tuple(str(x) for x in v))))
    for const, attr in (("THETA_HAT0", "theta_hat0"), ("PI_TRUE", "pi_true")):
        v = tuple(getattr(m, attr, ()) or ())
        if v:
            constants.append((const, py_literal(tuple(float(x) for x in v))))
    context = {
        **py_header(ctx),
        "module_docstring": indent_docstring(doc, ""),
        "runtime": RUNTIME.rstrip("\n"),
        "all_names": py_literal_list(
            ["SPEC_NAME", "SPEC_SHA256", "GENERATOR_VERSION", "SIGNATURES", "InputError"]
            + [c for c, _ in constants]
            + names
        ),
        "signatures": py_block_dict({f.name: f.signature() for f in ctx.functions}),
        "constants": constants,
        "functions_source": "\n\n".join(
            sources[n].rstrip("\n") + "\n" for n in names
        ).rstrip("\n"),
    }
    return render_template(ctx, "python_module.py.j2", context)


def _render(ctx: RenderContext) -> dict[str, bytes]:
    return {f"{ctx.prefix}.py": _module(ctx)}


#: ``P.py``, for every model.
WRITER = Writer("python_module", always, _render)
