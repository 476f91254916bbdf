"""Platform-independent numerics for every number that decides a byte of a generated file.

NumPy hands matrix products, ``dot``, ``norm``, ``solve``, ``lstsq`` and ``matrix_rank`` to
BLAS/LAPACK, whose kernel is chosen at run time by the CPU (``OPENBLAS_CORETYPE`` shows it:
Haswell and Prescott kernels sum in different orders and give different last digits), and it
dispatches ``sin``, ``cos``, ``exp``, ``log`` and ``power`` of float64 arrays to SIMD code that
depends on the CPU's instruction set (AVX2, AVX-512). A generated folder must be byte-identical
on every machine, so the generator never uses either for a number it writes or for a number
that steers a search whose result it writes (inverse kinematics, base parameters, camera
matrices, fitted regions). It uses the functions of this module instead:

* sums are :func:`math.fsum` (correctly rounded: the result does not depend on the order of the
  terms), products and quotients are single IEEE operations, which are exact-rounded everywhere;
* linear solves are Gaussian elimination with partial pivoting written out in Python floats;
* least squares and rank decisions use modified Gram-Schmidt with :func:`math.fsum` dots;
* transcendental functions (:func:`sin`, :func:`cos`, :func:`exp`, :func:`log`, :func:`pow`,
  ...) are correctly rounded by MPFR (:mod:`gmpy2` in an IEEE binary64 context), never the C
  library's, whose last bit depends on the CPU (glibc picks an FMA variant where the CPU has
  FMA) and on the platform.

Results agree with NumPy's and the C library's to rounding (tested); they are *reproducible*:
they depend only on IEEE-754 basic operations, which every conforming CPU rounds correctly, and
on MPFR's correct rounding.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "correctly_rounded",
    "TRANSCENDENTAL",
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "log",
    "pow", "hypot",
    "dot",
    "norm",
    "matvec",
    "matmul",
    "solve",
    "elementwise",
    "row_sums",
    "ipow",
    "power",
    "rows_times",
    "independent_columns",
    "lstsq",
]


@functools.lru_cache(maxsize=1)
def _context() -> Any:
    import gmpy2

    ctx = gmpy2.ieee(64)
    ctx.trap_underflow = ctx.trap_overflow = ctx.trap_inexact = False
    ctx.trap_invalid = ctx.trap_erange = ctx.trap_divzero = False
    return ctx


@functools.lru_cache(maxsize=1)
def _funcs() -> dict[str, Callable[..., Any]]:
    """The operations as methods of one IEEE binary64 MPFR context (no global context switch per
    call)."""
    ctx = _context()
    return {
        "EXP": ctx.exp, "EXPM1": ctx.expm1, "LOG": ctx.log, "LOG1P": ctx.log1p,
        "POW": ctx.pow, "CONSTPOW": ctx.pow, "SIN": ctx.sin, "COS": ctx.cos, "TAN": ctx.tan,
        "ASIN": ctx.asin, "ACOS": ctx.acos, "ATAN": ctx.atan, "ATAN2": ctx.atan2,
        "SINH": ctx.sinh, "COSH": ctx.cosh, "TANH": ctx.tanh, "ASINH": ctx.asinh,
        "ACOSH": ctx.acosh, "ATANH": ctx.atanh, "HYPOT": ctx.hypot, "ERF": ctx.erf,
    }


_BINARY = frozenset({"POW", "CONSTPOW", "ATAN2", "HYPOT"})
#: Memo of correctly_rounded (golden vectors evaluate sin(q_i) in every function); bounded so a
#: long session stays small (about 150 bytes an entry).
_CACHE_SIZE = 200_000
_CACHE: dict[tuple[str, float, float, float, float], float] = {}


def correctly_rounded(name: str, x: float, y: float = 0.0) -> float:
    """The correctly rounded (to nearest) double of a transcendental operation.

    Parameters
    ----------
    name : str
        CasADi operation name without ``OP_``: ``"SIN"``, ``"COS"``, ``"EXP"``, ``"LOG"``,
        ``"POW"``, ``"ATAN2"``, ... (see the module docstring).
    x, y : float
        Operands (``y`` for the binary operations ``POW``, ``CONSTPOW``, ``ATAN2``, ``HYPOT``).

    Returns
    -------
    float
        What C99 returns for special values (``log(0) = -inf``, ``sqrt``-like domain errors give
        NaN, overflow gives ``inf``), else the exact value rounded to the nearest double.
    """
    key = (name, x, y, math.copysign(1.0, x), math.copysign(1.0, y))  # -0.0 is not 0.0 here
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    fun = _funcs()[name]
    # MPFR handles the special values as C99 Annex F does (pow(NaN, 0) = 1, log(0) = -inf, ...)
    out = float(fun(float(x), float(y))) if name in _BINARY else float(fun(float(x)))
    if len(_CACHE) < _CACHE_SIZE and x == x and y == y:
        _CACHE[key] = out
    return out


#: CasADi operation names (without ``OP_``) that :func:`correctly_rounded` evaluates.
TRANSCENDENTAL = frozenset({
    "EXP", "EXPM1", "LOG", "LOG1P", "POW", "CONSTPOW", "SIN", "COS", "TAN", "ASIN", "ACOS",
    "ATAN", "ATAN2", "SINH", "COSH", "TANH", "ASINH", "ACOSH", "ATANH", "HYPOT", "ERF"})


def _math_like(name: str) -> Callable[..., float]:
    """A correctly rounded counterpart of a :mod:`math` function that raises like it:
    ``ValueError`` for a domain error, ``OverflowError`` when a finite argument overflows."""
    def fun(*args: float) -> float:
        xs = [float(a) for a in args]
        out = correctly_rounded(name, *xs)
        if all(math.isfinite(v) for v in xs):
            if out != out:
                raise ValueError("math domain error")
            if math.isinf(out) and name not in ("LOG", "LOG1P", "ATANH", "POW"):
                raise OverflowError("math range error")
        return out
    fun.__name__ = name.lower()
    fun.__doc__ = f"Correctly rounded ``{name.lower()}`` (MPFR), raising like :mod:`math`."
    return fun


sin = _math_like("SIN")
cos = _math_like("COS")
tan = _math_like("TAN")
asin = _math_like("ASIN")
acos = _math_like("ACOS")
atan = _math_like("ATAN")
atan2 = _math_like("ATAN2")
sinh = _math_like("SINH")
cosh = _math_like("COSH")
tanh = _math_like("TANH")
exp = _math_like("EXP")
log = _math_like("LOG")
pow = _math_like("POW")  # noqa: A001 - the math name on purpose
hypot = _math_like("HYPOT")


def dot(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """``sum_k a_k b_k``, correctly rounded sum of the exact-rounded products.

    Parameters
    ----------
    a, b : array_like, shape (k,)
        Vectors of equal length.

    Returns
    -------
    float
    """
    return math.fsum(float(x) * float(y) for x, y in zip(a, b, strict=True))


def norm(v: Sequence[float] | np.ndarray) -> float:
    """Euclidean norm ``sqrt(sum v_k^2)`` (:func:`dot` of ``v`` with itself)."""
    return math.sqrt(dot(v, v))


def matvec(A: np.ndarray | Sequence[Sequence[float]], x: Sequence[float] | np.ndarray
           ) -> np.ndarray:
    """``A @ x`` with :func:`dot` per row; shape ``(rows,)``."""
    A = np.asarray(A, dtype=float)
    x = np.asarray(x, dtype=float).ravel()
    return np.array([dot(row, x) for row in A], dtype=float)


def matmul(A: np.ndarray | Sequence[Sequence[float]], B: np.ndarray | Sequence[Sequence[float]]
           ) -> np.ndarray:
    """``A @ B`` of two matrices with :func:`dot` per entry."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.ndim != 2 or B.ndim != 2 or A.shape[1] != B.shape[0]:
        raise ValueError(f"matmul: shapes {A.shape} and {B.shape} do not fit")
    Bt = B.T.copy()
    return np.array([[dot(row, col) for col in Bt] for row in A], dtype=float).reshape(
        A.shape[0], B.shape[1])


def solve(A: np.ndarray | Sequence[Sequence[float]], b: np.ndarray | Sequence[float]
          ) -> np.ndarray:
    """``x`` with ``A x = b``: Gaussian elimination with partial pivoting (ties to the lower
    row), in Python floats.

    Parameters
    ----------
    A : array_like, shape (k, k)
    b : array_like, shape (k,) or (k, m)

    Returns
    -------
    numpy.ndarray
        Shape of ``b``.

    Raises
    ------
    numpy.linalg.LinAlgError
        When a pivot is exactly zero (singular matrix), as :func:`numpy.linalg.solve` does.
    """
    M = [[float(v) for v in row] for row in np.asarray(A, dtype=float)]
    k = len(M)
    b_arr = np.asarray(b, dtype=float)
    vec = b_arr.ndim == 1
    R = ([[float(v)] for v in b_arr] if vec
         else [[float(v) for v in row] for row in b_arr.reshape(b_arr.shape[0], -1)])
    if any(len(row) != k for row in M) or len(R) != k:
        raise ValueError(f"solve: a {k}x{k} system needs {k} right-hand rows, found {len(R)}")
    for col in range(k):
        piv = max(range(col, k), key=lambda i: (abs(M[i][col]), -i))
        if M[piv][col] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        M[col], M[piv] = M[piv], M[col]
        R[col], R[piv] = R[piv], R[col]
        for i in range(col + 1, k):
            f = M[i][col] / M[col][col]
            if f != 0.0:
                M[i] = [M[i][j] - f * M[col][j] for j in range(k)]
                R[i] = [R[i][j] - f * R[col][j] for j in range(len(R[i]))]
    X = [[0.0] * len(R[0]) for _ in range(k)]
    for i in range(k - 1, -1, -1):
        for j in range(len(R[0])):
            s = math.fsum([R[i][j]] + [-M[i][c] * X[c][j] for c in range(i + 1, k)])
            X[i][j] = s / M[i][i]
    out = np.array(X, dtype=float)
    return out.ravel() if vec else out


def elementwise(fun: Callable[[float], float], x: ArrayLike) -> np.ndarray:
    """``fun`` applied to every entry of ``x`` (e.g. :func:`sin` of this module: one call per
    entry instead of NumPy's CPU-dispatched SIMD loops)."""
    arr = np.asarray(x, dtype=float)
    return np.array([fun(float(v)) for v in arr.ravel()], dtype=float).reshape(arr.shape)


def row_sums(X: np.ndarray) -> np.ndarray:
    """Sum over the last axis, adding the columns one after the other (a fixed order of IEEE
    additions, the same on every CPU; NumPy's ``sum`` may reorder by SIMD width)."""
    X = np.asarray(X, dtype=float)
    if X.shape[-1] == 0:
        return np.zeros(X.shape[:-1])
    out = X[..., 0].copy()
    for k in range(1, X.shape[-1]):
        out = out + X[..., k]
    return out


def ipow(x: np.ndarray | float, n: int) -> np.ndarray:
    """``x ** n`` for an integer ``n >= 0`` by repeated squaring with elementwise IEEE
    multiplications (NumPy's ``power`` may call CPU-dispatched SIMD code)."""
    if n < 0 or int(n) != n:
        raise ValueError(f"ipow: n must be an integer >= 0, found {n}")
    base = np.asarray(x, dtype=float)
    result = np.ones_like(base)
    n = int(n)
    first = True
    while n:
        if n & 1:
            result = base.copy() if first else result * base
            first = False
        n >>= 1
        if n:
            base = base * base
    return result


def power(x: np.ndarray | float, p: float) -> np.ndarray:
    """``x ** p`` elementwise: :func:`ipow` for an integer ``p >= 0``, else the correctly
    rounded ``pow`` per entry (C99 special values: NaN where there is no real result)."""
    if float(p).is_integer() and p >= 0:
        return ipow(x, int(p))
    return elementwise(lambda v: correctly_rounded("POW", v, float(p)), x)


def rows_times(P: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``P @ M.T`` (each row p of P mapped to M p) with a fixed order of elementwise IEEE
    operations: ``sum_k P[:, k] * M[i, k]`` added column by column."""
    P = np.asarray(P, dtype=float)
    M = np.asarray(M, dtype=float)
    if P.shape[-1] != M.shape[1]:
        raise ValueError(f"rows_times: shapes {P.shape} and {M.shape} do not fit")
    cols = []
    for i in range(M.shape[0]):
        acc = P[..., 0] * M[i, 0]
        for k in range(1, M.shape[1]):
            acc = acc + P[..., k] * M[i, k]
        cols.append(acc)
    return np.stack(cols, axis=-1)


def _orthonormal_residual(Q: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """``v`` minus its projection on the orthonormal columns ``Q`` (modified Gram-Schmidt,
    twice for stability)."""
    r = v.copy()
    for _ in range(2):
        for qk in Q:
            r = r - dot(qk, r) * qk
    return r


def independent_columns(W: np.ndarray, tol: float) -> list[int]:
    """Columns of ``W`` kept greedily in their natural order when they raise the rank: column j
    is kept when the norm of its residual after projection on the kept columns exceeds ``tol``.

    Parameters
    ----------
    W : numpy.ndarray, shape (rows, cols)
    tol : float
        Absolute threshold on the residual norm.

    Returns
    -------
    list of int
    """
    W = np.asarray(W, dtype=float)
    Q: list[np.ndarray] = []
    keep: list[int] = []
    for j in range(W.shape[1]):
        r = _orthonormal_residual(Q, W[:, j])
        nr = norm(r)
        if nr > tol:
            keep.append(j)
            Q.append(r / nr)
    return keep


def lstsq(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Least-squares solution ``X`` of ``A X = B`` for ``A`` of full column rank: QR by modified
    Gram-Schmidt (re-orthogonalised), then back substitution, all in :func:`dot`.

    Parameters
    ----------
    A : numpy.ndarray, shape (rows, k)
    B : numpy.ndarray, shape (rows, m)

    Returns
    -------
    numpy.ndarray, shape (k, m)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    k = A.shape[1]
    Q: list[np.ndarray] = []
    Rm = np.zeros((k, k))
    for j in range(k):
        v = A[:, j].copy()
        for _ in range(2):
            for i, qi in enumerate(Q):
                c = dot(qi, v)
                Rm[i, j] += c
                v = v - c * qi
        nv = norm(v)
        if nv == 0.0:
            raise np.linalg.LinAlgError("lstsq: A is rank deficient")
        Rm[j, j] = nv
        Q.append(v / nv)
    QtB = np.array([[dot(qi, B[:, c]) for c in range(B.shape[1])] for qi in Q])
    X = np.zeros((k, B.shape[1]))
    for i in range(k - 1, -1, -1):
        for c in range(B.shape[1]):
            s = math.fsum([QtB[i, c]] + [-Rm[i, m] * X[m, c] for m in range(i + 1, k)])
            X[i, c] = s / Rm[i, i]
    return X
