"""C99 source code from the instruction lists of CasADi SX functions, in double or float.

:func:`emit` prints one ``.c``/``.h`` pair for a list of SX functions, instruction by
instruction (``f.n_instructions()``, ``instruction_id/input/output/constant``), keeping the
work-vector indices CasADi assigns: each function has one local array ``<prefix>_real
w_[SZ_W]`` (``SZ_W = f.sz_w()``) and every instruction is one statement on it, e.g.
``w_[7] = w_[3] * w_[5];``. No heap, no static mutable state, no other local variables: the
functions are reentrant and need ``SZ_W * sizeof(<prefix>_real)`` bytes of stack.

One source, two precisions
--------------------------
The precision is chosen when the C is compiled, not when it is generated:

* ``-D<PREFIX>_SINGLE_PRECISION``: ``typedef float <prefix>_real``;
  ``-D<PREFIX>_DOUBLE_PRECISION``: ``typedef double <prefix>_real``; without either, the
  header's default (the ``real`` argument of :func:`emit`; ``double`` unless the spec says
  otherwise). Defining both is an ``#error``. After the header, exactly one is defined.
* Every literal is written twice, ``<PREFIX>_REAL_C(0.1, 0.1f)``: the double spelling is
  :func:`repr` (shortest round-trip, exact); the float spelling is the value rounded to
  float32 (round to nearest, as C's conversion does) printed with the fewest digits that read
  back as that float, with an ``f`` suffix. The preprocessor drops the other spelling, so a
  float build never sees a double literal. Values that overflow float32 become
  ``HUGE_VALF`` / ``-HUGE_VALF`` (+-inf: what rounding them to float gives, never an
  out-of-range literal); values below the smallest float subnormal become ``0.0f`` /
  ``-0.0f``. Infinite constants are ``HUGE_VAL``/``HUGE_VALF``, NaN is ``(double)NAN``/``NAN``.
* Math goes through private macros of the ``.c`` file (``<PREFIX>_SIN(x)`` is ``sin(x)`` or
  ``sinf(x)``, see :data:`MATH_FUNCTIONS`), so a float object references only the ``f``
  functions of libm.
* Comparisons and logic are converted explicitly, ``(<prefix>_real)(a < b)``; conditions are
  explicit comparisons, ``(c != <PREFIX>_ZERO ? x : <PREFIX>_ZERO)``; so the code is clean under
  ``-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion -Werror`` with
  gcc and clang in both precisions.

Calling convention of the emitted functions
-------------------------------------------
``int32_t <name>(const <prefix>_real <in0>[n0], ..., <prefix>_real <out0>[m0], ...)``: one
pointer per input (read only) then one per output (written), named as the CasADi arguments,
each ``rows * cols`` reals in **dense column-major** order (a scalar is a pointer to one real;
structurally zero input entries are ignored, structurally zero output entries are written as
``0``). Outputs must not overlap inputs. The return value is always ``0``. Sizes are macros of
the header: ``<NAME>_N_IN``, ``<NAME>_N_OUT``, ``<NAME>_SZ_W`` and ``<NAME>_<ARG>_SIZE``
(``<NAME>`` = the function's C name in upper case).

Numerics
--------
In double precision the emitted code performs CasADi's virtual-machine operations in CasADi's
order on IEEE doubles, one operation per statement, so results are bit-identical to
``f(...)`` in CasADi (same libm). The semantics follow the VM (the same choices
:mod:`regfb_codegen.emit.pyemit` reproduces): ``sq(x) = x*x``, ``twice(x) = x+x`` (bit-identical to
``2*x``), ``inv(x) = 1/x``, ``constpow``/``pow`` are C ``pow``, ``sign(x)`` is -1, 1 or ``x``
itself (``sign(-0.0) = -0.0``, ``sign(nan) = nan``), ``if_else_zero(c, x)`` is ``x`` when
``c != 0`` (NaN counts as true) else ``+0``, comparisons and logic give 1/0 with C truthiness.
``fmin``/``fmax`` are written as comparisons, ``(a <= b || b != b) ? a : b``: the result of
CasADi's VM (glibc's ``fmin``) including the first operand on a ``+-0`` tie, which C99 leaves
unspecified, so the same bits come out with any libm (newlib on a microcontroller too) and
any compiler. One statement per operation also means no contraction into FMA under clang's
default ``-ffp-contract=on``; the ``.c`` file sets ``#pragma STDC FP_CONTRACT OFF`` for clang,
and gcc needs ``-std=c99`` (which implies ``-ffp-contract=off``) or ``-ffp-contract=off``.
"""

from __future__ import annotations

import re
import struct
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from regfb_codegen.core.escape import c_comment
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
    "MATH_FUNCTIONS",
    "SUPPORTED_OPS",
    "RESERVED_NAMES",
    "emit",
    "double_literal",
    "float_literal",
    "real_literal",
    "CFunction",
    "decode",
]

#: CasADi operation -> (macro suffix, double function, float function, arity) of the C99
#: <math.h> function it calls. The ``.c`` file defines ``<PREFIX>_<suffix>(...)`` for each.
MATH_FUNCTIONS: dict[str, tuple[str, str, str, int]] = {
    "SQRT": ("SQRT", "sqrt", "sqrtf", 1),
    "EXP": ("EXP", "exp", "expf", 1),
    "EXPM1": ("EXPM1", "expm1", "expm1f", 1),
    "LOG": ("LOG", "log", "logf", 1),
    "LOG1P": ("LOG1P", "log1p", "log1pf", 1),
    "POW": ("POW", "pow", "powf", 2),
    "CONSTPOW": ("POW", "pow", "powf", 2),
    "SIN": ("SIN", "sin", "sinf", 1),
    "COS": ("COS", "cos", "cosf", 1),
    "TAN": ("TAN", "tan", "tanf", 1),
    "ASIN": ("ASIN", "asin", "asinf", 1),
    "ACOS": ("ACOS", "acos", "acosf", 1),
    "ATAN": ("ATAN", "atan", "atanf", 1),
    "ATAN2": ("ATAN2", "atan2", "atan2f", 2),
    "SINH": ("SINH", "sinh", "sinhf", 1),
    "COSH": ("COSH", "cosh", "coshf", 1),
    "TANH": ("TANH", "tanh", "tanhf", 1),
    "ASINH": ("ASINH", "asinh", "asinhf", 1),
    "ACOSH": ("ACOSH", "acosh", "acoshf", 1),
    "ATANH": ("ATANH", "atanh", "atanhf", 1),
    "FABS": ("FABS", "fabs", "fabsf", 1),
    "FLOOR": ("FLOOR", "floor", "floorf", 1),
    "CEIL": ("CEIL", "ceil", "ceilf", 1),
    "FMOD": ("FMOD", "fmod", "fmodf", 2),
    "REMAINDER": ("REMAINDER", "remainder", "remainderf", 2),
    "COPYSIGN": ("COPYSIGN", "copysign", "copysignf", 2),
    "HYPOT": ("HYPOT", "hypot", "hypotf", 2),
    "ERF": ("ERF", "erf", "erff", 1),
}

# Everything else, with {0}, {1} the operands (``w_[k]``), {R} the real type, {Z}/{O} zero/one.
_EXPRESSIONS: dict[str, str] = {
    "ASSIGN": "{0}",
    "ADD": "{0} + {1}",
    "SUB": "{0} - {1}",
    "MUL": "{0} * {1}",
    "DIV": "{0} / {1}",
    "NEG": "-{0}",
    "SQ": "{0} * {0}",
    "TWICE": "{0} + {0}",
    "INV": "{O} / {0}",
    "SIGN": "({0} < {Z} ? -{O} : ({0} > {Z} ? {O} : {0}))",
    "FMIN": "(({0} <= {1} || {1} != {1}) ? {0} : {1})",
    "FMAX": "(({0} >= {1} || {1} != {1}) ? {0} : {1})",
    "IF_ELSE_ZERO": "({0} != {Z} ? {1} : {Z})",
    "LT": "({R})({0} < {1})",
    "LE": "({R})({0} <= {1})",
    "EQ": "({R})({0} == {1})",
    "NE": "({R})({0} != {1})",
    "NOT": "({R})({0} == {Z})",
    "AND": "({R})({0} != {Z} && {1} != {Z})",
    "OR": "({R})({0} != {Z} || {1} != {Z})",
}

if set(MATH_FUNCTIONS) | set(_EXPRESSIONS) != set(ARITHMETIC_OPS):  # pragma: no cover
    raise ImportError("cemit does not translate exactly regfb_codegen.emit.ops.ARITHMETIC_OPS")


def _supported_ops() -> frozenset[int]:
    ops = casadi_ops()
    return frozenset(ops[k] for k in (*MATH_FUNCTIONS, *_EXPRESSIONS, *STRUCTURAL_OPS) if k in ops)


#: CasADi operation codes (``casadi.OP_*``) :func:`emit` translates (the same as pyemit's).
SUPPORTED_OPS: frozenset[int] = _supported_ops()

_C99_KEYWORDS = """auto break case char const continue default do double else enum extern float
for goto if inline int long register restrict return short signed sizeof static struct switch
typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split()

_MATH_H_NAMES = """acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1
frexp ilogb ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc
lgamma tgamma ceil floor nearbyint rint lrint llrint round lround llround trunc fmod remainder
remquo copysign nan nextafter nexttoward fdim fmax fmin fma j0 j1 jn y0 y1 yn gamma signgam drem
finite significand scalb isnan isinf isfinite isnormal signbit fpclassify isgreater
isgreaterequal isless islessequal islessgreater isunordered""".split()

_OTHER_RESERVED = """NAN INFINITY HUGE_VAL HUGE_VALF HUGE_VALL FP_NAN FP_INFINITE FP_ZERO
FP_SUBNORMAL FP_NORMAL FP_FAST_FMA MATH_ERRNO MATH_ERREXCEPT math_errhandling float_t double_t
errno main int8_t int16_t int32_t int64_t uint8_t uint16_t uint32_t uint64_t intptr_t uintptr_t
intmax_t uintmax_t size_t NULL""".split()

#: Names an input or output cannot have in emitted C (keywords, <math.h> and <stdint.h> names:
#: a parameter named ``sin`` would shadow the function the code calls).
RESERVED_NAMES: frozenset[str] = frozenset(
    _C99_KEYWORDS
    + _MATH_H_NAMES
    + [n + s for n in _MATH_H_NAMES for s in ("f", "l")]
    + _OTHER_RESERVED
)


# --------------------------------------------------------------------------------------------
# literals


def double_literal(value: float) -> str:
    """C spelling of a double: :func:`repr` (exact), ``HUGE_VAL`` for inf, ``(double)NAN``."""
    v = float(value)
    if v != v:
        return "(double)NAN"
    if v == float("inf"):
        return "HUGE_VAL"
    if v == float("-inf"):
        return "-HUGE_VAL"
    return repr(v)


def _to_float32(v: float) -> float:
    """``v`` rounded to float32 (round to nearest even); +-inf when it overflows."""
    try:
        return struct.unpack("<f", struct.pack("<f", v))[0]
    except OverflowError:
        return float("inf") if v > 0 else float("-inf")


def float_literal(value: float) -> str:
    """C spelling of ``value`` rounded to float32, shortest digits that read back the same.

    ``0.1`` -> ``0.1f``, ``2`` -> ``2.0f``, ``1e300`` -> ``HUGE_VALF``, ``-1e300`` ->
    ``-HUGE_VALF``, ``1e-300`` -> ``0.0f``, NaN -> ``NAN``.
    """
    v = float(value)
    if v != v:
        return "NAN"
    r = _to_float32(v)
    if r == float("inf"):
        return "HUGE_VALF"
    if r == float("-inf"):
        return "-HUGE_VALF"
    for digits in range(1, 10):
        text = f"{r:.{digits}g}"
        if _to_float32(float(text)) == r:
            break
    if not re.search(r"[.eE]", text):
        text += ".0"
    return text + "f"


def real_literal(value: float, prefix: str) -> str:
    """``<PREFIX>_REAL_C(<double>, <float>)``: the literal in both precisions."""
    return f"{prefix.upper()}_REAL_C({double_literal(value)}, {float_literal(value)})"


# --------------------------------------------------------------------------------------------
# decoding


@dataclass
class CFunction:
    """The decoded instruction list of one SX function, as :func:`emit` prints it.

    ``instructions`` holds ``(op name, inputs, outputs, constant)`` per CasADi instruction
    (``"INPUT"``: inputs ``(i, nz)``; ``"OUTPUT"``: outputs ``(i, nz)``; otherwise work
    indices). Tests may replace it with a hand-made list.
    """

    name: str
    in_names: list[str]
    out_names: list[str]
    in_numel: list[int]
    out_numel: list[int]
    in_pos: list[list[int]]
    out_pos: list[list[int]]
    sz_w: int
    instructions: list[tuple[str, tuple[int, ...], tuple[int, ...], float]]
    description: str = ""


def decode(f: Any, name: str | None = None, description: str = "") -> CFunction:
    """Decode the SX function ``f`` (checked) for :func:`emit`.

    Raises
    ------
    GenerationError
        For an MX function, free variables, an unsupported operation (named in the message),
        or argument names that are not usable C parameter names.
    """
    name = name or f.name()
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or name in RESERVED_NAMES:
        raise GenerationError(f"cannot emit a C function named {name!r}")
    if not f.is_a("SXFunction"):
        raise GenerationError(
            f"function {f.name()!r}: cemit needs an SX function (got {f.class_name()}); "
            "call .expand() on an MX function first"
        )
    if f.has_free():
        raise GenerationError(f"function {f.name()!r} has free variables: {f.get_free()}")
    names = {v: k for k, v in casadi_ops().items()}
    instructions = []
    top = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        op_key = names.get(op)
        if op_key in REJECTED_OPS:
            raise GenerationError(
                f"function {f.name()!r}: operation OP_{op_key} (instruction {k}): "
                f"{REJECTED_OPS[op_key]}"
            )
        if op_key is None or (
            op_key not in MATH_FUNCTIONS
            and op_key not in _EXPRESSIONS
            and op_key not in STRUCTURAL_OPS
        ):
            raise GenerationError(
                f"function {f.name()!r}: unsupported CasADi operation {op_name(op)} (code {op}) "
                f"at instruction {k}; cemit supports "
                + ", ".join(sorted([*MATH_FUNCTIONS, *_EXPRESSIONS]) + list(STRUCTURAL_OPS))
            )
        ins = tuple(int(i) for i in f.instruction_input(k))
        outs = tuple(int(i) for i in f.instruction_output(k))
        const = float(f.instruction_constant(k)) if op_key == "CONST" else 0.0
        slots = (() if op_key == "INPUT" else ins) + (() if op_key == "OUTPUT" else outs)
        top = max([top, *(s + 1 for s in slots)])
        instructions.append((op_key, ins, outs, const))
    what = f"function {f.name()!r}"
    in_names = [_check_name(n, f"{what} input") for n in f.name_in()]
    out_names = [_check_name(n, f"{what} output") for n in f.name_out()]
    if len(set(in_names) | set(out_names)) != len(in_names) + len(out_names):
        raise GenerationError(f"{what}: input/output names are not unique")
    return CFunction(
        name=name,
        in_names=in_names,
        out_names=out_names,
        in_numel=[int(f.numel_in(i)) for i in range(f.n_in())],
        out_numel=[int(f.numel_out(i)) for i in range(f.n_out())],
        in_pos=[[int(p) for p in f.sparsity_in(i).find()] for i in range(f.n_in())],
        out_pos=[[int(p) for p in f.sparsity_out(i).find()] for i in range(f.n_out())],
        sz_w=max(int(f.sz_w()), top),
        instructions=instructions,
        description=description,
    )


def _check_name(name: str, what: str) -> str:
    check_identifier(name, what)
    if name in RESERVED_NAMES or name.startswith("_"):
        raise GenerationError(f"{what}: {name!r} is reserved in C (keyword or <math.h> name)")
    return name


# --------------------------------------------------------------------------------------------
# printing


def _wrap_comment(lines: Sequence[str], indent: str = "") -> list[str]:
    out = [f"{indent}/*"]
    for line in lines:
        out.append(f"{indent} * {c_comment(line)}".rstrip())
    out.append(f"{indent} */")
    return out


class _Printer:
    def __init__(self, prefix: str) -> None:
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", prefix):
            raise GenerationError(f"prefix {prefix!r} is not a C identifier")
        self.prefix = prefix
        self.P = prefix.upper()
        self.real = f"{prefix}_real"
        self.zero = f"{self.P}_ZERO"
        self.one = f"{self.P}_ONE"

    def macro(self, fn: CFunction) -> str:
        return fn.name.upper()

    def params(self, fn: CFunction) -> list[str]:
        def decl(n: str, k: int) -> str:  # C has no zero-size array parameters
            return f"{self.real} {n}[{k}]" if k else f"{self.real}* {n}"

        ps = [f"const {decl(n, k)}" for n, k in zip(fn.in_names, fn.in_numel, strict=True)]
        ps += [decl(n, k) for n, k in zip(fn.out_names, fn.out_numel, strict=True)]
        return ps

    def signature(self, fn: CFunction) -> str:
        params = self.params(fn) or ["void"]
        one_line = f"int32_t {fn.name}({', '.join(params)})"
        if len(one_line) <= 96:
            return one_line
        return f"int32_t {fn.name}(\n    " + ",\n    ".join(params) + ")"

    def literal(self, value: float) -> str:
        return f"{self.P}_REAL_C({double_literal(value)}, {float_literal(value)})"

    def body(self, fn: CFunction) -> list[str]:
        fmt = {"R": self.real, "Z": self.zero, "O": self.one}
        lines: list[str] = []
        used_inputs: set[int] = set()
        written: set[tuple[int, int]] = set()
        for op, ins, outs, const in fn.instructions:
            if op == "INPUT":
                i, nz = ins
                used_inputs.add(i)
                lines.append(f"w_[{outs[0]}] = {fn.in_names[i]}[{fn.in_pos[i][nz]}];")
            elif op == "OUTPUT":
                i, nz = outs
                written.add((i, fn.out_pos[i][nz]))
                lines.append(f"{fn.out_names[i]}[{fn.out_pos[i][nz]}] = w_[{ins[0]}];")
            elif op == "CONST":
                lines.append(f"w_[{outs[0]}] = {self.literal(const)};")
            else:
                args = [f"w_[{j}]" for j in ins]
                if op in MATH_FUNCTIONS:
                    suffix, _, _, arity = MATH_FUNCTIONS[op]
                    expr = f"{self.P}_{suffix}({', '.join(args[:arity])})"
                else:
                    expr = _EXPRESSIONS[op].format(*args, **fmt)
                lines.append(f"w_[{outs[0]}] = {expr};")
        head = []
        if any(op not in ("OUTPUT",) for op, *_ in fn.instructions):
            head.append(f"{self.real} w_[{self.macro(fn)}_SZ_W];")
        head += [f"(void){n};" for i, n in enumerate(fn.in_names) if i not in used_inputs]
        tail = [
            f"{n}[{p}] = {self.zero};"
            for i, n in enumerate(fn.out_names)
            for p in range(fn.out_numel[i])
            if (i, p) not in written
        ]
        return head + lines + tail + ["return 0;"]

    def doc(self, fn: CFunction) -> list[str]:
        text = [f"{fn.name}: {fn.description}" if fn.description else f"{fn.name}."]
        lines = textwrap.wrap(text[0], 96)
        lines.append("")
        m = self.macro(fn)
        for title, names, numel in (
            ("Inputs (read only):", fn.in_names, fn.in_numel),
            ("Outputs (written):", fn.out_names, fn.out_numel),
        ):
            if names:
                lines.append(title)
                for n, k in zip(names, numel, strict=True):
                    lines.append(f"  {n}[{k}]  ({m}_{n.upper()}_SIZE)")
        lines.append(f"Returns 0. Stack: {m}_SZ_W reals (w_), no heap.")
        return _wrap_comment(lines)

    # files --------------------------------------------------------------------------------
    def header(self, fns: Sequence[CFunction], head: str, real: str, guard: str) -> str:
        P, R = self.P, self.real
        default = "SINGLE" if real == "float" else "DOUBLE"
        out = [head] if head else []
        out += [
            f"#ifndef {guard}",
            f"#define {guard}",
            "",
            *_wrap_comment(
                [
                    "Core functions printed by regfb_codegen.emit.cemit from the instruction lists of",
                    "CasADi SX functions: straight-line C99, one operation per statement, work",
                    "memory a local array per function (no heap, no static state, reentrant).",
                    "",
                    "Precision, chosen when compiling (one source for both):",
                    f"  -D{P}_SINGLE_PRECISION   {R} is float  (float literals, sinf, sqrtf, ...)",
                    f"  -D{P}_DOUBLE_PRECISION   {R} is double",
                    f"  neither                  the default below ({real})",
                    f"After this header exactly one of the two macros is defined. {P}_REAL_C(d, f)",
                    "is a literal in the selected precision (d: double spelling, f: float spelling).",
                    "",
                    "Calling convention: one pointer per input (read only), then one per output",
                    "(written), each rows*cols reals, dense column-major (a scalar is a pointer to",
                    "one real). Outputs must not overlap inputs. Every function returns 0.",
                    "Compile with -std=c99 or -ffp-contract=off (gcc) so that no operations are",
                    "fused: the double build then matches CasADi bit for bit.",
                ]
            ),
            "#include <stdint.h>",
            "",
            f"#if defined({P}_SINGLE_PRECISION) && defined({P}_DOUBLE_PRECISION)",
            f'#error "define at most one of {P}_SINGLE_PRECISION and {P}_DOUBLE_PRECISION"',
            "#endif",
            f"#if !defined({P}_SINGLE_PRECISION) && !defined({P}_DOUBLE_PRECISION)",
            f"#define {P}_{default}_PRECISION /* default precision of this file */",
            "#endif",
            "",
            f"#ifdef {P}_SINGLE_PRECISION",
            f"typedef float {R};",
            f"#define {P}_REAL_C(d, f) (f)",
            "#else",
            f"typedef double {R};",
            f"#define {P}_REAL_C(d, f) (d)",
            "#endif",
            "",
            "#ifdef __cplusplus",
            'extern "C" {',
            "#endif",
        ]
        for fn in fns:
            m = self.macro(fn)
            out.append("")
            out += [
                f"#define {m}_N_IN {len(fn.in_names)}",
                f"#define {m}_N_OUT {len(fn.out_names)}",
                f"#define {m}_SZ_W {max(fn.sz_w, 1)}",
            ]
            for n, k in zip(fn.in_names + fn.out_names, fn.in_numel + fn.out_numel, strict=True):
                out.append(f"#define {m}_{n.upper()}_SIZE {k}")
            out += self.doc(fn)
            out.append(self.signature(fn) + ";")
        out += [
            "",
            "#ifdef __cplusplus",
            '} /* extern "C" */',
            "#endif",
            "",
            f"#endif /* {guard} */",
        ]
        return "\n".join(out) + "\n"

    def source(self, fns: Sequence[CFunction], head: str, header_name: str) -> str:
        P = self.P
        out = [head] if head else []
        out += [
            *_wrap_comment(
                [
                    "Core functions (see the header). Each CasADi instruction is one statement",
                    "on the work array w_, with CasADi's work indices.",
                ]
            ),
            "#include <math.h>",
            "",
            f'#include "{header_name}"',
            "",
            "/* No contraction of a*b+c into fma (gcc: -std=c99 implies -ffp-contract=off). */",
            "#if defined(__clang__)",
            "#pragma STDC FP_CONTRACT OFF",
            "#endif",
            "",
            f"#define {self.zero} {P}_REAL_C(0.0, 0.0f)",
            f"#define {self.one} {P}_REAL_C(1.0, 1.0f)",
            "",
            "/* <math.h> functions of the selected precision. */",
        ]
        macros = {}
        for suffix, d, fl, arity in MATH_FUNCTIONS.values():
            macros[suffix] = (d, fl, arity)
        for single in (True, False):
            out.append(f"#ifdef {P}_SINGLE_PRECISION" if single else "#else")
            for suffix in sorted(macros):
                d, fl, arity = macros[suffix]
                params = "x" if arity == 1 else "x, y"
                out.append(f"#define {P}_{suffix}({params}) {fl if single else d}({params})")
        out.append("#endif")
        for fn in fns:
            out.append("")
            out.append(f"{self.signature(fn)} {{")
            out += [f"  {line}" for line in self.body(fn)]
            out.append("}")
        return "\n".join(out) + "\n"


def _check_macros(printer: _Printer, fns: Sequence[CFunction]) -> None:
    """Every macro the files define is defined once (names differing only in case clash)."""
    P = printer.P
    seen = {f"{P}_{s}" for s in ("REAL_C", "ZERO", "ONE", "SINGLE_PRECISION", "DOUBLE_PRECISION")}
    seen |= {f"{P}_{v[0]}" for v in MATH_FUNCTIONS.values()}
    for fn in fns:
        m = printer.macro(fn)
        names = [f"{m}_N_IN", f"{m}_N_OUT", f"{m}_SZ_W"]
        names += [f"{m}_{n.upper()}_SIZE" for n in fn.in_names + fn.out_names]
        for name in names:
            if name in seen:
                raise GenerationError(
                    f"function {fn.name!r}: macro {name} would be defined twice (names that "
                    "differ only in case, or a function name that extends another's)"
                )
            seen.add(name)


def emit(
    functions: Mapping[str, Any] | Sequence[Any],
    *,
    prefix: str,
    header_name: str | None = None,
    head_comment: str = "",
    real: str = "double",
    descriptions: Mapping[str, str] | None = None,
) -> tuple[str, str]:
    """Print the C99 source and header of several CasADi SX functions.

    Parameters
    ----------
    functions : mapping of str to casadi.Function, or sequence of casadi.Function
        C name -> SX function (a sequence uses each function's own name), in file order.
        Entries may also be :class:`CFunction` objects from :func:`decode`.
    prefix : str
        Prefix of the real type ``<prefix>_real`` and of the macros (``<PREFIX>_REAL_C``,
        ``<PREFIX>_SINGLE_PRECISION``, ...).
    header_name : str, optional
        File name of the header, included by the source; default ``<prefix>_core.h``.
    head_comment : str, optional
        A C comment placed first in both files (spec name, sha256, version, ...).
    real : {"double", "float"}
        Precision when neither ``<PREFIX>_SINGLE_PRECISION`` nor ``<PREFIX>_DOUBLE_PRECISION``
        is defined.
    descriptions : mapping of str to str, optional
        One-line documentation of each function, by C name.

    Returns
    -------
    (str, str)
        ``(source, header)``; deterministic.
    """
    if real not in ("double", "float"):
        raise GenerationError(f"real must be 'double' or 'float', not {real!r}")
    items = (
        list(functions.items())
        if isinstance(functions, Mapping)
        else [
            (f.name if isinstance(f, CFunction) else f.name(), f)
            for f in functions
        ]
    )
    descriptions = descriptions or {}
    decoded = []
    for n, f in items:
        fn = f if isinstance(f, CFunction) else decode(f, n, descriptions.get(n, ""))
        decoded.append(fn)
    names = [fn.name for fn in decoded]
    if len(set(names)) != len(names):
        raise GenerationError(f"function names are not unique: {names}")
    for fn in decoded:
        clash = set(fn.in_names + fn.out_names) & set(names)
        if clash:
            raise GenerationError(f"function {fn.name!r}: argument names {sorted(clash)} clash")
    printer = _Printer(prefix)
    _check_macros(printer, decoded)
    header_name = header_name or f"{prefix}_core.h"
    guard = re.sub(r"[^A-Za-z0-9]", "_", header_name).upper() + "_INCLUDED"
    source = printer.source(decoded, head_comment, header_name)
    header = printer.header(decoded, head_comment, real, guard)
    return source, header
