"""Safe expressions of a spec: parsed with :mod:`ast`, never ``eval``.

A spec carries small formulas: constant numbers such as ``pi/15`` or ``2*pi/0.4``, the
time-varying part of the trajectory (Eqs. 48-49) as expressions of ``t``, and region functions
``h(r)`` as expressions of ``r1..r_nr`` (Eqs. 18-19). This module parses such text with
``ast.parse(text, mode="eval")`` and accepts only a strict whitelist of syntax:

- numeric literals (``int`` and ``float``; not ``bool``, ``complex`` or strings),
- the names given by the caller (``allowed``) and the constants ``pi`` and ``e``,
- unary ``+`` / ``-`` and binary ``+ - * / **``, parentheses,
- calls, by plain name and with positional arguments only, of the functions in
  :data:`FUNCTIONS`.

Anything else raises :class:`~regfb_codegen.errors.ExpressionError` whose message names the
offending token. The validated tree is converted into a small private tree of tuples that is then
interpreted by three back ends: CasADi (:meth:`Expression.casadi`), SymPy
(:meth:`Expression.sympy`) and the standard library's :mod:`math` (:meth:`Expression.evaluate`).
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from regfb_codegen.core import reproducible as crm
from regfb_codegen.core.escape import describe_char, message_text
from regfb_codegen.core.limits import MAX_EXPRESSION_DEPTH, MAX_EXPRESSION_LENGTH
from regfb_codegen.core.reproducible import correctly_rounded
from regfb_codegen.errors import ExpressionError

__all__ = [
    "Expression",
    "parse_expression",
    "constant_value",
    "FUNCTIONS",
    "CONSTANTS",
    "MAX_LENGTH",
    "MAX_DEPTH",
]

#: Whitelisted functions: name -> (minimum, maximum) number of arguments (``None`` = no maximum).
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "sin": (1, 1),
    "cos": (1, 1),
    "tan": (1, 1),
    "asin": (1, 1),
    "acos": (1, 1),
    "atan": (1, 1),
    "atan2": (2, 2),
    "sinh": (1, 1),
    "cosh": (1, 1),
    "tanh": (1, 1),
    "exp": (1, 1),
    "log": (1, 1),
    "sqrt": (1, 1),
    "abs": (1, 1),
    "min": (2, None),
    "max": (2, None),
    "floor": (1, 1),
    "ceil": (1, 1),
    "sign": (1, 1),
}

#: Named constants.
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}

#: A character no whitelisted expression needs (the check after parsing catches comments, the
#: NFKC-folded non-ASCII letters Python accepts in names, form feeds, line separators, ...).
_ALIEN_CHAR = r"[^A-Za-z0-9_.+\-*/(), \t\n\r]"


def _char_name(ch: str) -> str:
    return ("'" + ch + "' " if ch.isprintable() else "") + describe_char(ch)


#: Longest accepted expression text, in characters (a cap of :mod:`regfb_codegen.core.limits`).
MAX_LENGTH = MAX_EXPRESSION_LENGTH

#: Deepest accepted syntax tree (each operator or call adds one level).
MAX_DEPTH = MAX_EXPRESSION_DEPTH

# The private tree: ("num", value) | ("const", name) | ("sym", name) | ("neg", a) | ("pos", a)
# | ("add" | "sub" | "mul" | "div" | "pow", a, b) | ("call", name, (args...)).
_Node = tuple[Any, ...]

_BINOPS: dict[type[ast.operator], tuple[str, str]] = {
    ast.Add: ("add", "+"),
    ast.Sub: ("sub", "-"),
    ast.Mult: ("mul", "*"),
    ast.Div: ("div", "/"),
    ast.Pow: ("pow", "**"),
}
_UNARYOPS: dict[type[ast.unaryop], str] = {ast.USub: "neg", ast.UAdd: "pos"}

# Human names of rejected syntax, used in the error message together with the source text.
_REJECTED: dict[type[ast.AST], str] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression",
    ast.Tuple: "tuple",
    ast.List: "list",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.JoinedStr: "f-string",
    ast.NamedExpr: "assignment expression",
    ast.Starred: "starred argument",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slice",
}


def _short(text: str, limit: int = 60) -> str:
    """Return ``text`` cut to ``limit`` characters (with an ellipsis) for messages."""
    text = message_text(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Validator:
    """Checks a Python syntax tree against the whitelist and converts it to the private tree."""

    def __init__(self, text: str, allowed: tuple[str, ...]) -> None:
        self.text = text
        self.allowed = allowed
        self.allowed_set = frozenset(allowed)
        self.used: set[str] = set()

    def _segment(self, node: ast.AST) -> str:
        seg = ast.get_source_segment(self.text, node)
        return _short(seg if seg is not None else type(node).__name__)

    def _allowed_list(self) -> str:
        return ", ".join([*self.allowed, *CONSTANTS, *FUNCTIONS])

    def _fail(self, message: str) -> ExpressionError:
        return ExpressionError(f"invalid expression '{_short(self.text)}': {message}")

    def convert(self, node: ast.AST) -> _Node:
        """Return the private tree of the (whitelisted) ``node`` or raise ExpressionError."""
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool):
                raise self._fail(f"boolean '{self._segment(node)}' is not allowed")
            if isinstance(value, int):
                try:
                    float(value)
                except OverflowError:
                    raise self._fail(f"number '{self._segment(node)}' is too large") from None
                return ("num", value)
            if isinstance(value, float):
                if not math.isfinite(value):
                    raise self._fail(f"number '{self._segment(node)}' is not finite")
                return ("num", value)
            kind = {
                str: "string",
                bytes: "bytes",
                complex: "complex number",
            }.get(type(value), type(value).__name__)
            raise self._fail(f"{kind} '{self._segment(node)}' is not allowed")
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            op = _UNARYOPS.get(type(node.op))
            if op is None:
                symbol = {ast.Not: "not", ast.Invert: "~"}.get(type(node.op), "?")
                raise self._fail(f"operator '{symbol}' in '{self._segment(node)}' is not allowed")
            return (op, self.convert(node.operand))
        if isinstance(node, ast.BinOp):
            entry = _BINOPS.get(type(node.op))
            left = self.convert(node.left)
            if entry is None:
                symbol = {
                    ast.FloorDiv: "//",
                    ast.Mod: "%",
                    ast.MatMult: "@",
                    ast.BitAnd: "&",
                    ast.BitOr: "|",
                    ast.BitXor: "^",
                    ast.LShift: "<<",
                    ast.RShift: ">>",
                }.get(type(node.op), "?")
                hint = " (use ** for powers)" if symbol == "^" else ""
                raise self._fail(
                    f"operator '{symbol}' in '{self._segment(node)}' is not allowed{hint}"
                )
            return (entry[0], left, self.convert(node.right))
        if isinstance(node, ast.Call):
            return self._call(node)
        what = _REJECTED.get(type(node), f"syntax '{type(node).__name__}'")
        if isinstance(node, ast.Attribute):
            # name the innermost offending token first (e.g. ``__import__`` in ``__import__.x``)
            self.convert(node.value)
            raise self._fail(f"{what} '.{node.attr}' in '{self._segment(node)}' is not allowed")
        if isinstance(node, ast.Subscript):
            self.convert(node.value)
        raise self._fail(f"{what} '{self._segment(node)}' is not allowed")

    def _name(self, node: ast.Name) -> _Node:
        name = node.id
        if name in self.allowed_set:
            self.used.add(name)
            return ("sym", name)
        if name in CONSTANTS:
            return ("const", name)
        if name in FUNCTIONS:
            raise self._fail(f"function '{name}' must be called, e.g. '{name}(...)'")
        raise self._fail(f"unknown name '{name}' (allowed: {self._allowed_list()})")

    def _call(self, node: ast.Call) -> _Node:
        func = node.func
        if not isinstance(func, ast.Name):
            self.convert(func)  # raises with the offending token (attribute, subscript, ...)
            raise self._fail(
                f"call of '{self._segment(func)}' is not allowed (only functions called by name)"
            )
        name = func.id
        if name not in FUNCTIONS:
            if name in self.allowed_set or name in CONSTANTS:
                raise self._fail(f"'{name}' is not a function")
            raise self._fail(f"unknown name '{name}' (allowed: {self._allowed_list()})")
        if node.keywords:
            kw = node.keywords[0]
            raise self._fail(
                f"keyword argument '{self._segment(kw)}' in call of '{name}' is not allowed"
            )
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self._fail(f"starred argument '{self._segment(arg)}' is not allowed")
        lo, hi = FUNCTIONS[name]
        count = len(node.args)
        if count < lo or (hi is not None and count > hi):
            if hi is None:
                want = f"at least {lo} arguments"
            elif lo == hi:
                want = f"{lo} argument" + ("s" if lo != 1 else "")
            else:
                want = f"{lo} to {hi} arguments"
            raise self._fail(f"function '{name}' takes {want}, found {count}")
        return ("call", name, tuple(self.convert(a) for a in node.args))


def _depth(tree: ast.AST) -> int:
    """Return the depth of ``tree`` (iteratively, so that deep trees cannot overflow the stack)."""
    deepest = 0
    stack: list[tuple[ast.AST, int]] = [(tree, 1)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        if deepest > MAX_DEPTH:
            return deepest
        stack.extend((child, level + 1) for child in ast.iter_child_nodes(node))
    return deepest


# ----------------------------------------------------------------------------- back ends
class _Backend:
    """Operations used by :func:`_interpret`; one instance per target (CasADi, SymPy)."""

    name: str = ""

    def num(self, value: int | float) -> Any:
        raise NotImplementedError

    def const(self, name: str) -> Any:
        raise NotImplementedError

    def binop(self, op: str, a: Any, b: Any) -> Any:
        if op == "add":
            return a + b
        if op == "sub":
            return a - b
        if op == "mul":
            return a * b
        if op == "div":
            return a / b
        return a**b

    def call(self, name: str, args: list[Any]) -> Any:
        raise NotImplementedError


def _math_sign(x: float) -> float:
    return float((x > 0) - (x < 0)) if not math.isnan(x) else math.nan


# The functions of :meth:`Expression.evaluate`: correctly rounded (regfb_codegen.core.reproducible),
# so that a constant of a spec has the same value on every machine.
_MATH_FUNCS: dict[str, Callable[..., float]] = {
    "sin": crm.sin,
    "cos": crm.cos,
    "tan": crm.tan,
    "asin": crm.asin,
    "acos": crm.acos,
    "atan": crm.atan,
    "atan2": crm.atan2,
    "sinh": crm.sinh,
    "cosh": crm.cosh,
    "tanh": crm.tanh,
    "exp": crm.exp,
    "log": crm.log,
    "sqrt": math.sqrt,
    "abs": math.fabs,
    "min": min,
    "max": max,
    "floor": lambda x: float(math.floor(x)),
    "ceil": lambda x: float(math.ceil(x)),
    "sign": _math_sign,
}


class _CasadiBackend(_Backend):
    name = "casadi"

    def __init__(self) -> None:
        import casadi as ca

        self.ca = ca
        self.funcs: dict[str, Callable[..., Any]] = {
            "sin": ca.sin,
            "cos": ca.cos,
            "tan": ca.tan,
            "asin": ca.asin,
            "acos": ca.acos,
            "atan": ca.atan,
            "atan2": ca.atan2,
            "sinh": ca.sinh,
            "cosh": ca.cosh,
            "tanh": ca.tanh,
            "exp": ca.exp,
            "log": ca.log,
            "sqrt": ca.sqrt,
            "abs": ca.fabs,
            "min": ca.fmin,
            "max": ca.fmax,
            "floor": ca.floor,
            "ceil": ca.ceil,
            "sign": ca.sign,
        }

    def num(self, value: int | float) -> Any:
        return self.ca.DM(float(value))

    def const(self, name: str) -> Any:
        return self.ca.DM(CONSTANTS[name])

    def binop(self, op: str, a: Any, b: Any) -> Any:
        if op == "pow" and all(isinstance(v, self.ca.DM) and v.numel() == 1 for v in (a, b)):
            return self.ca.DM(correctly_rounded("POW", float(a), float(b)))  # see call()
        return super().binop(op, a, b)

    def call(self, name: str, args: list[Any]) -> Any:
        func = self.funcs[name]
        if name in ("min", "max"):
            out = args[0]
            for a in args[1:]:
                out = func(out, a)
            return out
        op = _CR_OPS.get(name)
        if op is not None and all(isinstance(v, self.ca.DM) and v.numel() == 1 for v in args):
            # a constant subexpression: fold it correctly rounded here rather than let CasADi
            # fold it with the C library (whose last bit depends on the CPU); the value lands in
            # generated code (regfb_codegen.core.reproducible)
            return self.ca.DM(correctly_rounded(op, *(float(v) for v in args)))
        return func(*args)


#: Functions of the expression language folded by :func:`correctly_rounded` when constant.
_CR_OPS = {"sin": "SIN", "cos": "COS", "tan": "TAN", "asin": "ASIN", "acos": "ACOS",
           "atan": "ATAN", "atan2": "ATAN2", "sinh": "SINH", "cosh": "COSH", "tanh": "TANH",
           "exp": "EXP", "log": "LOG"}


class _SympyBackend(_Backend):
    name = "sympy"

    def __init__(self) -> None:
        import sympy as sp

        self.sp = sp
        self.funcs: dict[str, Callable[..., Any]] = {
            "sin": sp.sin,
            "cos": sp.cos,
            "tan": sp.tan,
            "asin": sp.asin,
            "acos": sp.acos,
            "atan": sp.atan,
            "atan2": sp.atan2,
            "sinh": sp.sinh,
            "cosh": sp.cosh,
            "tanh": sp.tanh,
            "exp": sp.exp,
            "log": sp.log,
            "sqrt": sp.sqrt,
            "abs": sp.Abs,
            "min": sp.Min,
            "max": sp.Max,
            "floor": sp.floor,
            "ceil": sp.ceiling,
            "sign": sp.sign,
        }

    def num(self, value: int | float) -> Any:
        return self.sp.Integer(value) if isinstance(value, int) else self.sp.Float(value)

    def const(self, name: str) -> Any:
        return {"pi": self.sp.pi, "e": self.sp.E}[name]

    def call(self, name: str, args: list[Any]) -> Any:
        return self.funcs[name](*args)


def _interpret(node: _Node, env: Mapping[str, Any], backend: _Backend) -> Any:
    """Evaluate the private tree ``node`` with ``backend``; symbols are looked up in ``env``."""
    tag = node[0]
    if tag == "num":
        return backend.num(node[1])
    if tag == "const":
        return backend.const(node[1])
    if tag == "sym":
        try:
            return env[node[1]]
        except KeyError:
            raise ExpressionError(f"no value given for symbol '{node[1]}'") from None
    if tag == "neg":
        return -_interpret(node[1], env, backend)
    if tag == "pos":
        return _interpret(node[1], env, backend)
    if tag == "call":
        return backend.call(node[1], [_interpret(a, env, backend) for a in node[2]])
    return backend.binop(tag, _interpret(node[1], env, backend), _interpret(node[2], env, backend))


_MathFn = Callable[[Mapping[str, float]], float]


def _compile_math(node: _Node) -> _MathFn:
    """Compile the private tree into nested closures evaluated with :mod:`math` (no ``eval``).

    Used by :meth:`Expression.evaluate`, which the loader calls thousands of times per spec to
    sample the trajectory; the closures are several times faster than :func:`_interpret`.
    """
    tag = node[0]
    if tag in ("num", "const"):
        value = float(node[1]) if tag == "num" else CONSTANTS[node[1]]
        return lambda env: value
    if tag == "sym":
        name = node[1]
        return lambda env: env[name]
    if tag == "pos":
        return _compile_math(node[1])
    if tag == "neg":
        f = _compile_math(node[1])
        return lambda env: -f(env)
    if tag == "call":
        name = node[1]
        fn = _MATH_FUNCS[name]
        args = [_compile_math(a) for a in node[2]]
        if len(args) == 1:
            (g,) = args
            return lambda env: fn(g(env))
        if len(args) == 2:
            g, h = args
            return lambda env: fn(g(env), h(env))
        return lambda env: fn(*[a(env) for a in args])
    a, b = _compile_math(node[1]), _compile_math(node[2])
    if tag == "add":
        return lambda env: a(env) + b(env)
    if tag == "sub":
        return lambda env: a(env) - b(env)
    if tag == "mul":
        return lambda env: a(env) * b(env)
    if tag == "div":
        return lambda env: a(env) / b(env)
    return lambda env: crm.pow(a(env), b(env))  # real result or ValueError, never complex


_CASADI: _CasadiBackend | None = None
_SYMPY: _SympyBackend | None = None


# ----------------------------------------------------------------------------- public API
@dataclass(frozen=True)
class Expression:
    """A validated expression.

    Attributes
    ----------
    text : str
        The source text (stripped).
    symbols : tuple of str
        The free symbols the expression uses, in the order of the ``allowed`` list it was parsed
        with.
    allowed : tuple of str
        The symbols it was allowed to use.
    """

    text: str
    symbols: tuple[str, ...]
    allowed: tuple[str, ...] = ()
    _tree: _Node = field(default=("num", 0), repr=False, compare=False)
    _fn: _MathFn | None = field(default=None, repr=False, compare=False)

    def casadi(self, env: Mapping[str, Any]) -> Any:
        """Return the expression as a CasADi expression.

        Parameters
        ----------
        env : mapping of str to casadi.SX or casadi.MX
            A value for every symbol in :attr:`symbols`.

        Returns
        -------
        casadi.SX or casadi.MX
            ``MX`` when any value of ``env`` is ``MX``, otherwise ``SX``.
        """
        global _CASADI
        if _CASADI is None:
            _CASADI = _CasadiBackend()
        ca = _CASADI.ca
        out = _interpret(self._tree, env, _CASADI)
        target = ca.MX if any(isinstance(v, ca.MX) for v in env.values()) else ca.SX
        if not isinstance(out, (ca.SX, ca.MX)):
            out = target(out)
        return out

    def sympy(self, env: Mapping[str, Any]) -> Any:
        """Return the expression as a SymPy expression.

        Parameters
        ----------
        env : mapping of str to sympy.Expr
            A value for every symbol in :attr:`symbols`.

        Returns
        -------
        sympy.Expr
            Integer literals become exact integers, ``pi`` and ``e`` the exact constants.
        """
        global _SYMPY
        if _SYMPY is None:
            _SYMPY = _SympyBackend()
        return _SYMPY.sp.sympify(_interpret(self._tree, env, _SYMPY))

    def evaluate(self, env: Mapping[str, float] | None = None) -> float:
        """Return the value of the expression, computed with :mod:`math` only.

        Parameters
        ----------
        env : mapping of str to float, optional
            A value for every symbol in :attr:`symbols`.

        Returns
        -------
        float
            The value (may be ``nan`` or ``inf`` if an input is).

        Raises
        ------
        ExpressionError
            On a domain error (``log(-1)``, ``sqrt(-1)``), a division by zero or an overflow.
        """
        fn = self._fn
        if fn is None:
            fn = _compile_math(self._tree)
            object.__setattr__(self, "_fn", fn)
        try:
            return float(fn(env or {}))
        except KeyError as exc:
            raise ExpressionError(f"no value given for symbol '{exc.args[0]}'") from None
        except ZeroDivisionError:
            raise ExpressionError(
                f"cannot evaluate '{_short(self.text)}'{_at(env)}: division by zero"
            ) from None
        except OverflowError:
            raise ExpressionError(
                f"cannot evaluate '{_short(self.text)}'{_at(env)}: the result is too large"
            ) from None
        except (ValueError, TypeError) as exc:
            if isinstance(exc, ExpressionError):
                raise
            raise ExpressionError(
                f"cannot evaluate '{_short(self.text)}'{_at(env)}: math domain error"
            ) from None

    def __str__(self) -> str:
        return self.text


def _at(env: Mapping[str, float] | None) -> str:
    if not env:
        return ""
    return " at " + ", ".join(f"{k} = {v:.6g}" for k, v in env.items())


def parse_expression(text: str, allowed: Sequence[str] = ()) -> Expression:
    """Parse and validate ``text`` against the whitelist.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"0.1*cos(0.4*t - pi/2)"``.
    allowed : sequence of str
        The free symbols it may use (e.g. ``["t"]`` or ``["r1", "r2", "q1", "q2"]``); they must be
        identifiers that are neither constants nor functions.

    Returns
    -------
    Expression
        The validated expression.

    Raises
    ------
    ExpressionError
        If ``text`` is not a string, too long, too deeply nested, does not parse, or uses anything
        outside the whitelist; the message names the offending token.
    ValueError
        If ``allowed`` contains a name that is not an identifier or that clashes with a constant
        or a function.
    """
    allowed_t = tuple(allowed)
    for name in allowed_t:
        if not isinstance(name, str) or not name.isidentifier() or name.startswith("__"):
            raise ValueError(f"allowed symbol {name!r} is not a valid identifier")
        if name in CONSTANTS or name in FUNCTIONS:
            raise ValueError(f"allowed symbol {name!r} clashes with a constant or a function")
    if isinstance(text, bool) or not isinstance(text, str):
        raise ExpressionError(f"expected an expression (a string), found {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(
            f"expression '{_short(text, 40)}' is too long: {len(text)} characters "
            f"(at most {MAX_LENGTH})"
        )
    stripped = text.strip()
    if not stripped:
        raise ExpressionError("expected an expression, found an empty string")
    source = " ".join(stripped.splitlines())  # YAML folded text may contain line breaks
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        col = exc.offset or 0
        near = message_text(source[col - 1 : col + 9]) if 0 < col <= len(source) else ""
        where = f" at column {col} near '{near}'" if near else ""
        raise ExpressionError(
            f"invalid expression '{_short(source)}': syntax error{where} ({exc.msg})"
        ) from None
    except (ValueError, MemoryError, RecursionError) as exc:
        raise ExpressionError(f"invalid expression '{_short(source)}': {exc}") from None
    depth = _depth(tree)
    if depth > MAX_DEPTH:
        raise ExpressionError(
            f"invalid expression '{_short(source)}': nested too deeply (more than {MAX_DEPTH} "
            "levels)"
        )
    validator = _Validator(source, allowed_t)
    node = validator.convert(tree.body)
    bad = re.search(_ALIEN_CHAR, stripped)
    if bad is not None:  # what ast accepts but the whitelist has no use for: comments, ...
        raise ExpressionError(
            f"invalid expression '{_short(source)}': character {_char_name(bad.group())} at "
            f"column {bad.start() + 1} is not allowed (an expression is made of ASCII letters, "
            "digits, '_', '.', '+', '-', '*', '/', ',', parentheses and spaces; comments are not "
            "allowed)"
        )
    symbols = tuple(s for s in allowed_t if s in validator.used)
    return Expression(
        text=stripped, symbols=symbols, allowed=allowed_t, _tree=node, _fn=_compile_math(node)
    )


Number = int | float


def constant_value(value: str | Number) -> float:
    """Return the value of a number or of an expression without free symbols.

    Parameters
    ----------
    value : str or int or float
        A number (not a boolean) or a constant expression such as ``"pi/15"`` or
        ``"2*pi/0.4"``.

    Returns
    -------
    float
        The finite value.

    Raises
    ------
    ExpressionError
        If ``value`` is neither, the expression is invalid or uses a symbol, or the value is NaN
        or infinite.
    """
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number, found a boolean ({str(value).lower()})")
    if isinstance(value, int):
        try:
            result = float(value)
        except OverflowError:
            raise ExpressionError(
                f"expected a finite number, found an integer of {len(str(value))} digits"
            ) from None
    elif isinstance(value, float):
        result = value
    elif isinstance(value, str):
        result = parse_expression(value, ()).evaluate({})
    else:
        raise ExpressionError(
            f"expected a number or a constant expression, found {type(value).__name__}"
        )
    if not math.isfinite(result):
        shown = f" ('{_short(value)}')" if isinstance(value, str) else ""
        raise ExpressionError(f"expected a finite number, found {result}{shown}")
    return result
