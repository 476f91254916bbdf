"""Pure-Python source code from the instruction list of a CasADi SX function.

:func:`emit_function` turns a :class:`casadi.Function` (SX) into the source of a straight-line
Python function that needs only the standard library :mod:`math`; :func:`emit_module` wraps one or
more of them into a module together with the small runtime (:data:`RUNTIME`) they rely on, and
:func:`compile_function` returns a ready-to-call Python callable (for tests and the ``python``
backend without files on disk).

Calling convention of the emitted functions
-------------------------------------------
* One positional parameter per input of the CasADi function, named as the input
  (``f.name_in(i)``).
* An input with one element (1 x 1) is a real number (``float``, ``int``, NumPy scalar; or a
  sequence of one). Any other input is a flat sequence (list, tuple, 1-D NumPy array, ...) of
  exactly ``rows * cols`` real numbers in CasADi's **column-major dense** order (a matrix input
  also takes a ``(rows, cols)`` NumPy array); structurally zero entries of a sparse input are
  ignored. Anything else (another length, a 2-D array for a vector, nested lists, strings,
  ``None``, complex or bool entries) raises ``InputError`` (a :class:`ValueError` and a
  :class:`TypeError`) naming the function, the argument, the expected and the found shape; see
  :data:`INPUT_CHECKS`. NaN and inf are accepted, as the C accepts them.
* The result is a tuple with one entry per output: a ``float`` for a 1 x 1 output, otherwise a
  ``list`` of ``rows * cols`` floats in column-major dense order (structural zeros are ``0.0``).
  A function with exactly one output still returns a 1-tuple.

Numerics
--------
The emitted code performs the same IEEE double operations, in the same order, as CasADi's C code
generator and virtual machine, so results agree with CasADi to the last bit for everything the C
library computes (``math`` calls the platform's libm; ``math.hypot`` and ``math.erf`` may differ
by an ulp). Each function has two bodies:

* a *fast* body with plain operators and ``math`` functions, which Python makes raise on
  IEEE special cases (``ZeroDivisionError``, ``ValueError`` "math domain error",
  ``OverflowError``), and
* an *IEEE* body (``_<name>_ieee``) evaluated only when the fast body raised: it replaces each
  raising operation by a helper returning what C returns (``inf``, ``-inf``, ``nan``, signed
  zeros), e.g. ``x/0.0``, ``sqrt(-1)``, ``log(0)``, ``pow(0, -1)``, ``exp(1000)``.

C semantics reproduced: ``sign(x)`` is ``-1`` for ``x < 0``, ``1`` for ``x > 0`` and ``x`` itself
otherwise (so ``sign(-0.0) = -0.0``, ``sign(nan) = nan``); ``fmin``/``fmax`` ignore a NaN operand
and return the first operand on ties, as CasADi's own evaluation does (``fmin(-0.0, 0.0) = -0.0``,
``fmin(0.0, -0.0) = 0.0``); comparisons and logical
operators return ``1.0``/``0.0`` with C truthiness (NaN is true); ``if_else_zero(c, x)`` is
``x if c else 0.0`` (so ``0 * inf`` never appears); ``pow`` is C ``pow``; floats are written with
:func:`repr` (shortest round-trip form) so constants are exact.
"""

from __future__ import annotations

import keyword
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from regfb_codegen.core.escape import py_docstring
from regfb_codegen.emit.ops import (
    ARITHMETIC_OPS,
    REJECTED_OPS,
    STRUCTURAL_OPS,
    casadi_ops,
    check_identifier,
    op_name,
)
from regfb_codegen.errors import GenerationError

__all__ = [
    "INPUT_CHECKS",
    "RUNTIME",
    "SUPPORTED_OPS",
    "op_name",
    "emit_function",
    "emit_module",
    "compile_function",
    "check_identifier",
    "format_docstring",
]


#: Input checks shared by the emitted functions, the generated ctypes binding and
#: :mod:`regfb_codegen.run.backends` (standard library only; NumPy arrays are recognised by their
#: ``shape`` and ``dtype`` without importing NumPy). The contract (what the C functions take):
#:
#: * an input of ``n = rows * cols`` entries is a flat sequence (list, tuple, ctypes or
#:   ``array`` array, ...) of exactly ``n`` real numbers, or a NumPy array of shape ``(n,)``;
#:   a matrix input (``rows, cols > 1``) also takes a NumPy array of shape ``(rows, cols)``
#:   (read in column-major order); a scalar input (``n = 1``) also takes a real number
#:   (shape ``()``). Nothing is broadcast: other shapes, a 2-D array for a vector, nested
#:   lists, strings and ``None`` are rejected.
#: * a real number is an ``int`` or ``float`` (or a NumPy integer or floating scalar, any
#:   :class:`numbers.Real` but ``bool``), finite or not (the C accepts NaN and inf and returns
#:   IEEE results); complex, bool, str, ``None`` are rejected.
#: * a flag (``measured`` and ``visible`` of the firmware inputs) is a bool, int or float
#:   (or NumPy scalar) equal to 0 or 1 exactly: ``True``, ``1``, ``1.0`` give 1; ``2``, ``-1``,
#:   ``0.5`` and NaN are rejected (the C step returns -2 for them and changes nothing).
#: * a violation raises :class:`InputError` (a ValueError and a TypeError) before anything is
#:   evaluated, with the message ``"<function>: <argument>: expected <shape>, got <found>"``.
INPUT_CHECKS = '''\
import numbers as _numbers


class InputError(ValueError, TypeError):
    """An argument the C function does not take: wrong shape, not real numbers, flag not 0/1.

    Both a ValueError and a TypeError. The message names the function, the argument, the
    expected and the found shape, e.g. ``controller: q: expected shape (2,) of real numbers,
    got list of shape (3,)``.
    """


_Real = _numbers.Real
_NOT_SEQUENCES = (str, bytes, bytearray, dict)


def _is_sequence(x):
    return (not isinstance(x, _NOT_SEQUENCES) and hasattr(x, "__len__")
            and hasattr(x, "__getitem__") and not hasattr(x, "keys"))


def _array_shape(x):
    shape = getattr(x, "shape", None)
    return shape if type(shape) is tuple and hasattr(x, "dtype") else None


def _entries(x, n, matrix):
    """The entries of ``x`` (column-major) if its shape is ``(n,)``, ``matrix`` or, for
    ``n == 1``, ``()``; else ``None``. The entries are not checked."""
    t = type(x)
    if t is list or t is tuple:
        return x if len(x) == n else None
    shape = _array_shape(x)
    if shape is not None:
        if shape == (n,) or shape == matrix or (n == 1 and shape == ()):
            return x.ravel(order="F").tolist()
        return None
    if _is_sequence(x):
        try:
            return list(x) if len(x) == n else None
        except Exception:
            return None
    if n == 1 and isinstance(x, _Real):
        return [x]
    return None


def _found(x):
    """Type and shape of ``x`` for an error message."""
    try:
        shape = _array_shape(x)
        if shape == ():
            return f"{type(x).__name__} {x.tolist()!r} of shape () and dtype {x.dtype}"
        if shape is not None:
            return f"{type(x).__name__} of shape {shape} and dtype {x.dtype}"
        if x is None:
            return "None"
        if isinstance(x, _Real):
            return f"{type(x).__name__} {x!r} of shape ()"
        if not _is_sequence(x):
            return type(x).__name__
        dims, first = [], x
        while _is_sequence(first) and len(dims) < 8:
            dims.append(len(first))
            if not dims[-1]:
                break
            first = first[0]
        return f"{type(x).__name__} of shape {tuple(dims)}"
    except Exception:
        return type(x).__name__


def _input_error(fn, arg, expected, x, entries=None, bad=None):
    text = f"{fn}: {arg}: expected {expected}, got {_found(x)}"
    if entries is not None and entries[bad] is not x and _array_shape(x) != ():
        value = repr(entries[bad])
        text += f" (entry {bad} is {value if len(value) <= 40 else value[:37] + '...'})"
    return InputError(text)


_REALS = ("a real number", "real numbers")
_FLAGS = ("a flag 0 or 1 (bool, int or float)", "flags 0 or 1 (bool, int or float)")


def _expected(n, matrix, what):
    if n == 1:
        return f"{what[0]}, shape () or (1,)"
    if matrix is not None:
        return f"shape ({n},) or {matrix} of {what[1]} (column-major)"
    return f"shape ({n},) of {what[1]}"


def _reals(x, n, fn, arg, matrix=None):
    """``x`` as a sequence of ``n`` floats (see the contract above), else :class:`InputError`."""
    t = type(x)
    if (t is list or t is tuple) and len(x) == n:  # fast path: floats only
        for v in x:
            if type(v) is not float:
                break
        else:
            return x
    elif t is not list and t is not tuple and _array_shape(x) == (n,) and x.dtype.char in "efd":
        return x.tolist()  # fast path: a 1-D half, single or double array (Python floats)
    entries = _entries(x, n, matrix)
    if entries is not None:
        out = []
        for k, v in enumerate(entries):
            if type(v) is float:
                out.append(v)
                continue
            if type(v) is not bool and isinstance(v, _Real):
                try:
                    out.append(float(v))
                    continue
                except (OverflowError, ValueError):
                    pass
            raise _input_error(fn, arg, _expected(n, matrix, _REALS), x, entries, k)
        return out
    raise _input_error(fn, arg, _expected(n, matrix, _REALS), x)


def _real(x, fn, arg):
    """``x`` as a float: a real number or one in a sequence of length 1."""
    t = type(x)
    if t is float:
        return x
    if t is int:
        try:
            return float(x)
        except OverflowError:
            pass
    return _reals(x, 1, fn, arg)[0]


def _flags(x, n, fn, arg):
    """``x`` as a list of ``n`` ints, each 0 or 1 (see the contract above)."""
    entries = _entries(x, n, None)
    if entries is None:
        raise _input_error(fn, arg, _expected(n, None, _FLAGS), x)
    out = []
    for k, v in enumerate(entries):
        if (isinstance(v, _Real) or getattr(getattr(v, "dtype", None), "kind", "") == "b") and (
            v == 0 or v == 1
        ):
            out.append(1 if v == 1 else 0)
        else:
            raise _input_error(fn, arg, _expected(n, None, _FLAGS), x, entries, k)
    return out
'''

#: Runtime shared by every emitted function: imports, :data:`INPUT_CHECKS` and IEEE-safe
#: helpers (standard library only).
RUNTIME = "import math as _m\n" + INPUT_CHECKS + '''\

_float = float
_INF = _m.inf
_NAN = _m.nan
_ARITH = (ArithmeticError, ValueError)
_sqrt = _m.sqrt
_exp = _m.exp
_log = _m.log
_pow = _m.pow
_sin = _m.sin
_cos = _m.cos
_tan = _m.tan
_asin = _m.asin
_acos = _m.acos
_atan = _m.atan
_atan2 = _m.atan2
_sinh = _m.sinh
_cosh = _m.cosh
_tanh = _m.tanh
_asinh = _m.asinh
_acosh = _m.acosh
_atanh = _m.atanh
_fabs = _m.fabs
_fmod = _m.fmod
_remainder = _m.remainder
_copysign = _m.copysign
_hypot = _m.hypot
_erf = _m.erf
_log1p = _m.log1p
_expm1 = _m.expm1


def _floor(x):
    """C floor (keeps inf, nan and the sign of zero)."""
    if x - x != 0.0:
        return x
    r = _float(_m.floor(x))
    return r if r != 0.0 else _copysign(0.0, x)


def _ceil(x):
    """C ceil (keeps inf, nan and the sign of zero)."""
    if x - x != 0.0:
        return x
    r = _float(_m.ceil(x))
    return r if r != 0.0 else _copysign(0.0, x)


def _odd_integer(y):
    return y - y == 0.0 and _fabs(_fmod(y, 2.0)) == 1.0


def _div_ieee(x, y):
    try:
        return x / y
    except ZeroDivisionError:
        if x != x or x == 0.0:
            return _NAN
        return _copysign(_INF, x) * _copysign(1.0, y)


def _sqrt_ieee(x):
    try:
        return _sqrt(x)
    except ValueError:
        return _NAN


def _exp_ieee(x):
    try:
        return _exp(x)
    except OverflowError:
        return _INF


def _expm1_ieee(x):
    try:
        return _expm1(x)
    except OverflowError:
        return _INF


def _log_ieee(x):
    try:
        return _log(x)
    except ValueError:
        return -_INF if x == 0.0 else _NAN


def _log1p_ieee(x):
    try:
        return _log1p(x)
    except ValueError:
        return -_INF if x == -1.0 else _NAN


def _pow_ieee(x, y):
    try:
        return _pow(x, y)
    except OverflowError:
        return -_INF if (x < 0.0 and _odd_integer(y)) else _INF
    except ValueError:
        if x == 0.0:
            return _copysign(_INF, x) if _odd_integer(y) else _INF
        return _NAN


def _nan_on_error(fun):
    def safe(*args):
        try:
            return fun(*args)
        except ValueError:
            return _NAN

    return safe


_sin_ieee = _nan_on_error(_sin)
_cos_ieee = _nan_on_error(_cos)
_tan_ieee = _nan_on_error(_tan)
_asin_ieee = _nan_on_error(_asin)
_acos_ieee = _nan_on_error(_acos)
_acosh_ieee = _nan_on_error(_acosh)
_fmod_ieee = _nan_on_error(_fmod)
_remainder_ieee = _nan_on_error(_remainder)


def _sinh_ieee(x):
    try:
        return _sinh(x)
    except OverflowError:
        return _copysign(_INF, x)


def _cosh_ieee(x):
    try:
        return _cosh(x)
    except OverflowError:
        return _INF


def _atanh_ieee(x):
    try:
        return _atanh(x)
    except ValueError:
        return _copysign(_INF, x) if _fabs(x) == 1.0 else _NAN
'''

# Expression templates: {0}, {1} are atoms (names or parenthesised literals), so no precedence
# issues arise. FAST may raise on IEEE special cases; IEEE overrides those entries.
_FAST_TEMPLATES: dict[str, str] = {
    "ASSIGN": "{0}",
    "ADD": "{0} + {1}",
    "SUB": "{0} - {1}",
    "MUL": "{0} * {1}",
    "DIV": "{0} / {1}",
    "NEG": "-{0}",
    "SQ": "{0} * {0}",
    "TWICE": "{0} + {0}",
    "INV": "1.0 / {0}",
    "SQRT": "_sqrt({0})",
    "EXP": "_exp({0})",
    "EXPM1": "_expm1({0})",
    "LOG": "_log({0})",
    "LOG1P": "_log1p({0})",
    "POW": "_pow({0}, {1})",
    "CONSTPOW": "_pow({0}, {1})",
    "SIN": "_sin({0})",
    "COS": "_cos({0})",
    "TAN": "_tan({0})",
    "ASIN": "_asin({0})",
    "ACOS": "_acos({0})",
    "ATAN": "_atan({0})",
    "ATAN2": "_atan2({0}, {1})",
    "SINH": "_sinh({0})",
    "COSH": "_cosh({0})",
    "TANH": "_tanh({0})",
    "ASINH": "_asinh({0})",
    "ACOSH": "_acosh({0})",
    "ATANH": "_atanh({0})",
    "FABS": "_fabs({0})",
    "FLOOR": "_floor({0})",
    "CEIL": "_ceil({0})",
    "FMOD": "_fmod({0}, {1})",
    "REMAINDER": "_remainder({0}, {1})",
    "COPYSIGN": "_copysign({0}, {1})",
    "HYPOT": "_hypot({0}, {1})",
    "ERF": "_erf({0})",
    "SIGN": "(-1.0 if {0} < 0.0 else (1.0 if {0} > 0.0 else {0}))",
    "FMIN": "({0} if ({0} <= {1} or {1} != {1}) else {1})",
    "FMAX": "({0} if ({0} >= {1} or {1} != {1}) else {1})",
    "IF_ELSE_ZERO": "({1} if {0} else 0.0)",
    "LT": "(1.0 if {0} < {1} else 0.0)",
    "LE": "(1.0 if {0} <= {1} else 0.0)",
    "EQ": "(1.0 if {0} == {1} else 0.0)",
    "NE": "(1.0 if {0} != {1} else 0.0)",
    "NOT": "(0.0 if {0} else 1.0)",
    "AND": "(1.0 if ({0} and {1}) else 0.0)",
    "OR": "(1.0 if ({0} or {1}) else 0.0)",
}

_IEEE_TEMPLATES: dict[str, str] = dict(
    _FAST_TEMPLATES,
    DIV="_div_ieee({0}, {1})",
    INV="_div_ieee(1.0, {0})",
    SQRT="_sqrt_ieee({0})",
    EXP="_exp_ieee({0})",
    EXPM1="_expm1_ieee({0})",
    LOG="_log_ieee({0})",
    LOG1P="_log1p_ieee({0})",
    POW="_pow_ieee({0}, {1})",
    CONSTPOW="_pow_ieee({0}, {1})",
    SIN="_sin_ieee({0})",
    COS="_cos_ieee({0})",
    TAN="_tan_ieee({0})",
    ASIN="_asin_ieee({0})",
    ACOS="_acos_ieee({0})",
    SINH="_sinh_ieee({0})",
    COSH="_cosh_ieee({0})",
    ACOSH="_acosh_ieee({0})",
    ATANH="_atanh_ieee({0})",
    FMOD="_fmod_ieee({0}, {1})",
    REMAINDER="_remainder_ieee({0}, {1})",
)

if set(_FAST_TEMPLATES) != set(ARITHMETIC_OPS):  # pragma: no cover
    raise ImportError("pyemit does not translate exactly regfb_codegen.emit.ops.ARITHMETIC_OPS")


def _supported_ops() -> frozenset[int]:
    ops = casadi_ops()
    return frozenset(ops[k] for k in (*_FAST_TEMPLATES, *STRUCTURAL_OPS) if k in ops)


#: CasADi operation codes (``casadi.OP_*``) :func:`emit_function` can translate.
SUPPORTED_OPS: frozenset[int] = _supported_ops()


def _literal(value: float) -> str:
    v = float(value)
    if v != v:
        return "_NAN"
    if v == float("inf"):
        return "_INF"
    if v == float("-inf"):
        return "(-_INF)"
    r = repr(v)
    return f"({r})" if r.startswith("-") else r


class _Algorithm:
    """The decoded instruction list of an SX function (shared by both bodies)."""

    def __init__(self, f: Any) -> None:
        if not f.is_a("SXFunction"):
            raise GenerationError(
                f"function {f.name()!r}: pyemit needs an SX function (got {f.class_name()}); "
                "call .expand() on an MX function first"
            )
        if f.has_free():
            raise GenerationError(f"function {f.name()!r} has free variables: {f.get_free()}")
        ops = casadi_ops()
        names = {v: k for k, v in ops.items()}
        self.f = f
        self.instructions: list[tuple[str, tuple[int, ...], tuple[int, ...], float]] = []
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            name = names.get(op)
            if name in REJECTED_OPS:
                raise GenerationError(
                    f"function {f.name()!r}: operation OP_{name} (instruction {k}): "
                    f"{REJECTED_OPS[name]}"
                )
            if name is None or (name not in _FAST_TEMPLATES and name not in STRUCTURAL_OPS):
                raise GenerationError(
                    f"function {f.name()!r}: unsupported CasADi operation {op_name(op)} "
                    f"(code {op}) at instruction {k}; pyemit supports "
                    + ", ".join(sorted(_FAST_TEMPLATES) + list(STRUCTURAL_OPS))
                )
            const = f.instruction_constant(k) if name == "CONST" else 0.0
            self.instructions.append(
                (name, tuple(f.instruction_input(k)), tuple(f.instruction_output(k)), const)
            )
        self.in_names = [check_identifier(n, f"function {f.name()!r} input") for n in f.name_in()]
        self.out_names = [
            check_identifier(n, f"function {f.name()!r} output") for n in f.name_out()
        ]
        if len(set(self.in_names) | set(self.out_names)) != len(self.in_names) + len(
            self.out_names
        ):
            raise GenerationError(f"function {f.name()!r}: input/output names are not unique")
        # dense (column-major) position of every nonzero
        self.in_numel = [f.numel_in(i) for i in range(f.n_in())]
        self.out_numel = [f.numel_out(i) for i in range(f.n_out())]
        self.in_shape = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
        self.in_pos = [list(f.sparsity_in(i).find()) for i in range(f.n_in())]
        self.out_pos = [list(f.sparsity_out(i).find()) for i in range(f.n_out())]
        #: (input, dense position) of every input entry the algorithm reads
        self.used = {
            (ins[0], self.in_pos[ins[0]][ins[1]])
            for n, ins, _, _ in self.instructions
            if n == "INPUT"
        }

    def body(self, templates: Mapping[str, str], indent: str) -> tuple[list[str], dict]:
        """Lines of one body and the atom holding each output nonzero."""
        slot: dict[int, str] = {}  # work slot -> atom currently holding its value
        outputs: dict[tuple[int, int], str] = {}
        lines: list[str] = []
        for name, ins, outs, const in self.instructions:
            if name == "INPUT":
                i, nz = ins
                slot[outs[0]] = f"a{i}_{self.in_pos[i][nz]}"
            elif name == "CONST":
                slot[outs[0]] = _literal(const)
            elif name == "OUTPUT":
                atom = slot[ins[0]]
                i, nz = outs
                if atom.startswith("w"):  # a work slot may be overwritten later: capture it
                    target = f"r{i}_{nz}"
                    lines.append(f"{indent}{target} = {atom}")
                    atom = target
                outputs[(i, nz)] = atom
            elif name == "ASSIGN" and not slot[ins[0]].startswith("w"):
                slot[outs[0]] = slot[ins[0]]  # immutable atom: propagate
            else:
                expr = templates[name].format(*(slot[j] for j in ins))
                target = f"w{outs[0]}"
                lines.append(f"{indent}{target} = {expr}")
                slot[outs[0]] = target
        return lines, outputs

    def result(self, outputs: Mapping[tuple[int, int], str]) -> str:
        parts = []
        for i, numel in enumerate(self.out_numel):
            dense = ["0.0"] * numel
            for nz, pos in enumerate(self.out_pos[i]):
                dense[pos] = outputs.get((i, nz), "0.0")
            if numel == 1:
                parts.append(dense[0])
            else:
                parts.append("[" + ", ".join(dense) + "]")
        return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"

    def unpack(self, fn: str, indent: str) -> list[str]:
        """Lines checking and unpacking the inputs (``_real`` / ``_reals`` of the runtime)."""
        lines = []
        for i, name in enumerate(self.in_names):
            numel = self.in_numel[i]
            targets = [f"a{i}_{p}" if (i, p) in self.used else "_" for p in range(numel)]
            if numel == 1:
                lines.append(f'{indent}{targets[0]} = _real({name}, "{fn}", "{name}")')
                continue
            rows, cols = self.in_shape[i]
            matrix = f", {(rows, cols)!r}" if rows > 1 and cols > 1 else ""
            check = f'_reals({name}, {numel}, "{fn}", "{name}"{matrix})'
            lines.append(f"{indent}{', '.join(targets)} = {check}" if numel else f"{indent}{check}")
        return lines

    def scalar_args(self) -> list[str]:
        """The input entries the algorithm reads (parameters of the IEEE body)."""
        return [
            f"a{i}_{p}"
            for i in range(len(self.in_names))
            for p in range(self.in_numel[i])
            if (i, p) in self.used
        ]


def default_docstring(f: Any) -> str:
    """A numpydoc docstring naming every input and output of ``f`` with its size."""
    lines = [f"Evaluate ``{f.name()}``.", "", "Parameters", "----------"]
    for i, name in enumerate(f.name_in()):
        lines.append(f"{name} : {_py_type(f.size1_in(i), f.size2_in(i))}")
    lines += ["", "Returns", "-------"]
    for i, name in enumerate(f.name_out()):
        lines.append(f"{name} : {_py_type(f.size1_out(i), f.size2_out(i))}")
    return "\n".join(lines)


def _py_type(rows: int, cols: int) -> str:
    if rows * cols == 1:
        return "float"
    if cols == 1 or rows == 1:
        return f"sequence of {rows * cols} float"
    return f"sequence of {rows * cols} float ({rows} x {cols}, column-major)"


def format_docstring(doc: str, indent: str) -> list[str]:
    """Lines of a triple-quoted docstring whose value is ``doc``.

    Parameters
    ----------
    doc : str
        The docstring's value (surrounding line breaks are stripped; escaped with
        :func:`regfb_codegen.core.escape.py_docstring`, so it cannot end early).
    indent : str
        Prefix of every line.

    Returns
    -------
    list of str
        The source lines, the quotes included.
    """
    body = py_docstring(doc.strip("\n")).split("\n")
    if len(body) == 1:
        return [f'{indent}"""{body[0]}"""']
    lines = [f'{indent}"""{body[0]}']
    lines += [f"{indent}{line}".rstrip() for line in body[1:]]
    lines.append(f'{indent}"""')
    return lines


def emit_function(f: Any, name: str | None = None, *, docstring: str | None = None) -> str:
    """Emit the Python source of one CasADi SX function.

    Parameters
    ----------
    f : casadi.Function
        An SX function (``f.is_a("SXFunction")``) without free variables.
    name : str, optional
        Name of the emitted function; default ``f.name()``.
    docstring : str, optional
        Docstring of the emitted function; default :func:`default_docstring`.

    Returns
    -------
    str
        Source of ``def <name>(...)`` plus its IEEE fallback ``_<name>_ieee``; both need the
        names defined in :data:`RUNTIME`. See the module docstring for the calling convention.

    Raises
    ------
    GenerationError
        For an MX function, free variables, an unsupported operation (the message names it)
        or input/output names that are not usable identifiers.
    """
    alg = _Algorithm(f)
    name = name or f.name()
    if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_"):
        raise GenerationError(f"cannot emit a Python function named {name!r}")
    doc = docstring if docstring is not None else default_docstring(f)
    ind, ind2 = "    ", "        "
    fast, fast_out = alg.body(_FAST_TEMPLATES, ind2)
    ieee, ieee_out = alg.body(_IEEE_TEMPLATES, ind)
    scalars = alg.scalar_args()
    ieee_name = f"_{name}_ieee"
    lines = [f"def {name}({', '.join(alg.in_names)}):"]
    lines += format_docstring(doc, ind)
    lines += alg.unpack(name, ind)
    call_ieee = f"{ieee_name}({', '.join(scalars)})"
    if fast:
        lines.append(f"{ind}try:")
        lines += fast
        lines.append(f"{ind}except _ARITH:")
        lines.append(f"{ind2}return {call_ieee}")
    lines.append(f"{ind}return {alg.result(fast_out)}")
    lines += ["", ""]
    lines.append(f"def {ieee_name}({', '.join(scalars)}):")
    lines.append(f'{ind}"""``{name}`` with C/IEEE results where the fast body raised."""')
    lines += ieee
    lines.append(f"{ind}return {alg.result(ieee_out)}")
    return "\n".join(lines) + "\n"


def emit_module(
    functions: Mapping[str, Any] | Sequence[Any],
    *,
    header: str = "",
    docstring: str = "Functions emitted by regfb_codegen.emit.pyemit (standard library only).",
    docstrings: Mapping[str, str] | None = None,
) -> str:
    """Emit a self-contained Python module evaluating several CasADi SX functions.

    Parameters
    ----------
    functions : mapping of str to casadi.Function, or sequence of casadi.Function
        Emitted name -> function (a sequence uses each function's own name).
    header : str, optional
        Comment lines placed first (each should start with ``#``).
    docstring : str, optional
        Module docstring.
    docstrings : mapping of str to str, optional
        Docstring of each emitted function, by emitted name.

    Returns
    -------
    str
        Module source; it imports only :mod:`math`.
    """
    items = (
        list(functions.items())
        if isinstance(functions, Mapping)
        else [(f.name(), f) for f in functions]
    )
    docstrings = docstrings or {}
    parts = []
    if header:
        parts.append(header.rstrip("\n") + "\n")
    parts.append("\n".join(format_docstring(docstring, "")) + "\n")
    parts.append(f"__all__ = {[n for n, _ in items]!r}\n")
    parts.append(RUNTIME)
    for n, f in items:
        parts.append(emit_function(f, n, docstring=docstrings.get(n)))
    return "\n\n".join(parts)


def compile_function(f: Any, name: str | None = None) -> Callable[..., tuple]:
    """Emit ``f`` and return the resulting Python callable (no file is written).

    Parameters
    ----------
    f : casadi.Function
        An SX function.
    name : str, optional
        Name of the emitted function; default ``f.name()``.

    Returns
    -------
    callable
        The emitted function (see the module docstring for its calling convention).
    """
    name = name or f.name()
    source = RUNTIME + "\n\n" + emit_function(f, name)
    namespace: dict[str, Any] = {"__name__": f"regfb_pyemit_{name}"}
    exec(compile(source, f"<pyemit {name}>", "exec"), namespace)
    return namespace[name]
