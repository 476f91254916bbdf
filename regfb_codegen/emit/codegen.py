"""Code generation: stage 3 of the pipeline (spec -> model -> **generated files**).

:func:`render` turns a built model into the files of ``generated/<spec name>/`` (in memory,
deterministic: the same model gives byte-identical files), :func:`generate` writes them
(:func:`write_files`: never destroying a file regfb did not write, atomically per folder, see
docs/output.md) and :func:`check` lists the differences between a folder and what the model
renders.

Files (``P`` = ``spec.codegen.prefix``), for the functions of
:data:`regfb_codegen.model.GENERATED_FUNCTIONS`:

=================== ===========================================================================
``P.h``, ``P.c``    firmware-facing C99 API: ``int32_t P_controller(const P_real q[2], ...,
                    P_real tau[2], ...)`` (scalar inputs by value), no heap, reentrant
``P_core.c/.h``     the core, printed by :mod:`regfb_codegen.emit.cemit` from CasADi's instruction
                    lists (one source for double and float: ``-DP_SINGLE_PRECISION`` makes
                    ``P_real`` float; the spec's ``codegen.real`` sets the default), internal
``example_main.c``  evaluates ``P_controller`` once and prints its outputs
``Makefile``        ``build/libP.a``, ``build/libP.so`` and ``build/example`` with
                    ``gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2``
``P.py``            pure-Python evaluation (standard library ``math`` only, see
                    :mod:`regfb_codegen.emit.pyemit` for the calling convention)
``P_ctypes.py``     ctypes binding of ``libP.so`` with the same calling convention, plus a
                    preallocated-buffer fast path
``manifest.json``   spec name and sha256, generator and CasADi versions, every other file with
                    its sha256 and size
``.gitignore``      ignores ``build/`` and ``__pycache__/``
=================== ===========================================================================

Every file starts with a comment naming the spec, its sha256 and the generator version (no
timestamps). The model may carry ``descriptions``, a mapping from ``"<function>"`` or
``"<function>.<argument>"`` to text, used in the generated documentation instead of the defaults.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import textwrap
import threading
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.core.escape import c_comment, c_string, hash_comment, py_string
from regfb_codegen.core.reserved import prefix_problem
from regfb_codegen.emit.provenance import environment_record, manifests_equivalent
from regfb_codegen.errors import (
    GenerationError,
    OutputError,
    OutputRefused,
    OutputWarning,
    SpecError,
)
from regfb_codegen.model.model import GENERATED_FUNCTIONS, gains_mode, generated_names

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "render",
    "generate",
    "write_files",
    "validate_output",
    "check",
    "template_env",
    "generator_version",
    "default_output_dir",
    "prepare_function",
    "IGNORED_DIRS",
]

#: Folders inside a generated folder that :func:`check` ignores (build products).
IGNORED_DIRS: tuple[str, ...] = ("build", "__pycache__")

_C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while _Bool _Complex _Imaginary errno NAN INFINITY""".split()
)

#: Steps of the firmware step sequence in the golden vectors.
FIRMWARE_STEP_VECTORS = 200
#: Control periods accepted by ``<prefix>_init`` [s] (and at most the trajectory period).
FIRMWARE_PERIOD_RANGE = (1e-6, 1.0)
#: Step counts at which the golden vectors check the firmware's time t against k T modulo the
#: trajectory period (computed exactly in Python): 2^24 (where a float k T is quantised to the
#: float spacing at 16777 s, 2 ms at 1 kHz) and 2^31 (where a 32-bit counter ended), each with
#: its neighbours, and 2^40.
FIRMWARE_TIME_STEPS = (2**24 - 1, 2**24, 2**24 + 1, 2**31 - 1, 2**31, 2**31 + 1, 2**40)
#: Return codes of ``<prefix>_init`` and ``<prefix>_step`` (``<prefix>_fw.h``, README).
FIRMWARE_STATUS = (
    ("OK", 0, "success"),
    ("E_NULL", -1, "an argument is NULL; nothing is written"),
    ("E_FLAG", -2, "step: in->measured is not 0 or 1, or (measured = 1) an in->visible entry "
     "is not 0 or 1; neither the state nor *out is written"),
    ("E_INPUT", -3, "step: a non-finite input (NaN, +-Inf) in in->q, in->qd or, with "
     "measured = 1, in the x_meas entries of a visible feature point or in r_meas; the state "
     "is unchanged and *out holds the safe output"),
    ("E_OUTPUT", -4, "step: the law's result is not finite (tau, d theta_hat/dt or the updated "
     "theta_hat: e.g. an overflow at huge qd); the state is unchanged and *out holds the safe "
     "output"),
    ("E_STATE", -5, "step, set_steps, time: the state is not initialised (init was not called "
     "or failed); step writes the safe output"),
    ("E_PERIOD", -6, "init: params->period is not finite or outside [PERIOD_MIN, PERIOD_MAX], "
     "or longer than the trajectory period, or the trajectory period is 2^31 periods or more; "
     "the state is left unusable (step returns E_STATE)"),
    ("E_THETA", -7, "init: a params->theta_hat0 entry is not finite; the state is left "
     "unusable"),
    ("E_GAINS", -8, "init (runtime gains): a params->gains entry is not finite or not > 0; the "
     "state is left unusable"),
)
#: Tolerance of the float build on the golden vectors (``make test-float``), and its basis.
FLOAT_TOLERANCE = "2e-3"
FLOAT_TOLERANCE_DOC = "normwise; measured worst 4.2e-4 (theta_hat_dot) on x86-64 glibc and Cortex-M4 newlib, see README"

_FUNCTION_DOC = {
    "controller": "Control law (54) and adaptation law (55) of the regional feedback controller.",
    "controller_tunable": "The control law (54) and adaptation law (55) with the controller "
    "gains as an input (codegen.gains: runtime).",
    "controller_measured": "Control law (54) and adaptation law (55) on measured task variables "
    "(docs/theory.md): x_meas (and r_meas) replace the model's prediction from q, and a "
    "feature point that is not visible has zero x-feedback and zero weight factor (A.1), so its "
    "x_d = x_c (49) and its blocks of A and xd_f (51)-(52) vanish. J_x, J_r and the motion of x "
    "and r in qdd_r come from the model. With x_meas = x(q), visible = 1 (and r_meas = r(q)) "
    "this is the controller.",
    "controller_measured_tunable": "The control law (54) and adaptation law (55) on measured "
    "task variables with the controller gains as an input (codegen.gains: runtime).",
    "diagnostics": "Diagnostic signals: task position, regional errors, reference velocity, "
    "Lyapunov function, active feedback.",
    "plant": "Forward dynamics of the robot (1): qdd = M(q)^-1 (tau - C(q, qd) qd - g(q)).",
}

_ARG_DOC = {
    "q": "joint angles q [rad]",
    "qd": "joint velocities dq/dt [rad/s]",
    "t": "time t [s]",
    "theta_hat": "estimated base parameters theta_hat",
    "theta": "true base parameters theta (for V and Vdot)",
    "tau": "joint torques tau [N m]",
    "pi": "standard inertial parameters of the plant (4 per link)",
    "theta_hat_dot": "adaptation law (55): d theta_hat / dt",
    "x": "task-space position x (tool point) [m]",
    "x_d": "desired position x_d (49), with weight factors",
    "x_d_nominal": "nominal desired position x_c + x_v(t)",
    "w": "weight factors w_i (A.1)",
    "de_x": "regional error Delta epsilon_x (41)",
    "de_r": "regional error Delta epsilon_r (33)",
    "s": "sliding vector s = qd - qd_r",
    "qd_r": "reference joint velocity qd_r (53)",
    "V": "Lyapunov function V (58)",
    "Vdot": "right side of (59)",
    "r_active": "1.0 where the r-feedback term is non-zero, else 0.0",
    "x_active": "1.0 where the x-feedback term is non-zero, else 0.0",
    "det_B": "det(I_n - J_x^+ A J_x), the matrix inverted in (53)",
    "qdd": "joint accelerations d^2q/dt^2 [rad/s^2]",
    "gains": "controller gains k_p, alpha_x, alpha_r, K_s (diagonal), L_d (diagonal)",
    "x_meas": "measured x, points stacked (a hidden point's entries are not read, may be NaN)",
    "visible": "per feature point 1.0 visible, 0.0 hidden (no x-feedback, weight factor 0)",
    "r_meas": "measured r (no visibility flag: r-feedback must always exist)",
}

#: Inputs whose description gets the unit of the task variable (``TaskVariable.units``).
_TASK_UNIT_ARGS = {"x_meas": "x", "r_meas": "r"}

_ARG_ENTRY_NAMES = {
    "theta_hat": "theta_names",
    "theta": "theta_names",
    "pi": "pi_names",
    "gains": "gain_names",
}


# --------------------------------------------------------------------------------------------
# versions, templates, headers


def generator_version() -> str:
    """Version of the generator written into every file.

    ``regfb_codegen.__version__`` when importable, else the installed distribution's version
    (``importlib.metadata``), else ``"0.1.0"``.

    Returns
    -------
    str
        The version string.
    """
    try:
        from regfb_codegen._version import __version__  # type: ignore[attr-defined]

        return str(__version__)
    except ImportError:
        pass
    try:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("regfb")
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    return "0.1.0"


def _templates_root() -> Any:
    """``regfb_codegen.templates`` when installed, else the repository's ``templates/``."""
    from importlib.resources import files

    try:
        root = files("regfb_codegen.templates")
        if root.joinpath("c_header.h.j2").is_file():
            return root
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "templates"


def template_env() -> Any:
    """The jinja2 environment of the code templates.

    Templates are read with :func:`importlib.resources.files` from the package
    ``regfb_codegen.templates`` (how they ship in the wheel) and, when the package is not
    installed, from the repository's top-level ``templates/`` folder.

    Returns
    -------
    jinja2.Environment
        Strict (undefined names are errors), no autoescaping, ``trim_blocks`` and
        ``lstrip_blocks`` on, trailing newline kept.
    """
    import jinja2

    root = _templates_root()

    def load(name: str) -> str | None:
        path = root.joinpath(name)
        return path.read_text(encoding="utf-8") if path.is_file() else None

    return jinja2.Environment(
        loader=jinja2.FunctionLoader(load),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _header_lines(spec_name: str, sha256: str, version: str) -> list[str]:
    return [
        f'Generated by regfb_codegen {version} from spec "{spec_name}"',
        f"(spec sha256 {sha256 or 'unknown'}).",
        "Do not edit: regenerate with `regfb generate`.",
    ]


def _comment_c(lines: Sequence[str]) -> str:
    """A ``/* */`` block of ``lines``, each escaped with :func:`regfb_codegen.core.escape.c_comment`."""
    body = [c_comment(line) for line in lines]
    return "/*\n" + "".join(f" * {line}".rstrip() + "\n" for line in body) + " */"


def _comment_hash(lines: Sequence[str]) -> str:
    """``#`` comment lines (Python, Make, CMake, .gitignore), each escaped with
    :func:`regfb_codegen.core.escape.hash_comment`."""
    return "\n".join(f"# {hash_comment(line)}" for line in lines)


# --------------------------------------------------------------------------------------------
# functions


def prepare_function(f: Any, name: str) -> Any:
    """The SX function ``f`` renamed to ``name``, with dense inputs and outputs.

    Parameters
    ----------
    f : casadi.Function
        An SX function.
    name : str
        New name (the name of the C symbol CasADi generates).

    Returns
    -------
    casadi.Function
        Same inputs/outputs (names, shapes) and the same operations; structurally zero entries
        become explicit inputs (ignored) and outputs (``0``), so every argument is a dense
        column-major array.
    """
    import casadi

    if not f.is_a("SXFunction"):
        raise GenerationError(f"function {f.name()!r} is not an SX function ({f.class_name()})")
    dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and all(
        f.sparsity_out(i).is_dense() for i in range(f.n_out())
    )
    if dense:
        args = f.sx_in()
        outs = f.call(args)
    else:
        args = [casadi.SX.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
        projected = [
            casadi.project(a, f.sparsity_in(i)) if not f.sparsity_in(i).is_dense() else a
            for i, a in enumerate(args)
        ]
        outs = [casadi.densify(o) for o in f.call(projected)]
    return casadi.Function(name, args, outs, f.name_in(), f.name_out())


@dataclass(frozen=True)
class _Arg:
    """One input or output of a generated function, with everything the templates print."""

    name: str
    rows: int
    cols: int
    is_input: bool
    description: str
    entries: tuple[str, ...] = ()

    @property
    def numel(self) -> int:
        return self.rows * self.cols

    @property
    def scalar(self) -> bool:
        return self.numel == 1

    @property
    def shape(self) -> str:
        if self.scalar:
            return "scalar"
        if self.cols == 1 or self.rows == 1:
            return f"{self.numel}"
        return f"{self.rows} x {self.cols}, column-major"

    def c_param(self, real: str = "double") -> str:
        if self.is_input:
            return (
                f"{real} {self.name}" if self.scalar else f"const {real} {self.name}[{self.numel}]"
            )
        return f"{real} {self.name}[{self.numel}]"

    def c_label(self) -> str:
        return self.name if (self.scalar and self.is_input) else f"{self.name}[{self.numel}]"

    def py_type(self) -> str:
        if self.scalar:
            return "float"
        kind = "sequence" if self.is_input else "list"
        extra = "" if (self.cols == 1 or self.rows == 1) else f" ({self.shape})"
        return f"{kind} of {self.numel} float{extra}"


@dataclass
class _Func:
    name: str
    prefix: str
    function: Any  # prepared casadi.Function (dense, named <prefix>_core_<name>)
    description: str
    inputs: list[_Arg]
    outputs: list[_Arg]

    @property
    def c_name(self) -> str:
        return f"{self.prefix}_{self.name}"

    @property
    def core_name(self) -> str:
        return f"{self.prefix}_core_{self.name}"

    @property
    def macro(self) -> str:
        return self.c_name.upper()

    @property
    def ios(self) -> list[dict[str, Any]]:
        return [
            {"macro": f"{self.macro}_{a.name.upper()}_SIZE", "numel": a.numel}
            for a in self.inputs + self.outputs
        ]

    def sizes(self) -> dict[str, int]:
        """``{"sz_w": n}``: the reals of the core's local work array (CasADi's ``f.sz_w()``,
        the registers of its virtual machine, whose indices the core keeps; at least 1)."""
        return {"sz_w": max(int(self.function.sz_w()), 1)}

    # C ------------------------------------------------------------------------------------
    @property
    def real(self) -> str:
        return f"{self.prefix}_real"

    def c_params(self) -> str:
        params = [a.c_param(self.real) for a in self.inputs + self.outputs]
        one_line = ", ".join(params)
        if len(one_line) + len(self.c_name) < 90:
            return one_line
        return "\n    " + ",\n    ".join(params)

    def c_doc(self) -> str:
        width = max(len(a.c_label()) for a in self.inputs + self.outputs) + 2
        sz = self.sizes()
        lines = textwrap.wrap(f"{self.c_name}: {self.description}", 96) + [""]
        for title, args in (
            ("Inputs (read only):", self.inputs),
            ("Outputs (written):", self.outputs),
        ):
            lines.append(title)
            for a in args:
                text = a.description + (
                    "" if a.shape in ("scalar", f"{a.numel}") else f" ({a.shape})"
                )
                lines.append(f"  {a.c_label().ljust(width)}{text}")
                for k, entry in enumerate(a.entries):
                    lines.append(f"  {''.ljust(width)}  [{k}] {entry}")
        lines += [
            "",
            "Returns 0 (it cannot fail).",
            f"Work memory: {sz['sz_w']} {self.real} on the stack (in {self.core_name}), no heap.",
        ]
        return _comment_c(lines).replace("/*\n", "/**\n", 1)

    def core_args(self) -> str:
        """Arguments of the call to the core: scalar inputs by address, arrays as they are."""
        return ", ".join(
            f"&{a.name}" if (a.scalar and a.is_input) else a.name
            for a in self.inputs + self.outputs
        )

    # Python -------------------------------------------------------------------------------
    def py_params(self) -> str:
        return ", ".join(a.name for a in self.inputs)

    def py_docstring(self) -> str:
        lines = [self.description, "", "Parameters", "----------"]
        for a in self.inputs:
            lines += [f"{a.name} : {a.py_type()}", f"    {_sentence(a.description)}"]
            lines += [f"    [{k}] {e}" for k, e in enumerate(a.entries)]
        lines += ["", "Returns", "-------"]
        for a in self.outputs:
            lines += [f"{a.name} : {a.py_type()}", f"    {_sentence(a.description)}"]
            lines += [f"    [{k}] {e}" for k, e in enumerate(a.entries)]
        return "\n".join(lines)

    def signature(self) -> tuple:
        return (
            tuple((a.name, a.rows, a.cols) for a in self.inputs),
            tuple((a.name, a.rows, a.cols) for a in self.outputs),
        )

    def ct_body(self) -> list[str]:
        lines = [f"{a.name}_ = _A{max(a.numel, 1)}()" for a in self.outputs]
        args = []
        for a in self.inputs:
            where = f'"{self.name}", "{a.name}"'
            if a.scalar:
                args.append(f"_real({a.name}, {where})")
            else:
                matrix = f", {(a.rows, a.cols)!r}" if a.rows > 1 and a.cols > 1 else ""
                args.append(f"_A{a.numel}(*_reals({a.name}, {a.numel}, {where}{matrix}))")
        args += [f"{a.name}_" for a in self.outputs]
        call = f"status_ = self._{self.name}({', '.join(args)})"
        if len(call) > 80:
            call = f"status_ = self._{self.name}(\n" + "".join(f"    {a},\n" for a in args) + ")"
        lines += call.split("\n")
        lines += [
            "if status_:",
            f'    raise RuntimeError(f"{self.c_name} returned status {{status_}}")',
        ]
        results = [f"{a.name}_[0]" if a.scalar else f"{a.name}_[:]" for a in self.outputs]
        tail = "," if len(results) == 1 else ""
        lines.append(f"return ({', '.join(results)}{tail})")
        return lines


def _sentence(text: str) -> str:
    text = text.strip()
    return text if (not text or text.endswith(".")) else text + "."


def _indent_docstring(doc: str, indent: str) -> str:
    from regfb_codegen.emit.pyemit import _format_docstring

    return "\n".join(_format_docstring(doc, indent))


def _py_literal(value: Any) -> str:
    """Deterministic Python literal (floats with repr, tuples, dicts in insertion order)."""
    if isinstance(value, str):
        return py_string(value)
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(value)
    if isinstance(value, float):
        return (
            repr(value)
            if value == value and abs(value) != float("inf")
            else f"float({str(value)!r})"
        )
    if isinstance(value, tuple | list):
        inner = ", ".join(_py_literal(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, Mapping):
        return (
            "{" + ", ".join(f"{_py_literal(k)}: {_py_literal(v)}" for k, v in value.items()) + "}"
        )
    raise TypeError(f"no literal for {type(value).__name__}")


def _py_block_dict(d: Mapping[str, Any]) -> str:
    """A dict literal with one key per line (stable, readable diffs)."""
    if not d:
        return "{}"
    return "{\n" + "".join(f"    {_py_literal(k)}: {_py_literal(v)},\n" for k, v in d.items()) + "}"


def _c_double(value: float) -> str:
    v = float(value)
    if v != v or abs(v) == float("inf"):
        raise GenerationError(f"cannot write the non-finite value {v} as a C constant")
    return repr(v)


# --------------------------------------------------------------------------------------------
# firmware structs: one description drives the C declaration, the layout documented in the
# header and the ctypes Structure of the binding


#: C type, ctypes type and size of the integer kinds of a firmware struct member.
_INT_KINDS = {"int32": ("int32_t", "_ct.c_int32", 4), "uint32": ("uint32_t", "_ct.c_uint32", 4),
              "uint64": ("uint64_t", "_ct.c_uint64", 8)}


@dataclass(frozen=True)
class _Field:
    """One member of a firmware struct: ``real`` (``P_real``), ``int32``, ``uint32`` or
    ``uint64`` entries."""

    name: str
    kind: str  # "real" | "int32" | "uint32" | "uint64"
    count: int  # 0: a scalar member, else an array of count entries
    count_macro: str  # the C macro of count ("" for a scalar)
    doc: tuple[str, ...]  # comment lines

    def c_decl(self, real: str) -> str:
        ctype = real if self.kind == "real" else _INT_KINDS[self.kind][0]
        return f"{ctype} {self.name}" + (f"[{self.count_macro}];" if self.count else ";")

    def ctypes_type(self) -> str:
        base = "_D" if self.kind == "real" else _INT_KINDS[self.kind][1]
        return f"{base} * {self.count}" if self.count else base


def _layout(fields: Sequence[_Field], real_size: int) -> tuple[list[tuple[str, int]], int]:
    """Offsets and size of a struct on an ABI with natural alignment (each member aligned to the
    size of its scalar type: x86-64, AArch64 and ARM AAPCS, where double and uint64_t are
    8-aligned)."""
    offset, align_max, out = 0, 1, []
    for f in fields:
        size = real_size if f.kind == "real" else _INT_KINDS[f.kind][2]
        offset = (offset + size - 1) // size * size
        out.append((f.name, offset))
        offset += size * max(f.count, 1)
        align_max = max(align_max, size)
    return out, (offset + align_max - 1) // align_max * align_max


def _struct_context(name: str, fields: Sequence[_Field], real: str) -> dict[str, Any]:
    decls = [f.c_decl(real) for f in fields]
    width = max(len(d) for d in decls) + 1
    lines: list[str] = []
    for f, d in zip(fields, decls, strict=True):
        doc = [c_comment(t) for t in f.doc]
        if len(doc) == 1 and width + len(doc[0]) + 10 <= 100:
            lines.append(f"{d.ljust(width)}/* {doc[0]} */")
        else:
            lines.append("/* " + doc[0] + ("" if len(doc) > 1 else " */"))
            lines += [" * " + t for t in doc[1:-1]]
            if len(doc) > 1:
                lines.append(" * " + doc[-1] + " */")
            lines.append(d)
    layout = []
    for label, size in (("double", 8), ("float", 4)):
        offs, total = _layout(fields, size)
        layout.append(f"{label} build: " + ", ".join(f"{n} @{o}" for n, o in offs)
                      + f"; sizeof {total}")
    return {"name": name, "lines": lines, "layout": layout,
            "ctypes_fields": [(f.name, f.ctypes_type()) for f in fields]}


# --------------------------------------------------------------------------------------------
# the renderer


class _Renderer:
    """Everything rendered from one model; parts are computed lazily and cached."""

    def __init__(self, model: Any) -> None:
        self.model = model
        spec = model.spec
        self.spec_name = str(spec.name)
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.\-]*", self.spec_name):
            raise GenerationError(f"spec name {self.spec_name!r} cannot name a folder")
        self.spec_sha256 = str(getattr(spec, "sha256", "") or "")
        self.prefix = str(spec.codegen.prefix)
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", self.prefix):
            raise GenerationError(f"codegen.prefix {self.prefix!r} is not a usable C identifier")
        problem = prefix_problem(self.prefix)
        if problem:
            raise GenerationError(f"codegen.prefix {self.prefix!r} {problem}")
        self.P = self.prefix.upper()
        self.version = generator_version()
        self.header = _header_lines(self.spec_name, self.spec_sha256, self.version)
        self.descriptions: Mapping[str, str] = getattr(model, "descriptions", None) or {}

    # -- functions --------------------------------------------------------------------------
    @cached_property
    def functions(self) -> list[_Func]:
        from regfb_codegen.emit.pyemit import check_identifier

        funcs = self.model.functions
        missing = [n for n in GENERATED_FUNCTIONS if n not in funcs]
        if missing:
            raise GenerationError(f"the model has no function(s) {', '.join(missing)}")
        result = []
        for name in generated_names(funcs, gains_mode(self.model)):
            f = funcs[name]
            prepared = prepare_function(f, f"{self.prefix}_core_{name}")
            args = []
            for is_input, names in ((True, f.name_in()), (False, f.name_out())):
                for i, arg in enumerate(names):
                    what = f"function {name!r} {'input' if is_input else 'output'}"
                    check_identifier(arg, what)
                    if arg in _C_KEYWORDS or arg in ("self", "main", "printf"):
                        raise GenerationError(f"{what}: {arg!r} is reserved in generated code")
                    rows = f.size1_in(i) if is_input else f.size1_out(i)
                    cols = f.size2_in(i) if is_input else f.size2_out(i)
                    if rows * cols == 0:
                        raise GenerationError(f"{what} {arg!r} is empty ({rows} x {cols})")
                    args.append(
                        _Arg(
                            arg,
                            rows,
                            cols,
                            is_input,
                            self._describe(name, arg),
                            self._entries(arg, rows * cols),
                        )
                    )
            result.append(
                _Func(
                    name=name,
                    prefix=self.prefix,
                    function=prepared,
                    description=self.descriptions.get(
                        name, _FUNCTION_DOC.get(name, f"Function {name}.")
                    ),
                    inputs=[a for a in args if a.is_input],
                    outputs=[a for a in args if not a.is_input],
                )
            )
        return result

    def _describe(self, func: str, arg: str) -> str:
        text = self.descriptions.get(f"{func}.{arg}", _ARG_DOC.get(arg, arg))
        tv = getattr(self.model.spec, _TASK_UNIT_ARGS.get(arg, "-"), None)
        units = getattr(tv, "units", "") if tv is not None else ""
        return f"{text} [{units}]" if units and f"{func}.{arg}" not in self.descriptions else text

    def _entries(self, arg: str, numel: int) -> tuple[str, ...]:
        attr = _ARG_ENTRY_NAMES.get(arg)
        names = tuple(getattr(self.model, attr, ()) or ()) if attr else ()
        return tuple(str(n) for n in names) if len(names) == numel else ()

    def _dims(self) -> list[dict[str, Any]]:
        m = self.model
        table = [
            ("N_JOINTS", getattr(m, "n", None), "joints n"),
            ("N_X", getattr(m, "nx", None), "dimension of the task variable x"),
            ("N_R", getattr(m, "nr", None), "dimension of the task variable r"),
            ("N_FEATURES", getattr(m, "m", None), "feature points m"),
            ("N_THETA", len(getattr(m, "theta_names", ()) or ()) or None, "base parameters p"),
            ("N_PI", len(getattr(m, "pi_names", ()) or ()) or None, "standard inertial parameters"),
        ]
        return [
            {"macro": f"{self.P}_{k}", "value": int(v), "doc": doc}
            for k, v, doc in table
            if isinstance(v, int) and not isinstance(v, bool)
        ]

    # -- C ----------------------------------------------------------------------------------
    @property
    def real(self) -> str:
        """Default precision of the generated C: the spec's ``codegen.real`` (``double``)."""
        real = str(getattr(self.model.spec.codegen, "real", "double") or "double")
        if real not in ("double", "float"):
            raise GenerationError(f"codegen.real {real!r} is not 'double' or 'float'")
        return real

    @cached_property
    def core(self) -> tuple[bytes, bytes]:
        """``(P_core.c, P_core.h)`` printed by :func:`regfb_codegen.emit.cemit.emit`."""
        from regfb_codegen.emit.cemit import emit

        c_text, h_text = emit(
            {f.core_name: f.function for f in self.functions},
            prefix=self.prefix,
            header_name=f"{self.prefix}_core.h",
            head_comment=_comment_c(self.header),
            real=self.real,
            descriptions={f.core_name: f.description for f in self.functions},
        )
        return c_text.encode("utf-8"), h_text.encode("utf-8")

    def _c_real(self, value: float) -> str:
        """A finite constant as ``P_REAL_C(double, float)`` (see :mod:`regfb_codegen.emit.cemit`)."""
        from regfb_codegen.emit.cemit import real_literal

        return real_literal(float(_c_double(value)), self.prefix)

    def _c_context(self) -> dict[str, Any]:
        funcs = []
        for f in self.functions:
            funcs.append(
                {
                    "name": f.name,
                    "c_name": f.c_name,
                    "core_name": f.core_name,
                    "macro": f.macro,
                    "ios": f.ios,
                    "c_doc": f.c_doc(),
                    "c_params": f.c_params(),
                    "core_args": f.core_args(),
                    **f.sizes(),
                }
            )
        theta0 = tuple(getattr(self.model, "theta_hat0", ()) or ())
        return {
            "header_c": _comment_c(self.header),
            "header_sh": _comment_hash(self.header),
            "prefix": self.prefix,
            "P": self.P,
            "guard": f"{self.P}_H_INCLUDED",
            "spec_name": self.spec_name,
            "spec_name_c": c_string(self.spec_name),
            "spec_sha256": self.spec_sha256,
            "spec_sha256_c": c_string(self.spec_sha256),
            "version": self.version,
            "version_c": c_string(self.version),
            "real": f"{self.prefix}_real",
            "default_real": self.real,
            "dims": self._dims(),
            "theta_hat0": ", ".join(self._c_real(v) for v in theta0),
            "functions": funcs,
            "ex": self._example(),
            "fw": self._firmware() if self.is_regfb_model else {},
            "regfb_model": self.is_regfb_model,
        }

    @cached_property
    def _vector_sets(self) -> list[Any]:
        from regfb_codegen.emit.vectors import golden_vectors

        return golden_vectors(self.model, [f.name for f in self.functions])

    @cached_property
    def _step_vectors(self) -> dict[str, Any]:
        from regfb_codegen.emit.vectors import step_sequence

        spec = self.model.spec
        st = step_sequence(self.model, FIRMWARE_STEP_VECTORS, spec.simulation.rate_hz,
                           getattr(spec.codegen, "integrator", "euler"))
        for key, values in st.items():  # a NaN would be written as `nan`: C that does not build
            a = np.asarray(values)
            if a.dtype.kind == "f" and a.size and not np.all(np.isfinite(a)):
                rows = ~np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=1)
                step = int(np.flatnonzero(rows)[0])
                raise SpecError(
                    f"the controller is not finite along the {a.shape[0]} firmware test steps "
                    f"from simulation.q0 ({key} at step {step}): the orders, gains or region "
                    "sizes overflow double precision",
                    file=getattr(spec, "file", None),
                )
        return st

    def _fw_function(self, name: str) -> _Func:
        return next(f for f in self.functions if f.name == name)

    def _fw_call(self, name: str) -> str:
        """The call of the pure function ``name`` in ``<prefix>_step`` (firmware template)."""
        f = self._fw_function(name)
        where = {"q": "in->q", "qd": "in->qd", "t": "t", "theta_hat": "state->theta_hat",
                 "gains": "state->gains", "x_meas": "in->x_meas", "r_meas": "in->r_meas",
                 "visible": "visible", "tau": "tau", "theta_hat_dot": "theta_hat_dot"}
        args = [where[a.name] + ("[0]" if a.name == "visible" and a.scalar else "")
                for a in f.inputs + f.outputs]
        return f"{f.c_name}({', '.join(args)})"

    @property
    def _has_r_meas(self) -> bool:
        return "r_meas" in self.model.functions["controller_measured"].name_in()

    def _fw_structs(self) -> dict[str, dict[str, Any]]:
        """The structs of ``<prefix>_fw.h``: C declarations, documented layout, ctypes fields."""
        m, P, real = self.model, self.P, f"{self.prefix}_real"
        spec = m.spec
        runtime = getattr(spec.codegen, "gains", "constant") == "runtime"
        gains = _Field("gains", "real", len(m.gain_names), f"{P}_N_GAINS",
                       (f"k_p, alpha_x, alpha_r, K_s[], L_d[] (see {P}_N_GAINS)",))
        theta_doc = ("initial estimate theta_hat(0) of the base parameters:",
                     *[f"  [{k}] {t}" for k, t in enumerate(m.theta_names)])
        params = [_Field("theta_hat0", "real", m.p, f"{P}_N_THETA", theta_doc),
                  _Field("period", "real", 0, "", (
                      f"control period T [s]: {P}_PERIOD_MIN <= T <= {P}_PERIOD_MAX, and",
                      f"  T <= {P}_TRAJECTORY_PERIOD"))]
        params += [gains] if runtime else []
        xu, ru = spec.x.units or "image units", spec.r.units or "image units"
        d = m.nx // m.m
        x_where = ("(one feature point)" if m.m == 1 else
                   f"feature point i in entries {d}i .. {d}i + {d - 1}")
        inputs = [
            _Field("q", "real", m.n, f"{P}_N_JOINTS", ("joint angles [rad]",)),
            _Field("qd", "real", m.n, f"{P}_N_JOINTS", ("joint velocities [rad/s]",)),
            _Field("measured", "int32", 0, "", (
                "0 (the default of a zero-initialised struct): the controller uses the model's",
                "  prediction x(q)" + (", r(q)" if self._has_r_meas else "")
                + " from q and reads none of the fields below;",
                "1: it uses x_meas and visible" + (" and r_meas" if self._has_r_meas else "")
                + f" ({self._fw_function('controller_measured').c_name});",
                "any other value: step returns -2 and changes nothing.")),
            _Field("visible", "int32", m.m, f"{P}_N_FEATURES", (
                "per feature point, read when measured = 1: 1 visible, 0 not visible (its",
                "  x-feedback and weight factor are zero, its x_meas entries are not read and",
                "  may be NaN); any other value: step returns -2 and changes nothing.")),
            _Field("x_meas", "real", m.nx, f"{P}_N_X", (
                f"measured x [{xu}] {x_where}, read when measured = 1",)),
        ]
        if self._has_r_meas:
            inputs.append(_Field("r_meas", "real", m.nr, f"{P}_N_R", (
                f"measured r [{ru}], read when measured = 1 (r has no visibility flag:",
                "  the reaching feedback must always exist)")))
        limits = spec.robot.torque_limits is not None
        outputs = [
            _Field("tau", "real", m.n, f"{P}_N_JOINTS", (
                "joint torques to apply until the next step [N m]"
                + (", each within +-its limit;" if limits else ";"),
                f"  the safe torque 0 on {P}_E_INPUT, {P}_E_OUTPUT and {P}_E_STATE")),
            _Field("theta_hat", "real", m.p, f"{P}_N_THETA",
                   ("theta_hat after this step's update (unchanged on a refused step)",)),
            _Field("saturated", "int32", m.n, f"{P}_N_JOINTS", (
                (f"per joint: 1 if tau was clamped to +-{P}_TORQUE_LIMITS this step, else 0"
                 if limits else "per joint: 1 if tau was clamped to its limit, else 0; always 0"),
                *(() if limits else ("  here: the spec declares no robot.torque_limits",)))),
        ]
        state = [
            _Field("theta_hat", "real", m.p, f"{P}_N_THETA", ("current estimate theta_hat_k",)),
            _Field("theta_hat_dot_prev", "real", m.p, f"{P}_N_THETA",
                   ("d theta_hat/dt of the previous step",)),
            _Field("period", "real", 0, "", ("T [s]",)),
            _Field("steps", "uint64", 0, "", (
                "k, steps taken since init (refused steps do not count)",)),
            _Field("phase_frac", "uint64", 0, "", (
                "the time of the next step: t = (phase_steps + phase_frac 2^-64) T, which is",
                "  k T modulo the trajectory period (see below)")),
            _Field("period_frac", "uint64", 0, "", (
                "the trajectory period in control periods: P / T = period_steps +",
                "  period_frac 2^-64 (rounded down), set by init")),
            _Field("phase_steps", "uint32", 0, "", ("whole control periods of t (above)",)),
            _Field("period_steps", "uint32", 0, "", ("whole control periods of P / T (above)",)),
            _Field("has_prev", "uint32", 0, "", (
                "1 if theta_hat_dot_prev holds the previous step's value",)),
            _Field("ready", "uint32", 0, "", (
                f"{P}_STATE_READY after a successful init, else not usable",)),
        ]
        state += [_Field("gains", "real", len(m.gain_names), f"{P}_N_GAINS",
                         ("copy of params.gains",))] if runtime else []
        return {k: _struct_context(f"{self.prefix}_{k}", v, real)
                for k, v in (("params", params), ("inputs", inputs), ("outputs", outputs),
                             ("state", state))}

    def _firmware(self) -> dict[str, Any]:
        """Context of the firmware interface, the golden-vector tests and the example loop."""
        model = self.model
        spec = model.spec
        cg = spec.codegen
        sim = spec.simulation
        runtime = getattr(cg, "gains", "constant") == "runtime"
        period = 1.0 / sim.rate_hz
        traj_period = spec.features[0].trajectory.period
        checks = dict(getattr(sim, "checks", ()) or ())
        sets = []
        for vs in self._vector_sets:
            f = next(x for x in self.functions if x.name == vs.function)
            fname = vs.function
            ins = [{"name": n, "size": a.shape[1], "array": f"{self.prefix}_vec_{fname}_in_{n}"}
                   for n, a in vs.inputs]
            outs = [{"name": n, "size": a.shape[1], "array": f"{self.prefix}_vec_{fname}_out_{n}",
                     "scale": f"{self.prefix}_vec_{fname}_scale_{n}",
                     "flag": n in ("r_active", "x_active")} for n, a in vs.outputs]
            args = [f"in_{a.name}[0]" if a.scalar else f"in_{a.name}" for a in f.inputs]
            args += [f"out_{a.name}" for a in f.outputs]
            sets.append({"function": fname, "c_name": f.c_name, "count": vs.count,
                         "exact_only": f"{self.prefix}_vec_{fname}_exact_only",
                         "count_macro": f"{self.P}_VEC_{fname.upper()}_COUNT",
                         "inputs": ins, "outputs": outs, "call_args": ", ".join(args)})
        from fractions import Fraction

        lo, hi = FIRMWARE_PERIOD_RANGE
        frac = Fraction(float(traj_period))  # the trajectory period as Mp 2^Ep, exactly
        mant, den = frac.numerator, frac.denominator
        exp2 = -(den.bit_length() - 1)
        if den != 2 ** -exp2 or mant >= 2 ** 53:
            raise GenerationError(f"trajectory period {traj_period!r} is not a finite double")
        limits = spec.robot.torque_limits
        return {
            "status": [{"macro": f"{self.P}_{name}", "value": value, "doc": doc,
                        "lines": textwrap.wrap(f"{value:<3d} {self.P}_{name}: {doc}", 92,
                                               subsequent_indent="      ")}
                       for name, value, doc in FIRMWARE_STATUS],
            "period_min": self._c_real(lo),
            "period_max": self._c_real(hi),
            "period_min_doc": repr(lo),
            "period_max_doc": repr(hi),
            "traj_period": self._c_real(traj_period),
            "traj_period_doc": repr(float(traj_period)),
            "traj_mant": f"UINT64_C({mant})",
            "traj_mant_bits": mant.bit_length(),
            "traj_exp2": exp2,
            "torque_limits": (", ".join(self._c_real(v) for v in limits)
                              if limits is not None else None),
            "torque_limits_doc": (", ".join(repr(float(v)) for v in limits)
                                  if limits is not None else None),
            "feature_entries": model.nx // model.m,
            "runtime": runtime,
            "structs": self._fw_structs(),
            "predicted_call": self._fw_call("controller_tunable" if runtime else "controller"),
            "measured_call": self._fw_call("controller_measured_tunable" if runtime
                                           else "controller_measured"),
            "measured_c_name": self._fw_function("controller_measured_tunable" if runtime
                                                 else "controller_measured").c_name,
            "has_r_meas": self._has_r_meas,
            "x_units": c_comment(spec.x.units or "image units"),
            "feature_dim": model.nx // model.m,
            "integrator": getattr(cg, "integrator", "euler"),
            "integrator_doc": "theta_hat += T/2 (dtheta_k + dtheta_{k-1}), Euler at the first step"
            if getattr(cg, "integrator", "euler") == "trapezoidal" else "theta_hat += T dtheta_k",
            "rate_hz": _c_double(sim.rate_hz),
            "period": self._c_real(period),
            "gain_names": [c_comment(str(g)) for g in model.gain_names],  # in a comment
            "gains": ", ".join(self._c_real(g) for g in model.gains),
            "theta_names": list(model.theta_names),
            "vector_sets": sets,
            "step_count": FIRMWARE_STEP_VECTORS,
            "tol_double": "1e-12",
            "tol_float": FLOAT_TOLERANCE,
            "tol_float_doc": FLOAT_TOLERANCE_DOC,
            "fenv_random": 100000,
            "t_max": _c_double(2.0 * traj_period),
            "pi_true": ", ".join(self._c_real(v) for v in model.pi_true),
            "theta_true": ", ".join(self._c_real(v) for v in model.theta_true),
            "q0": ", ".join(self._c_real(v) for v in sim.q0),
            "qd0": ", ".join(self._c_real(v) for v in sim.qd0),
            "substeps": 4,
            "duration": _c_double(sim.duration),
            "steps": int(round(sim.duration * sim.rate_hz)),
            "last_period_steps": int(round(traj_period * sim.rate_hz)),
            "tracking_tol": _c_double(checks.get("tracking_error_max_last_period", 1e-3)),
        }

    @cached_property
    def vectors_header(self) -> bytes:
        """``test/<prefix>_vectors.h``: the golden vectors as C arrays (double, round-trip)."""
        from regfb_codegen.emit.vectors import OVERFLOW_QD, c_array, c_int_array, overflow_expected

        P, pre = self.P, self.prefix
        parts = [_comment_c(self.header), f"#ifndef {P}_VECTORS_H\n#define {P}_VECTORS_H\n",
                 "/* Inputs and outputs of the symbolic model (CasADi, double precision). */\n"]
        for vs in self._vector_sets:
            fn = vs.function
            parts.append(f"#define {P}_VEC_{fn.upper()}_COUNT {vs.count}\n")
            for n, a in vs.inputs:
                parts.append(c_array(f"{pre}_vec_{fn}_in_{n}", a))
            flags = ", ".join(str(v) for v in vs.exact_only) or "0"
            parts.append(f"/* 1: state on a discontinuity of the law, compared in double only */\n"
                         f"static const unsigned char {pre}_vec_{fn}_exact_only[{max(vs.count, 1)}] = "
                         f"{{{flags}}};\n")
            for n, a in vs.outputs:
                parts.append(c_array(f"{pre}_vec_{fn}_out_{n}", a))
                finite = np.abs(a[np.isfinite(a)])
                scale = float(finite.max()) if finite.size else 1.0
                parts.append(f"static const double {pre}_vec_{fn}_scale_{n} = {scale!r};\n")
        st = self._step_vectors
        parts.append(f"#define {P}_VEC_STEP_COUNT {st['q'].shape[0]}\n")
        parts.append("/* step k: measured 0 = the model's prediction (x_meas, r_meas hold decoys, "
                     "visible the invalid 2), 1 = x_meas, visible (, r_meas) */\n")
        for key in ("measured", "visible", "saturated"):
            parts.append(c_int_array(f"{pre}_vec_step_{key}", st[key]))
        for key in ("q", "qd", "x_meas", *(["r_meas"] if "r_meas" in st else []), "tau",
                    "theta_hat"):
            parts.append(c_array(f"{pre}_vec_step_{key}", st[key]))
        for key in ("tau", "theta_hat"):
            scale = float(np.abs(st[key]).max())
            parts.append(f"static const double {pre}_vec_step_{key}_scale = {scale!r};\n")
        lr = self._long_run
        parts.append(f"/* Time of the firmware after k steps: k T modulo the trajectory period, exact "
                     f"(rational arithmetic), T of the double and of the float build; the symbolic "
                     f"controller's torque there at q, qd, theta(0) (regfb_codegen.emit.vectors."
                     f"long_run_times) */\n#define {P}_VEC_TIME_COUNT {lr['steps'].size}\n")
        parts.append(f"static const uint64_t {pre}_vec_time_steps[{lr['steps'].size}] = {{"
                     + ", ".join(f"UINT64_C({int(k)})" for k in lr["steps"]) + "};\n")
        for key in ("t_double", "t_float"):
            parts.append(c_array(f"{pre}_vec_time_{key}", lr[key].reshape(1, -1)))
        for key in ("tau_double", "tau_float", "q", "qd"):
            parts.append(c_array(f"{pre}_vec_time_{key}", np.atleast_2d(lr[key])))
        over = overflow_expected(self.model, lr["q"])
        parts.append(f"/* 1: at q above and qd = {OVERFLOW_QD['double']!r} (double) / "
                     f"{OVERFLOW_QD['float']!r} (float) in every joint the law's result is not "
                     f"finite (symbolic controller, regfb_codegen.emit.vectors.overflow_expected) */\n"
                     f"#define {P}_VEC_OVERFLOW_QD {P}_REAL_C({OVERFLOW_QD['double']!r}, "
                     f"{OVERFLOW_QD['float']!r}f)\n"
                     f"#define {P}_VEC_OVERFLOW_DOUBLE {int(over['double'])}\n"
                     f"#define {P}_VEC_OVERFLOW_FLOAT {int(over['float'])}\n")
        parts.append(f"#endif /* {P}_VECTORS_H */\n")
        return "\n".join(parts).encode("utf-8")

    @cached_property
    def _long_run(self) -> dict[str, Any]:
        from regfb_codegen.emit.vectors import long_run_times

        return long_run_times(self.model, FIRMWARE_TIME_STEPS, self.model.spec.simulation.rate_hz)

    def _example(self) -> dict[str, Any]:
        ctrl = next(f for f in self.functions if f.name == "controller")
        sim = getattr(self.model.spec, "simulation", None)
        known = {
            "q": tuple(getattr(sim, "q0", ()) or ()),
            "qd": tuple(getattr(sim, "qd0", ()) or ()),
            "theta_hat": tuple(getattr(self.model, "theta_hat0", ()) or ()),
        }
        decls = []
        for a in ctrl.inputs:
            values = known.get(a.name, ())
            if len(values) != a.numel:
                values = (0.0,) * a.numel
            text = ", ".join(self._c_real(v) for v in values)
            real = ctrl.real
            if a.scalar:
                decls.append(f"const {real} {a.name} = {text};")
            else:
                decls.append(f"const {real} {a.name}[{a.numel}] = {{{text}}};")
        for a in ctrl.outputs:
            decls.append(f"{ctrl.real} {a.name}[{a.numel}];")
        return {
            "c_name": ctrl.c_name,
            "decls": decls,
            "call_args": ", ".join(a.name for a in ctrl.inputs + ctrl.outputs),
            "outputs": [
                {"name": a.name, "macro": f"{ctrl.macro}_{a.name.upper()}_SIZE"}
                for a in ctrl.outputs
            ],
        }

    @cached_property
    def c_files(self) -> dict[str, bytes]:
        env = template_env()
        core_c, core_h = self.core
        ctx = self._c_context()
        files = {
            f"{self.prefix}.h": env.get_template("c_header.h.j2").render(ctx).encode("utf-8"),
            f"{self.prefix}.c": env.get_template("c_source.c.j2").render(ctx).encode("utf-8"),
            f"{self.prefix}_core.c": core_c,
            f"{self.prefix}_core.h": core_h,
            "example_main.c": env.get_template("example_main.c.j2").render(ctx).encode("utf-8"),
            "Makefile": env.get_template("Makefile.j2").render(ctx).encode("utf-8"),
        }
        if not self.is_regfb_model:
            return files
        files.update({
            "CMakeLists.txt": env.get_template("CMakeLists.txt.j2").render(ctx).encode("utf-8"),
            f"{self.prefix}_fw.h": env.get_template("c_firmware.h.j2").render(ctx).encode("utf-8"),
            f"{self.prefix}_fw.c": env.get_template("c_firmware.c.j2").render(ctx).encode("utf-8"),
            f"test/{self.prefix}_vectors.h": self.vectors_header,
            "test/test_checks.h": env.get_template("test_checks.h.j2").render(ctx).encode("utf-8"),
            "test/test_runner.c": env.get_template("test_runner.c.j2").render(ctx).encode("utf-8"),
            "test/test_fenv.c": env.get_template("test_fenv.c.j2").render(ctx).encode("utf-8"),
            "example/loop.c": env.get_template("example_loop.c.j2").render(ctx).encode("utf-8"),
            "cortex_m4/startup_cm4.c": env.get_template("cortex_m4/startup_cm4.c.j2")
            .render(ctx).encode("utf-8"),
            "cortex_m4/cm4_support.h": env.get_template("cortex_m4/cm4_support.h.j2")
            .render(ctx).encode("utf-8"),
            "cortex_m4/mps2_an386.ld": env.get_template("cortex_m4/mps2_an386.ld.j2")
            .render(ctx).encode("utf-8"),
            "cortex_m4/Makefile.cm4": env.get_template("cortex_m4/Makefile.cm4.j2")
            .render(ctx).encode("utf-8"),
        })
        return files

    @cached_property
    def sim_source(self) -> bytes:
        """``<prefix>_sim.c``: the sampled closed loop in C (``templates/c_sim.c.j2``), host-only.

        Not a file of the generated folder: :mod:`regfb_codegen.run.backends` compiles it into the
        ``c`` backend's shared library, where :func:`regfb_codegen.run.simulation.simulate` runs it
        in sampled mode.
        """
        return template_env().get_template("c_sim.c.j2").render(self._c_context()).encode("utf-8")

    @property
    def is_regfb_model(self) -> bool:
        """A model built by :func:`regfb_codegen.build` (it gets the firmware interface, the
        golden vectors and the bare-metal targets); stand-in models get the plain C and Python."""
        return all(n in self.model.functions for n in ("controller_tunable", "kinematics",
                                                        "desired"))

    # -- Python -----------------------------------------------------------------------------
    @cached_property
    def python_sources(self) -> dict[str, str]:
        from regfb_codegen.emit.pyemit import emit_function

        return {
            f.name: emit_function(f.function, f.name, docstring=f.py_docstring())
            for f in self.functions
        }

    def _py_common(self) -> dict[str, Any]:
        return {
            "header_py": _comment_hash(self.header),
            "spec_name": py_string(self.spec_name),
            "spec_sha256": py_string(self.spec_sha256),
            "version": py_string(self.version),
        }

    @cached_property
    def python_module(self) -> bytes:
        from regfb_codegen.emit.pyemit import RUNTIME

        names = [f.name for f in self.functions]
        doc = "\n".join(
            [
                f'Pure-Python evaluation of the regional feedback controller "{self.spec_name}".',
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
        m = self.model
        for const, attr in (("THETA_NAMES", "theta_names"), ("PI_NAMES", "pi_names")):
            v = tuple(getattr(m, attr, ()) or ())
            if v:
                constants.append((const, _py_literal(tuple(str(x) for x in v))))
        for const, attr in (("THETA_HAT0", "theta_hat0"), ("PI_TRUE", "pi_true")):
            v = tuple(getattr(m, attr, ()) or ())
            if v:
                constants.append((const, _py_literal(tuple(float(x) for x in v))))
        ctx = {
            **self._py_common(),
            "module_docstring": _indent_docstring(doc, ""),
            "runtime": RUNTIME.rstrip("\n"),
            "all_names": _py_literal_list(
                ["SPEC_NAME", "SPEC_SHA256", "GENERATOR_VERSION", "SIGNATURES", "InputError"]
                + [c for c, _ in constants]
                + names
            ),
            "signatures": _py_block_dict({f.name: f.signature() for f in self.functions}),
            "constants": constants,
            "functions_source": "\n\n".join(
                self.python_sources[n].rstrip("\n") + "\n" for n in names
            ).rstrip("\n"),
        }
        text = template_env().get_template("python_module.py.j2").render(ctx)
        return text.encode("utf-8")

    @cached_property
    def ctypes_module(self) -> bytes:
        from regfb_codegen.emit.pyemit import INPUT_CHECKS

        names = [f.name for f in self.functions]
        doc = "\n".join(
            [
                f'ctypes binding of lib{self.prefix}.so ("{self.spec_name}").',
                "",
                f"The functions have the calling convention of the pure-Python module ``{self.prefix}``",
                "(numbers for scalar inputs, flat column-major sequences otherwise; a tuple of",
                "floats / lists of floats as result) and check their arguments as it does",
                "(InputError, a ValueError and a TypeError). Only the standard library is needed.",
                "",
                "Module-level functions use a library loaded on first use (see",
                ":func:`find_library`); :func:`load` loads one from a given path. For speed, use",
                '``load().fast("controller")``: a :class:`FastCall` with preallocated buffers.',
            ]
        )
        funcs = []
        sizes = set()
        for f in self.functions:
            sizes.update(a.numel for a in f.inputs if not a.scalar)
            sizes.update(max(a.numel, 1) for a in f.outputs)
            funcs.append(
                {
                    "name": f.name,
                    "py_params": f.py_params(),
                    "py_docstring": _indent_docstring(f.py_docstring(), "    "),
                    "py_docstring_method": _indent_docstring(f.py_docstring(), "        "),
                    "ct_body": f.ct_body(),
                }
            )
        signatures = {
            f.name: (
                f.c_name,
                tuple((a.name, a.numel) for a in f.inputs),
                tuple((a.name, a.numel) for a in f.outputs),
            )
            for f in self.functions
        }
        fw: dict[str, Any] = {}
        fw_names: list[str] = []
        if self.is_regfb_model:
            m = self.model
            structs = self._fw_structs()
            fw = {
                "structs": [
                    {"cls": cls, "c_name": structs[key]["name"],
                     "fields": structs[key]["ctypes_fields"]}
                    for cls, key in (("Params", "params"), ("Inputs", "inputs"),
                                     ("Outputs", "outputs"), ("State", "state"))
                ],
                "prefix": self.prefix,
                "init": f"{self.prefix}_init",
                "step": f"{self.prefix}_step",
                "theta_hat0": _py_literal(tuple(float(v) for v in m.theta_hat0)),
                "period": repr(1.0 / float(m.spec.simulation.rate_hz)),
                "gains": _py_literal(tuple(float(g) for g in m.gains)),
                "runtime": getattr(m.spec.codegen, "gains", "constant") == "runtime",
                "has_r_meas": self._has_r_meas,
                "n_features": m.m,
            }
            doc += "\n".join([
                "",
                "",
                f"The firmware interface of ``{self.prefix}_fw.h`` (in the library when it is built with",
                f"``{self.prefix}_fw.c``, as the generated Makefile does): the ctypes Structures",
                ":class:`Params`, :class:`State`, :class:`Inputs`, :class:`Outputs` mirror its structs",
                "(double build), and ``Library.init`` / ``Library.step`` call it.",
            ])
            fw_names = ["Params", "State", "Inputs", "Outputs", "PERIOD", "GAINS", "THETA_HAT0"]
        ctx = {
            **self._py_common(),
            "module_docstring": _indent_docstring(doc, ""),
            "fw": fw,
            "all_names": _py_literal_list(
                [
                    "SPEC_NAME",
                    "SPEC_SHA256",
                    "GENERATOR_VERSION",
                    "LIBRARY_NAME",
                    "LIBRARY_ENV",
                    "SIGNATURES",
                    "InputError",
                    "FastCall",
                    "Library",
                    "find_library",
                    "load",
                ]
                + fw_names
                + names
            ),
            "library_name": py_string(f"lib{self.prefix}.so"),
            "library_env": py_string(f"{self.P}_LIBRARY"),
            "signatures": _py_block_dict(signatures),
            "array_sizes": sorted(sizes),
            "input_checks": INPUT_CHECKS.rstrip("\n"),
            "functions": funcs,
        }
        return template_env().get_template("python_ctypes.py.j2").render(ctx).encode("utf-8")

    # -- everything -------------------------------------------------------------------------
    def files(self) -> dict[str, bytes]:
        import casadi

        env = template_env()
        files = dict(self.c_files)
        files[f"{self.prefix}.py"] = self.python_module
        files[f"{self.prefix}_ctypes.py"] = self.ctypes_module
        files[".gitignore"] = (
            env.get_template("gitignore.j2")
            .render({"header_sh": _comment_hash(self.header)})
            .encode("utf-8")
        )
        manifest = {
            "generator": "regfb_codegen",
            "generator_version": self.version,
            "casadi_version": casadi.__version__,
            "spec_name": self.spec_name,
            "spec_sha256": self.spec_sha256,
            "prefix": self.prefix,
            "functions": {
                f.name: {
                    "c_symbol": f.c_name,
                    "inputs": [[a.name, a.rows, a.cols] for a in f.inputs],
                    "outputs": [[a.name, a.rows, a.cols] for a in f.outputs],
                }
                for f in self.functions
            },
            "files": {
                path: {"sha256": hashlib.sha256(data).hexdigest(), "size": len(data)}
                for path, data in sorted(files.items())
            },
        }
        manifest["environment"] = environment_record()  # recorded, not compared (provenance)
        if self.is_regfb_model:
            from regfb_codegen.emit.firmware_report import measure_controller

            manifest["cortex_m4"] = measure_controller(self.c_files, self.prefix)
        files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode(
            "utf-8"
        )
        return dict(sorted(files.items()))


def _py_literal_list(names: Sequence[str]) -> str:
    return "[\n" + "".join(f"    {py_string(n)},\n" for n in names) + "]"


# --------------------------------------------------------------------------------------------
# public API


def render(model: Any) -> dict[str, bytes]:
    """Render every generated file of ``model`` in memory.

    Parameters
    ----------
    model : Model
        A built model (:class:`regfb_codegen.model.Model` or an object with the same
        attributes: ``spec.name``, ``spec.sha256``, ``spec.codegen.prefix``, ``functions``).

    Returns
    -------
    dict of str to bytes
        Relative POSIX path -> file content, sorted by path. Pure and deterministic: the same
        model gives byte-identical content.

    Raises
    ------
    GenerationError
        When the model cannot be generated (missing function, unsupported operation, names
        that are not identifiers, ...).
    """
    return _Renderer(model).files()


def default_output_dir(model: Any) -> Path:
    """``generated/<spec name>`` relative to the current directory."""
    return Path("generated") / str(model.spec.name)


# --------------------------------------------------------------------------------------------
# the output folder: what regfb may write, replace and remove there (docs/output.md)

#: The file that marks a folder as generated by regfb (``"generator": "regfb_codegen"`` and a
#: ``"files"`` listing); it is written last.
MANIFEST = "manifest.json"
_GENERATOR = "regfb_codegen"
#: Largest ``manifest.json`` read when recognising a generated folder [bytes].
_MANIFEST_MAX_BYTES = 16 * 2**20
#: Largest file hashed to decide whether a stale generated file may be removed [bytes].
_HASH_MAX_BYTES = 256 * 2**20
#: How long a run waits for another ``regfb generate`` writing into the same parent folder [s].
_LOCK_TIMEOUT_S = 120.0
_TMP_FILE_SUFFIX = ".regfb-tmp"
_TMP_DIR_INFIX = ".regfb-new-"
_READ_CHUNK = 1 << 20
_OPEN_READ = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(
    os, "O_NOCTTY", 0
)


def _write_file(path: Path, data: bytes) -> None:
    """Write one file (a separate function so tests can make it fail).

    Test-only hook: ``REGFB_TEST_WRITE_DELAY=<seconds>`` sleeps after each file, so that a test
    can deliver a signal while a run is writing. It is not an interface.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0), 0o666)
    with open(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    delay = os.environ.get("REGFB_TEST_WRITE_DELAY")
    if delay:
        try:
            time.sleep(float(delay))
        except ValueError:
            pass


def _kind(mode: int) -> str:
    """What a ``st_mode`` is, in words."""
    for test, name in (
        (stat.S_ISREG, "regular file"),
        (stat.S_ISDIR, "folder"),
        (stat.S_ISLNK, "symlink"),
        (stat.S_ISFIFO, "FIFO"),
        (stat.S_ISSOCK, "socket"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
    ):
        if test(mode):
            return name
    return "special file"


def _lstat(path: Path) -> os.stat_result | None:
    """``os.lstat``, or None when nothing is there (also when a parent is not a folder)."""
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def _read_regular(path: Path, limit: int) -> bytes | None:
    """At most ``limit + 1`` bytes of ``path`` if it is a regular file (never follows a symlink,
    never blocks on a FIFO or device), else None."""
    try:
        fd = os.open(path, _OPEN_READ)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        chunks, n = [], 0
        while n <= limit:
            chunk = os.read(fd, min(_READ_CHUNK, limit + 1 - n))
            if not chunk:
                break
            chunks.append(chunk)
            n += len(chunk)
        return b"".join(chunks)
    except OSError:
        return None
    finally:
        os.close(fd)


def _same_content(path: Path, data: bytes) -> bool:
    """Whether ``path`` is a regular file holding exactly ``data`` (size compared first)."""
    st = _lstat(path)
    if st is None or not stat.S_ISREG(st.st_mode) or st.st_size != len(data):
        return False
    return _read_regular(path, len(data)) == data


def _safe_rel(rel: Any) -> bool:
    """Whether ``rel`` is a relative POSIX path that stays inside its folder lexically."""
    if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel or rel.startswith("/"):
        return False
    return all(part not in ("", ".", "..") for part in rel.split("/"))


def _parents_are_folders(target: Path, rel: str) -> tuple[bool, str | None]:
    """(every existing parent of ``target/rel`` inside ``target`` is a real folder, the first
    missing parent relative to ``target`` or None)."""
    parts = rel.split("/")
    for i in range(1, len(parts)):
        sub = "/".join(parts[:i])
        st = _lstat(target / sub)
        if st is None:
            return True, sub
        if not stat.S_ISDIR(st.st_mode):
            return False, sub
    return True, None


@dataclass
class _Listed:
    sha256: str | None
    size: int | None


def _read_manifest(folder: Path) -> tuple[str, dict[str, _Listed], str]:
    """Recognise ``folder``: (``"absent"`` | ``"regfb"`` | ``"foreign"``, the files the manifest
    lists, why it is foreign). Extra keys are ignored.

    Raises
    ------
    OutputRefused
        When a regfb manifest lists a path that is not a relative path inside the folder.
    """
    path = folder / MANIFEST
    st = _lstat(path)
    if st is None:
        return "absent", {}, f"no {MANIFEST}"
    if not stat.S_ISREG(st.st_mode):
        return "foreign", {}, f"its {MANIFEST} is a {_kind(st.st_mode)}"
    raw = _read_regular(path, _MANIFEST_MAX_BYTES)
    if raw is None or len(raw) > _MANIFEST_MAX_BYTES:
        return "foreign", {}, f"its {MANIFEST} is unreadable or larger than {_MANIFEST_MAX_BYTES} bytes"
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return "foreign", {}, f"its {MANIFEST} is not JSON"
    if not isinstance(doc, dict) or doc.get("generator") != _GENERATOR:
        return "foreign", {}, f'its {MANIFEST} has no "generator": "{_GENERATOR}"'
    files = doc.get("files")
    if isinstance(files, dict):
        items = list(files.items())
    elif isinstance(files, list):
        items = [(rel, None) for rel in files]
    else:
        return "foreign", {}, f'its {MANIFEST} has no "files" listing'
    listed: dict[str, _Listed] = {}
    for rel, info in items:
        if not _safe_rel(rel):
            raise OutputRefused(
                f"{path}: \"files\" lists {rel!r}, which is not a relative path inside the "
                "folder; refusing to trust this manifest"
            )
        info = info if isinstance(info, dict) else {}
        sha, size = info.get("sha256"), info.get("size")
        listed[rel] = _Listed(
            sha if isinstance(sha, str) else None,
            size if isinstance(size, int) and not isinstance(size, bool) and size >= 0 else None,
        )
    listed.pop(MANIFEST, None)
    return "regfb", listed, ""


def _protected_folders() -> dict[Path, str]:
    """Folders ``force`` never writes into: the current folder, the home folder, their parents."""
    found: dict[Path, str] = {}
    try:
        cwd = Path(os.path.realpath(os.getcwd()))
    except OSError:
        cwd = None
    if cwd is not None:
        found[cwd] = "the current folder"
        for p in cwd.parents:
            found.setdefault(p, "a parent of the current folder")
    home = os.path.expanduser("~")
    if home and home != "~":
        h = Path(os.path.realpath(home))
        found.setdefault(h, "the home folder")
        for p in h.parents:
            found.setdefault(p, "a parent of the home folder")
    return found


def _resolve_output(out: Path, force: bool) -> Path:
    """The real folder that ``out`` names: a symlink is followed (the same rules then apply to
    its target; the link itself is never replaced); a file, a dangling symlink and, with
    ``force``, a protected folder are refused."""
    path = Path(os.path.abspath(out))
    try:
        st = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        st = None
    except OSError as exc:
        raise OutputRefused(f"{out}: cannot inspect the output folder: {exc.strerror}") from None
    real = Path(os.path.realpath(path))
    if st is not None and stat.S_ISLNK(st.st_mode):
        try:
            target_st = os.stat(path)
        except FileNotFoundError:
            raise OutputRefused(
                f"{out} is a symlink to {os.readlink(path)!s}, which does not exist; give an "
                "existing folder or a new path"
            ) from None
        except OSError as exc:
            raise OutputRefused(
                f"{out} is a symlink that cannot be followed ({exc.strerror})"
            ) from None
        if not stat.S_ISDIR(target_st.st_mode):
            raise OutputRefused(f"{out} is a symlink to {real}, which is not a folder")
    elif st is not None and not stat.S_ISDIR(st.st_mode):
        raise OutputRefused(f"{out} exists and is a {_kind(st.st_mode)}, not a folder")
    elif st is None:
        ancestor = real.parent
        while _lstat(ancestor) is None and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        try:
            ancestor_mode = os.stat(ancestor).st_mode
        except OSError as exc:
            raise OutputRefused(f"cannot create {out}: {ancestor}: {exc.strerror}") from None
        if not stat.S_ISDIR(ancestor_mode):
            raise OutputRefused(
                f"cannot create {out}: {ancestor} is a {_kind(ancestor_mode)}, not a folder"
            )
    if force:
        what = _protected_folders().get(real)
        if what is not None:
            raise OutputRefused(f"{out}: --force never writes into {what} ({real})")
    return real


def _write_order(files: Mapping[str, bytes]) -> list[str]:
    """Paths in the order they are written and committed: the manifest last."""
    return sorted(files, key=lambda rel: (rel == MANIFEST, rel))


@dataclass
class _Plan:
    """What :func:`write_files` does to one folder."""

    target: Path
    fresh: bool  # the folder does not exist: written as a sibling, then renamed into place
    write: list[str]  # files to write (manifest last); unchanged files are not rewritten
    make_dirs: list[str]  # sub-folders to create first
    remove: list[str]  # files of the previous manifest that are no longer generated
    kept: list[tuple[str, str]]  # files of the previous manifest left alone, and why


def _plan(files: Mapping[str, bytes], target: Path, force: bool) -> _Plan:
    """Decide what writing ``files`` into ``target`` does; refuse anything that is unsafe."""
    st = _lstat(target)
    if st is None:
        return _Plan(target, True, _write_order(files), [], [], [])
    if not stat.S_ISDIR(st.st_mode):
        raise OutputRefused(f"{target} exists and is a {_kind(st.st_mode)}, not a folder")
    state, listed, reason = _read_manifest(target)
    if state != "regfb":
        try:
            with os.scandir(target) as it:
                empty = next(it, None) is None
        except OSError as exc:
            raise OutputRefused(f"{target}: cannot read the output folder: {exc.strerror}") from None
        if not empty and not force:
            raise OutputRefused(
                f"{target} is not empty and was not generated by regfb ({reason}); give a new or "
                "empty folder, or one that regfb generated"
            )
        listed = {}
    ours = set(listed) | ({MANIFEST} if state == "regfb" else set())
    write: list[str] = []
    make_dirs: list[str] = []
    for rel in _write_order(files):
        ok, first_missing = _parents_are_folders(target, rel)
        if not ok:
            bad = target / first_missing  # type: ignore[operator]
            raise OutputRefused(
                f"{bad} is a {_kind(os.lstat(bad).st_mode)}, not a folder, and regfb writes "
                f"{rel}; move it away or give another folder"
            )
        if first_missing is not None:
            parts = rel.split("/")
            for i in range(first_missing.count("/") + 1, len(parts)):
                sub = "/".join(parts[:i])
                if sub not in make_dirs:
                    make_dirs.append(sub)
            write.append(rel)
            continue
        fst = _lstat(target / rel)
        if fst is None:
            write.append(rel)
            continue
        if not stat.S_ISREG(fst.st_mode):
            raise OutputRefused(
                f"{target / rel} is a {_kind(fst.st_mode)}, not a file regfb wrote; move it away "
                "or give another folder"
            )
        if _fresh_content(rel, target / rel, files[rel]):
            continue  # nothing to destroy and nothing to do, whoever wrote it
        if rel not in ours:
            raise OutputRefused(
                f"{target / rel} exists and regfb did not write it (not listed in {MANIFEST}); "
                "move it away or give another folder"
            )
        write.append(rel)
    remove: list[str] = []
    kept: list[tuple[str, str]] = []
    real_target = os.path.realpath(target)
    for rel in sorted(set(listed) - set(files)):
        ok, first_missing = _parents_are_folders(target, rel)
        if not ok or first_missing is not None:
            continue  # nothing of regfb's there
        if os.path.dirname(os.path.realpath(target / rel)) != os.path.dirname(
            os.path.join(real_target, rel)
        ):
            continue  # not inside the folder (the manifest was validated; belt and braces)
        fst = _lstat(target / rel)
        if fst is None:
            continue
        if not stat.S_ISREG(fst.st_mode):
            kept.append((rel, f"it is now a {_kind(fst.st_mode)}"))
            continue
        info = listed[rel]
        limit = info.size if info.size is not None else _HASH_MAX_BYTES
        data = _read_regular(target / rel, min(limit, _HASH_MAX_BYTES))
        if info.sha256 is None or data is None or hashlib.sha256(data).hexdigest() != info.sha256:
            kept.append((rel, "it changed since regfb wrote it"))
            continue
        remove.append(rel)
    return _Plan(target, False, write, make_dirs, remove, kept)


class _Interrupted(BaseException):
    """SIGINT or SIGTERM arrived while an output folder was written (internal)."""


class _SignalGuard:
    """While active (main thread only), SIGINT and SIGTERM are recorded instead of acting;
    :meth:`poll` raises :class:`_Interrupted` at the points where stopping is clean, and
    :meth:`deliver` re-sends the signal to the previous handlers afterwards."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _record(self, signum: int, frame: Any) -> None:
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> _SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for name in ("SIGINT", "SIGTERM"):
                num = getattr(signal, name, None)
                if num is None:
                    continue
                previous = signal.getsignal(num)
                if previous is signal.SIG_IGN or previous is None:
                    continue  # ignored, or a handler not installed from Python: leave it
                self._previous[num] = previous
                signal.signal(num, self._record)
        return self

    def __exit__(self, *exc: Any) -> bool:
        for num, previous in self._previous.items():
            signal.signal(num, previous)
        self._previous.clear()
        return False

    def poll(self) -> None:
        if self.signum is not None:
            raise _Interrupted()

    def deliver(self) -> None:
        if self.signum is not None:
            signum, self.signum = self.signum, None
            signal.raise_signal(signum)


class _FolderLock:
    """``flock`` on a folder: serialises concurrent runs writing into the same parent folder.
    Where the folder cannot be opened or locked (some network filesystems) runs are not
    serialised; every other guarantee still holds."""

    def __init__(self, folder: Path, guard: _SignalGuard) -> None:
        self.folder, self.guard, self.fd = folder, guard, -1

    def __enter__(self) -> _FolderLock:
        if fcntl is None:
            return self
        try:
            self.fd = os.open(self.folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError:
            return self
        deadline = time.monotonic() + _LOCK_TIMEOUT_S
        try:
            while True:
                try:
                    fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    return self
                except BlockingIOError:
                    self.guard.poll()
                    if time.monotonic() > deadline:
                        raise OutputError(
                            f"{self.folder}: another regfb generate has been writing here for "
                            f"{_LOCK_TIMEOUT_S:.0f} s; try again when it has finished"
                        ) from None
                    time.sleep(0.02)
                except OSError:
                    return self  # locking not supported here
        except BaseException:
            self.__exit__()
            raise

    def __exit__(self, *exc: Any) -> bool:
        if self.fd >= 0:
            os.close(self.fd)  # releases the lock
            self.fd = -1
        return False


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; the folders created, outermost first."""
    missing = []
    p = folder
    while _lstat(p) is None and p != p.parent:
        missing.append(p)
        p = p.parent
    created = []
    try:
        for d in reversed(missing):
            os.mkdir(d)
            created.append(d)
    except OSError as exc:
        _remove_empty(created)
        raise OutputRefused(f"cannot create {folder}: {exc.strerror}") from None
    return created


def _remove_empty(folders: Sequence[Path]) -> None:
    """``rmdir`` each folder that is empty, innermost first (never removes anything else)."""
    for d in reversed(list(folders)):
        try:
            os.rmdir(d)
        except OSError:
            pass


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _mode(kind: int) -> int:
    umask = os.umask(0)
    os.umask(umask)
    return kind & ~umask


def _apply_fresh(files: Mapping[str, bytes], plan: _Plan, guard: _SignalGuard) -> None:
    """A new folder: written as a hidden sibling, then renamed into place (all or nothing)."""
    target = plan.target
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}{_TMP_DIR_INFIX}", dir=target.parent))
    try:
        for rel in plan.write:
            _write_file(tmp / rel, files[rel])
            guard.poll()
        os.chmod(tmp, _mode(0o777))
        os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _fsync_dir(target.parent)


def _apply_in_place(files: Mapping[str, bytes], plan: _Plan, guard: _SignalGuard) -> None:
    """An empty or regfb folder: every file written to a temporary name beside it, then the
    renames (other files, removal of stale ones, the manifest last) in one uninterrupted pass."""
    target = plan.target
    made: list[Path] = []
    temps: dict[str, Path] = {}
    mode = _mode(0o666)
    try:
        for sub in plan.make_dirs:
            os.mkdir(target / sub)
            made.append(target / sub)
        for rel in plan.write:
            dest = target / rel
            fd, name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=_TMP_FILE_SUFFIX,
                                        dir=dest.parent)
            os.close(fd)
            temps[rel] = Path(name)
            _write_file(temps[rel], files[rel])
            os.chmod(temps[rel], mode)
            guard.poll()
        # commit: from here on no poll; a signal is delivered when the folder is complete
        for rel in plan.write:
            if rel != MANIFEST:
                os.replace(temps.pop(rel), target / rel)
        emptied = set()
        for rel in plan.remove:
            os.unlink(target / rel)
            parts = rel.split("/")
            emptied.update("/".join(parts[:i]) for i in range(1, len(parts)))
        _remove_empty([target / d for d in sorted(emptied, key=lambda d: (d.count("/"), d))])
        if MANIFEST in temps:
            os.replace(temps.pop(MANIFEST), target / MANIFEST)
    except BaseException:
        for path in temps.values():
            try:
                os.unlink(path)
            except OSError:
                pass
        _remove_empty(made)
        raise
    _fsync_dir(target)


def validate_output(
    files: Mapping[str, bytes], out_dir: str | os.PathLike[str], *, force: bool = False
) -> Path:
    """Raise :class:`OutputRefused` if :func:`write_files` would refuse ``out_dir``.

    Reads only. The command line calls it for every output folder before writing any.

    Parameters
    ----------
    files : mapping of str to bytes
        Rendered files (:func:`render`).
    out_dir : path
        Output folder.
    force : bool, optional
        See :func:`write_files`.

    Returns
    -------
    pathlib.Path
        The real output folder (a symlink resolved).

    Raises
    ------
    OutputRefused
        See :func:`write_files`.
    """
    target = _resolve_output(Path(out_dir), force)
    _plan(files, target, force)
    return target


def write_files(
    files: Mapping[str, bytes], out_dir: str | os.PathLike[str], *, force: bool = False
) -> Path:
    """Write rendered files into ``out_dir`` without ever destroying a file regfb did not write.

    ``out_dir`` may be a new path (written as a hidden sibling folder, then renamed into place),
    an empty folder, or a folder that regfb generated before (recognised by its
    ``manifest.json``): there only the files its manifest lists are replaced, files it lists
    that are no longer generated are removed if unchanged, and every other file (build products,
    the user's own) stays as it was. New files are written to temporary names beside their
    destination and renamed into place, the manifest last; unchanged files are not rewritten, so
    a folder that is up to date is not touched. SIGINT and SIGTERM while writing remove the
    temporary files and leave the folder as it was (the signal is then delivered); concurrent runs
    into the same parent folder are serialised with ``flock``. See docs/output.md.

    Parameters
    ----------
    files : mapping of str to bytes
        Relative POSIX path -> content (:func:`render`).
    out_dir : path
        Output folder. A symlink is followed (the rules apply to its target); its parents are
        created if needed.
    force : bool, optional
        Also write into a folder that is not empty and was not generated by regfb, beside its
        files; a file there at a path regfb writes is still refused unless it already holds
        exactly regfb's content. Refused for the current folder, the home folder and their
        parents.

    Returns
    -------
    pathlib.Path
        The real output folder.

    Raises
    ------
    OutputRefused
        Before anything is written, when the folder is not one regfb may write into.
    OutputError
        When writing fails (the folder is then as it was, except for a failure of the final
        renames, reported as such) or another run holds the folder's lock too long.
    KeyboardInterrupt
        When interrupted by a signal whose handler returns (the folder is then as it was).
    """
    for rel in files:
        if not _safe_rel(rel):
            raise GenerationError(f"rendered file name {rel!r} is not a relative path")
    target = _resolve_output(Path(out_dir), force)
    guard = _SignalGuard()
    interrupted = False
    kept: list[tuple[str, str]] = []
    try:
        with guard:
            created = _make_parents(target.parent)
            try:
                with _FolderLock(target.parent, guard):
                    for attempt in (1, 2):
                        plan = _plan(files, target, force)
                        kept = plan.kept
                        if plan.fresh:
                            try:
                                _apply_fresh(files, plan, guard)
                            except OSError as exc:
                                if attempt == 1 and exc.errno in (errno.EEXIST, errno.ENOTEMPTY):
                                    continue  # created meanwhile by a run that did not lock
                                raise
                        elif plan.write or plan.remove:
                            _apply_in_place(files, plan, guard)
                        break
            except BaseException:
                if _lstat(target) is None:
                    _remove_empty(created)
                raise
    except _Interrupted:
        interrupted = True
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc}") from exc
    finally:
        guard.deliver()
    if interrupted:
        # a signal whose handler returned: the command line reports it as an interruption (130)
        raise KeyboardInterrupt(f"interrupted; {target} was left as it was")
    for rel, why in kept:
        warnings.warn(
            OutputWarning(f"{target / rel}: no longer generated, but kept: {why}"), stacklevel=2
        )
    return target


#: Largest ``manifest.json`` that ``--check`` reads (its records make its size vary by machine).
_MANIFEST_READ_LIMIT = 16 * 1024 * 1024


def _fresh_content(rel: str, path: Path, expected: bytes) -> bool:
    """Whether the regular file ``path`` is fresh: byte equality, except ``manifest.json``, whose
    records of the generating machine are compared by
    :func:`regfb_codegen.emit.provenance.manifests_equivalent` (read up to a bounded size)."""
    if rel != "manifest.json":
        return _same_content(path, expected)
    on_disk = _read_regular(path, _MANIFEST_READ_LIMIT)
    return on_disk is not None and manifests_equivalent(expected, on_disk)


def _differences(files: Mapping[str, bytes], out_dir: Path) -> list[str]:
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return [f"missing: {path}" for path in files]
    present: dict[str, int] = {}
    stack = [("", out_dir)]
    while stack:
        rel_root, folder = stack.pop()
        try:
            with os.scandir(folder) as it:
                entries = list(it)
        except OSError:
            continue
        for entry in entries:
            rel = rel_root + entry.name
            try:
                mode = entry.stat(follow_symlinks=False).st_mode
            except OSError:
                continue
            skipped = entry.name in IGNORED_DIRS if not rel_root else entry.name == "__pycache__"
            if stat.S_ISDIR(mode):
                if not skipped:
                    stack.append((rel + "/", Path(entry.path)))
            elif not (skipped and stat.S_ISLNK(mode)):
                present[rel] = mode
    diffs = []
    for path in sorted(set(files) | set(present)):
        if path not in present:
            diffs.append(f"missing: {path}")
        elif path not in files:
            mode = present[path]
            diffs.append(f"extra: {path}" if stat.S_ISREG(mode) else f"extra: {path} ({_kind(mode)})")
        elif not stat.S_ISREG(present[path]):
            diffs.append(f"changed: {path} (a {_kind(present[path])}, not a regular file)")
        elif not _fresh_content(path, out_dir / path, files[path]):
            diffs.append(f"changed: {path}")
    return diffs


def check(model: Any, out_dir: str | os.PathLike[str] | None = None) -> list[str]:
    """Differences between ``out_dir`` and what :func:`render` gives for ``model``.

    Parameters
    ----------
    model : Model
        A built model.
    out_dir : path, optional
        Folder to check; default :func:`default_output_dir`.

    Returns
    -------
    list of str
        One line per difference, sorted by path: ``"missing: <path>"``, ``"extra: <path>"`` or
        ``"changed: <path>"`` (entries that are not regular files carry their kind, e.g.
        ``"extra: fifo (FIFO)"``). Empty when the folder is up to date. Build products in
        ``build/`` and ``__pycache__/`` folders are ignored. Symlinks are never followed and only
        regular files are read, at most their expected size plus one byte.
    """
    out = Path(out_dir) if out_dir is not None else default_output_dir(model)
    return _differences(render(model), out)


def generate(
    model: Any, out_dir: str | os.PathLike[str] | None = None, *, force: bool = False
) -> Path:
    """Render the files of ``model`` and write them into ``out_dir`` (:func:`write_files`).

    Parameters
    ----------
    model : Model
        A built model.
    out_dir : path, optional
        Target folder; default :func:`default_output_dir`. Its parents are created if needed.
    force : bool, optional
        See :func:`write_files`.

    Returns
    -------
    pathlib.Path
        The real output folder.

    Raises
    ------
    OutputRefused
        When the folder is not one regfb may write into (nothing is written).
    GenerationError
        When rendering or writing fails (the previous folder is then intact).
    """
    files = render(model)
    out = Path(out_dir) if out_dir is not None else default_output_dir(model)
    return write_files(files, out, force=force)
