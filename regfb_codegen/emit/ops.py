"""The CasADi operations the emitters translate: one table below both emitters.

:mod:`regfb_codegen.emit.pyemit` (Python) and :mod:`regfb_codegen.emit.cemit` (C99) print the
same instruction lists of CasADi SX functions, each with its own expression per operation. What
they share lives here, so that neither imports the other's tables: the operation codes of the
installed CasADi (:func:`casadi_ops`, :func:`op_name`), the arithmetic operations both print
(:data:`ARITHMETIC_OPS`; each emitter checks at import that its table has exactly these), the
structural ones (:data:`STRUCTURAL_OPS`), the ones both reject with a reason
(:data:`REJECTED_OPS`), and the naming rule of inputs and outputs (:func:`check_identifier`).
"""

from __future__ import annotations

import keyword
import re

from regfb_codegen.errors import GenerationError

__all__ = [
    "ARITHMETIC_OPS",
    "STRUCTURAL_OPS",
    "REJECTED_OPS",
    "casadi_ops",
    "op_name",
    "check_identifier",
]

#: The arithmetic operations (``casadi.OP_<name>``) both emitters translate into an expression.
ARITHMETIC_OPS: tuple[str, ...] = (
    "ASSIGN", "ADD", "SUB", "MUL", "DIV", "NEG", "SQ", "TWICE", "INV",
    "SQRT", "EXP", "EXPM1", "LOG", "LOG1P", "POW", "CONSTPOW",
    "SIN", "COS", "TAN", "ASIN", "ACOS", "ATAN", "ATAN2",
    "SINH", "COSH", "TANH", "ASINH", "ACOSH", "ATANH",
    "FABS", "FLOOR", "CEIL", "FMOD", "REMAINDER", "COPYSIGN", "HYPOT", "ERF",
    "SIGN", "FMIN", "FMAX", "IF_ELSE_ZERO",
    "LT", "LE", "EQ", "NE", "NOT", "AND", "OR",
)

#: Operations handled besides the templated arithmetic.
STRUCTURAL_OPS: tuple[str, ...] = ("CONST", "INPUT", "OUTPUT")

#: Operations CasADi can put in an SX algorithm but that have no C99 (or Python) counterpart in
#: the generated code, with the reason given in the error.
REJECTED_OPS: dict[str, str] = {
    "ERFINV": "erfinv has no C99 counterpart (CasADi's C code would not compile)",
    "PARAMETER": "SX free parameters are not supported",
    "CALL": "calls to other functions inside an SX function are not supported; build the "
    "function with inlined expressions",
    "PRINTME": "printme nodes are debugging aids and are not supported",
}


def casadi_ops() -> dict[str, int]:
    """The operation codes of the installed CasADi.

    Returns
    -------
    dict of str to int
        ``"ADD" -> casadi.OP_ADD`` for every ``casadi.OP_*``.
    """
    import casadi

    return {k[3:]: getattr(casadi, k) for k in dir(casadi) if k.startswith("OP_")}


def op_name(op: int) -> str:
    """Name of a CasADi operation code, e.g. ``op_name(casadi.OP_ADD) == "OP_ADD"``.

    Parameters
    ----------
    op : int
        A ``casadi.OP_*`` value.

    Returns
    -------
    str
        ``"OP_<NAME>"``, or ``"OP_<op>"`` when CasADi has no such code.
    """
    for k, v in casadi_ops().items():
        if v == op:
            return "OP_" + k
    return f"OP_{op}"


_INTERNAL_NAME = re.compile(r"^[awr]\d+(_\d+)?$")


def check_identifier(name: str, what: str) -> str:
    """Check that ``name`` can be a parameter name in emitted Python and C code.

    Parameters
    ----------
    name : str
        Input or output name (``f.name_in(i)`` / ``f.name_out(i)``).
    what : str
        What the name belongs to, for the error message.

    Returns
    -------
    str
        ``name`` unchanged.

    Raises
    ------
    GenerationError
        When the name is not an ASCII identifier starting with a letter, ends with ``_``, is a
        Python keyword or clashes with a name used inside emitted code.
    """
    if (
        not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name)
        or name.endswith("_")
        or keyword.iskeyword(name)
        or _INTERNAL_NAME.match(name)
    ):
        raise GenerationError(
            f"{what}: name {name!r} cannot be used in generated code (expected an identifier "
            "[A-Za-z][A-Za-z0-9_]* not ending in '_', not a keyword and not of the form "
            "a1_2, r1_2, w12)"
        )
    return name
