"""Reference evaluation of CasADi SX functions that gives the same bits on every machine.

The golden vectors written into a generated folder (``test/<prefix>_vectors.h``) and the states
found for them by inverse kinematics are numbers the generator *writes*, so they must not depend
on the machine that generates them. CasADi's own evaluation calls the C library for ``sin``,
``cos``, ``exp``, ``log``, ``pow``, ...; glibc chooses between an FMA and a non-FMA variant of
each at run time (measured: ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX`` changes 59 lines
of the 5.1 vectors header), other C libraries and other CPUs (aarch64) give other last bits,
and neither glibc's nor any other common libm is correctly rounded (glibc's ``sin`` differs from
the correctly rounded value for about 1 in 700 random arguments).

:class:`ReferenceFunction` runs the instruction list of an SX function itself, vectorized over
samples:

* ``+ - * /``, ``sqrt``, ``fabs``, ``floor``, ``ceil``, ``fmod``, ``copysign``, comparisons and
  selections are single IEEE-754 operations per entry (NumPy elementwise loops, never fused:
  every operation writes its own array), which are correctly rounded on every conforming CPU;
* every transcendental operation (``exp``, ``log``, ``pow``, trigonometric and hyperbolic
  functions, ``hypot``, ``erf``) is evaluated by MPFR through :mod:`gmpy2` in an IEEE binary64
  context: correctly rounded to nearest by MPFR's specification, subnormals included.

So the result depends only on the instruction list (the spec and the CasADi version) and is the
correctly rounded evaluation of each instruction. It agrees with CasADi's evaluation to the
libm's error (tested) and follows CasADi's C semantics for special values (``fmin``/``fmax``
ignore NaN, ``sign(-0.0) = -0.0``, ``if_else_zero(c, x)`` is ``x`` when ``c`` is non-zero,
including NaN), like :mod:`regfb_codegen.emit.pyemit`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from regfb_codegen.core.reproducible import TRANSCENDENTAL, correctly_rounded
from regfb_codegen.errors import GenerationError

__all__ = ["ReferenceFunction", "reference", "evaluate", "EXACT_BINARY", "EXACT_UNARY"]


#: The binary instructions NumPy evaluates exactly as the generated C does (IEEE-rounded
#: arithmetic, comparisons, selections), by CasADi operation name.
EXACT_BINARY: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "ADD": np.add, "SUB": np.subtract, "MUL": np.multiply, "DIV": np.divide,
    "FMOD": np.fmod, "COPYSIGN": np.copysign,
    "LT": lambda a, b: (a < b).astype(float), "LE": lambda a, b: (a <= b).astype(float),
    "EQ": lambda a, b: (a == b).astype(float), "NE": lambda a, b: (a != b).astype(float),
    "AND": lambda a, b: ((a != 0) & (b != 0)).astype(float),
    "OR": lambda a, b: ((a != 0) | (b != 0)).astype(float),
    "FMIN": lambda a, b: np.where((a <= b) | (b != b), a, b),
    "FMAX": lambda a, b: np.where((a >= b) | (b != b), a, b),
    "IF_ELSE_ZERO": lambda c, x: np.where(c != 0, x, 0.0),
}
#: The unary instructions NumPy evaluates exactly as the generated C does, by operation name.
EXACT_UNARY: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "NEG": np.negative, "SQRT": np.sqrt, "FABS": np.abs, "FLOOR": np.floor, "CEIL": np.ceil,
    "SQ": lambda a: a * a, "TWICE": lambda a: a + a, "INV": lambda a: 1.0 / a,
    "NOT": lambda a: (a == 0).astype(float),
    "SIGN": lambda a: np.where(a < 0, -1.0, np.where(a > 0, 1.0, a)),
    "ASSIGN": lambda a: a,
}


def _remainder(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    def one(x: float, y: float) -> float:
        try:
            return math.remainder(x, y)
        except ValueError:
            return math.nan

    return np.array([one(float(x), float(y)) for x, y in zip(a, b, strict=True)])


class ReferenceFunction:
    """A CasADi SX function evaluated instruction by instruction (see the module docstring).

    Parameters
    ----------
    f : casadi.Function
        An SX function without free variables.
    """

    def __init__(self, f: Any) -> None:
        import casadi as ca

        if not f.is_a("SXFunction"):
            raise GenerationError(f"function {f.name()!r}: the reference evaluator needs an SX "
                                  "function")
        names = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}
        self.f = f
        self.name = f.name()
        self.program: list[tuple[str, tuple[int, ...], tuple[int, ...], float]] = []
        for k in range(f.n_instructions()):
            op = names.get(f.instruction_id(k), f"?{f.instruction_id(k)}")
            if op not in EXACT_BINARY and op not in EXACT_UNARY and op not in TRANSCENDENTAL and \
                    op not in ("CONST", "INPUT", "OUTPUT", "REMAINDER"):
                raise GenerationError(f"function {self.name!r}: operation OP_{op} is not "
                                      "supported by the reference evaluator")
            const = float(f.instruction_constant(k)) if op == "CONST" else 0.0
            self.program.append((op, tuple(f.instruction_input(k)),
                                 tuple(f.instruction_output(k)), const))
        self.in_pos = [list(f.sparsity_in(i).find()) for i in range(f.n_in())]
        self.out_pos = [list(f.sparsity_out(i).find()) for i in range(f.n_out())]
        self.in_numel = [f.numel_in(i) for i in range(f.n_in())]
        self.out_numel = [f.numel_out(i) for i in range(f.n_out())]
        self.work = f.sz_w()

    def __call__(self, *inputs: np.ndarray | Sequence[float] | float) -> list[np.ndarray]:
        """Evaluate at ``count`` samples.

        Parameters
        ----------
        *inputs : array_like
            One per input of the function: shape ``(count, numel)`` with each sample's entries
            in CasADi's column-major dense order, or ``(numel,)`` / a number for one sample.

        Returns
        -------
        list of numpy.ndarray
            One ``(count, numel)`` array per output (column-major dense, structural zeros 0.0).
        """
        if len(inputs) != len(self.in_numel):
            raise ValueError(f"{self.name}: expected {len(self.in_numel)} inputs, found "
                             f"{len(inputs)}")
        arrs = []
        for i, v in enumerate(inputs):
            a = np.asarray(v, dtype=float)
            a = a.reshape(-1, self.in_numel[i]) if a.ndim < 2 else a
            if a.shape[1] != self.in_numel[i]:
                raise ValueError(f"{self.name}: input {self.f.name_in(i)!r} has "
                                 f"{a.shape[1]} entries per sample, expected {self.in_numel[i]}")
            arrs.append(a)
        count = max((a.shape[0] for a in arrs), default=1)  # one-sample inputs are broadcast
        arrs = [np.broadcast_to(a, (count, a.shape[1])) for a in arrs]
        w: list[np.ndarray | None] = [None] * self.work

        def arg(k: int) -> np.ndarray:
            v = w[k]
            if v is None:  # CasADi's instruction list writes a work entry before reading it
                raise GenerationError(f"{self.name}: work entry {k} read before it is written")
            return v

        outs = [np.zeros((count, n)) for n in self.out_numel]
        # One np.errstate for the whole program, not one per operation: entering and leaving the
        # context manager cost more than the operation itself on one sample (the golden vectors
        # of a 7-joint controller evaluate ~10^7 operations); the results are the same.
        with np.errstate(all="ignore"):
            self._run(arrs, count, w, outs, arg)
        return outs

    def _run(self, arrs: list[np.ndarray], count: int, w: list[np.ndarray | None],
             outs: list[np.ndarray], arg: Any) -> None:
        """The instruction loop of :meth:`__call__` (floating-point errors ignored: a 0/0 is NaN
        as in C)."""
        unary, binary = EXACT_UNARY, EXACT_BINARY
        for op, ins, res, const in self.program:
            if op in binary:
                w[res[0]] = binary[op](arg(ins[0]), arg(ins[1]))
            elif op in unary:
                w[res[0]] = unary[op](arg(ins[0]))
            elif op == "INPUT":
                i, nz = ins
                w[res[0]] = np.ascontiguousarray(arrs[i][:, self.in_pos[i][nz]])
            elif op == "CONST":
                w[res[0]] = np.full(count, const)
            elif op == "OUTPUT":
                i, nz = res
                outs[i][:, self.out_pos[i][nz]] = arg(ins[0])
            elif op == "REMAINDER":
                w[res[0]] = _remainder(arg(ins[0]), arg(ins[1]))
            else:
                a = arg(ins[0])
                b = arg(ins[1]) if len(ins) > 1 else np.zeros(count)
                w[res[0]] = np.array([correctly_rounded(op, float(x), float(y))
                                      for x, y in zip(a, b, strict=True)])


_FUNCTIONS: dict[int, ReferenceFunction] = {}


def reference(f: Any) -> ReferenceFunction:
    """The :class:`ReferenceFunction` of ``f`` (decoded once per function object)."""
    key = id(f)
    hit = _FUNCTIONS.get(key)
    if hit is None or hit.f is not f:
        hit = ReferenceFunction(f)
        _FUNCTIONS[key] = hit
    return hit


def evaluate(f: Any, *args: np.ndarray | Sequence[float] | float) -> list[np.ndarray]:
    """One sample of ``f`` by the reference evaluator, each output as a ``(rows, cols)`` array
    (the shape of ``numpy.array(f(*args)[k])`` for CasADi's own call).

    Parameters
    ----------
    f : casadi.Function
        An SX function.
    *args : array_like
        One value per input (a number, or the input's entries in column-major order).

    Returns
    -------
    list of numpy.ndarray
    """
    ref = reference(f)
    flat = [np.asarray(a, dtype=float).reshape(1, -1) for a in args]
    outs = ref(*flat)
    return [o[0].reshape(f.size2_out(k), f.size1_out(k)).T for k, o in enumerate(outs)]
