"""The generated functions: one record per function of the model, with what the files print.

:func:`prepare_function` makes a model's SX function dense and renames it to its C symbol;
:class:`Arg` and :class:`Func` describe one generated function (its inputs and outputs with shape,
documentation and entry names), and print its C prototype and documentation, its Python docstring
and its ctypes call; :func:`function_records` builds them for the functions of
:data:`regfb_codegen.model.GENERATED_FUNCTIONS` (and the tunable and measured variants,
:func:`regfb_codegen.model.generated_names`), checking every name. The descriptions cite the
paper's equations (control law (54), adaptation law (55), ...); a model's ``descriptions``
replace them.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from regfb_codegen.emit.ops import check_identifier
from regfb_codegen.emit.text import comment_c, sentence
from regfb_codegen.errors import GenerationError
from regfb_codegen.model.model import GENERATED_FUNCTIONS, gains_mode, generated_names

__all__ = ["C_KEYWORDS", "FUNCTION_DOC", "ARG_DOC", "prepare_function", "Arg", "Func",
           "function_records"]

#: C keywords and macros of the C library a generated argument must not be named.
C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while _Bool _Complex _Imaginary errno NAN INFINITY""".split()
)

#: Default description of each generated function (the paper's equation numbers).
FUNCTION_DOC = {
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

#: Default description of each input and output.
ARG_DOC = {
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

#: Inputs whose entries are named by a model attribute (one name per entry).
_ARG_ENTRY_NAMES = {
    "theta_hat": "theta_names",
    "theta": "theta_names",
    "pi": "pi_names",
    "gains": "gain_names",
}


# --------------------------------------------------------------------------------------------
# versions, templates, headers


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
class Arg:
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
class Func:
    """One generated function: its prepared CasADi function, its description and arguments."""

    name: str
    prefix: str
    function: Any  # prepared casadi.Function (dense, named <prefix>_core_<name>)
    description: str
    inputs: list[Arg]
    outputs: list[Arg]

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
        return comment_c(lines).replace("/*\n", "/**\n", 1)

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
            lines += [f"{a.name} : {a.py_type()}", f"    {sentence(a.description)}"]
            lines += [f"    [{k}] {e}" for k, e in enumerate(a.entries)]
        lines += ["", "Returns", "-------"]
        for a in self.outputs:
            lines += [f"{a.name} : {a.py_type()}", f"    {sentence(a.description)}"]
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


def _describe(model: Any, descriptions: Mapping[str, str], func: str, arg: str) -> str:
    text = descriptions.get(f"{func}.{arg}", ARG_DOC.get(arg, arg))
    tv = getattr(model.spec, _TASK_UNIT_ARGS.get(arg, "-"), None)
    units = getattr(tv, "units", "") if tv is not None else ""
    return f"{text} [{units}]" if units and f"{func}.{arg}" not in descriptions else text


def _entries(model: Any, arg: str, numel: int) -> tuple[str, ...]:
    attr = _ARG_ENTRY_NAMES.get(arg)
    names = tuple(getattr(model, attr, ()) or ()) if attr else ()
    return tuple(str(n) for n in names) if len(names) == numel else ()


def _arguments(model: Any, descriptions: Mapping[str, str], name: str, f: Any) -> list[Arg]:
    args = []
    for is_input, names in ((True, f.name_in()), (False, f.name_out())):
        for i, arg in enumerate(names):
            what = f"function {name!r} {'input' if is_input else 'output'}"
            check_identifier(arg, what)
            if arg in C_KEYWORDS or arg in ("self", "main", "printf"):
                raise GenerationError(f"{what}: {arg!r} is reserved in generated code")
            rows = f.size1_in(i) if is_input else f.size1_out(i)
            cols = f.size2_in(i) if is_input else f.size2_out(i)
            if rows * cols == 0:
                raise GenerationError(f"{what} {arg!r} is empty ({rows} x {cols})")
            args.append(Arg(arg, rows, cols, is_input, _describe(model, descriptions, name, arg),
                            _entries(model, arg, rows * cols)))
    return args


def function_records(model: Any, prefix: str, descriptions: Mapping[str, str]) -> list[Func]:
    """The generated functions of ``model``, in the order of the generated files.

    Parameters
    ----------
    model : Model
        A built model (``functions``, ``spec``, and the entry names ``theta_names``,
        ``pi_names``, ``gain_names`` when it has them).
    prefix : str
        ``codegen.prefix`` (checked by the caller).
    descriptions : mapping of str to str
        The model's ``descriptions`` (``"<function>"`` or ``"<function>.<argument>"`` -> text).

    Returns
    -------
    list of Func
        One per name of :func:`regfb_codegen.model.generated_names`.

    Raises
    ------
    GenerationError
        When a function of :data:`regfb_codegen.model.GENERATED_FUNCTIONS` is missing, is not
        an SX function, or has an argument whose name cannot be used or that is empty.
    """
    funcs = model.functions
    missing = [n for n in GENERATED_FUNCTIONS if n not in funcs]
    if missing:
        raise GenerationError(f"the model has no function(s) {', '.join(missing)}")
    result = []
    for name in generated_names(funcs, gains_mode(model)):
        f = funcs[name]
        prepared = prepare_function(f, f"{prefix}_core_{name}")
        args = _arguments(model, descriptions, name, f)
        result.append(Func(
            name=name,
            prefix=prefix,
            function=prepared,
            description=descriptions.get(name, FUNCTION_DOC.get(name, f"Function {name}.")),
            inputs=[a for a in args if a.is_input],
            outputs=[a for a in args if not a.is_input],
        ))
    return result
