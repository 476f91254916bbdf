"""``P_ctypes.py``: the ctypes binding of ``libP.so`` with the calling convention of ``P.py``.

It checks its arguments as the pure-Python module does (:data:`regfb_codegen.emit.pyemit.INPUT_CHECKS`),
offers a preallocated-buffer fast path (``FastCall``), and for models built by
:func:`regfb_codegen.build` mirrors the structs of ``P_fw.h`` (double build) and calls
``P_init`` / ``P_step``.
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.core.escape import py_string
from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.firmware_context import has_r_meas
from regfb_codegen.emit.pyemit import INPUT_CHECKS
from regfb_codegen.emit.text import indent_docstring, py_block_dict, py_literal, py_literal_list
from regfb_codegen.emit.writers.base import Writer, always, py_header, render_template

__all__ = ["WRITER"]

#: ``__all__`` of the binding, before the firmware names and the functions.
_ALL_NAMES = ["SPEC_NAME", "SPEC_SHA256", "GENERATOR_VERSION", "LIBRARY_NAME", "LIBRARY_ENV",
              "SIGNATURES", "InputError", "FastCall", "Library", "find_library", "load"]


def _docstring(ctx: RenderContext) -> str:
    return "\n".join(
        [
            f'ctypes binding of lib{ctx.prefix}.so ("{ctx.spec_name}").',
            "",
            f"The functions have the calling convention of the pure-Python module ``{ctx.prefix}``",
            "(numbers for scalar inputs, flat column-major sequences otherwise; a tuple of",
            "floats / lists of floats as result) and check their arguments as it does",
            "(InputError, a ValueError and a TypeError). Only the standard library is needed.",
            "",
            "Module-level functions use a library loaded on first use (see",
            ":func:`find_library`); :func:`load` loads one from a given path. For speed, use",
            '``load().fast("controller")``: a :class:`FastCall` with preallocated buffers.',
        ]
    )


def _firmware(ctx: RenderContext) -> tuple[dict[str, Any], str, list[str]]:
    """The firmware part: template names, the docstring's paragraph, the ``__all__`` names."""
    if not ctx.is_regfb_model:
        return {}, "", []
    m = ctx.model
    structs = ctx.fw_structs
    fw = {
        "structs": [
            {"cls": cls, "c_name": structs[key]["name"],
             "fields": structs[key]["ctypes_fields"]}
            for cls, key in (("Params", "params"), ("Inputs", "inputs"),
                             ("Outputs", "outputs"), ("State", "state"))
        ],
        "prefix": ctx.prefix,
        "init": f"{ctx.prefix}_init",
        "step": f"{ctx.prefix}_step",
        "theta_hat0": py_literal(tuple(float(v) for v in m.theta_hat0)),
        "period": repr(1.0 / float(m.spec.simulation.rate_hz)),
        "gains": py_literal(tuple(float(g) for g in m.gains)),
        "runtime": getattr(m.spec.codegen, "gains", "constant") == "runtime",
        "has_r_meas": has_r_meas(m),
        "n_features": m.m,
    }
    doc = "\n".join([
        "",
        "",
        f"The firmware interface of ``{ctx.prefix}_fw.h`` (in the library when it is built with",
        f"``{ctx.prefix}_fw.c``, as the generated Makefile does): the ctypes Structures",
        ":class:`Params`, :class:`State`, :class:`Inputs`, :class:`Outputs` mirror its structs",
        "(double build), and ``Library.init`` / ``Library.step`` call it.",
    ])
    return fw, doc, ["Params", "State", "Inputs", "Outputs", "PERIOD", "GAINS", "THETA_HAT0"]


def _module(ctx: RenderContext) -> bytes:
    names = [f.name for f in ctx.functions]
    funcs = []
    sizes: set[int] = set()
    for f in ctx.functions:
        sizes.update(a.numel for a in f.inputs if not a.scalar)
        sizes.update(max(a.numel, 1) for a in f.outputs)
        funcs.append(
            {
                "name": f.name,
                "py_params": f.py_params(),
                "py_docstring": indent_docstring(f.py_docstring(), "    "),
                "py_docstring_method": indent_docstring(f.py_docstring(), "        "),
                "ct_body": f.ct_body(),
            }
        )
    signatures = {
        f.name: (
            f.c_name,
            tuple((a.name, a.numel) for a in f.inputs),
            tuple((a.name, a.numel) for a in f.outputs),
        )
        for f in ctx.functions
    }
    fw, fw_doc, fw_names = _firmware(ctx)
    context = {
        **py_header(ctx),
        "module_docstring": indent_docstring(_docstring(ctx) + fw_doc, ""),
        "fw": fw,
        "all_names": py_literal_list(_ALL_NAMES + fw_names + names),
        "library_name": py_string(f"lib{ctx.prefix}.so"),
        "library_env": py_string(f"{ctx.P}_LIBRARY"),
        "signatures": py_block_dict(signatures),
        "array_sizes": sorted(sizes),
        "input_checks": INPUT_CHECKS.rstrip("\n"),
        "functions": funcs,
    }
    return render_template(ctx, "python_ctypes.py.j2", context)


def _render(ctx: RenderContext) -> dict[str, bytes]:
    return {f"{ctx.prefix}_ctypes.py": _module(ctx)}


#: ``P_ctypes.py``, for every model.
WRITER = Writer("ctypes_module", always, _render)
