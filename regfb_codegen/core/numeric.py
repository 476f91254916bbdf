"""Low-overhead numeric evaluation of CasADi functions (shared by the simulation and the sensor
models)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["FastFunction", "bind_buffers"]


def bind_buffers(f: ca.Function, ins: Sequence[np.ndarray], outs: Sequence[np.ndarray]
                 ) -> tuple[ca.FunctionBuffer, Callable[[], None]]:
    """CasADi's evaluation buffer of ``f`` (``Function.buffer``) reading its inputs from ``ins``
    and writing its outputs into ``outs``.

    Parameters
    ----------
    f : casadi.Function
        The function.
    ins, outs : sequence of numpy.ndarray
        One contiguous float64 array per input / output, of ``f.nnz_in(i)`` / ``f.nnz_out(i)``
        entries (column-major nonzeros); they must outlive the buffer and keep their size.

    Returns
    -------
    buffer : casadi.FunctionBuffer
        Keep it alive as long as ``evaluate`` is called.
    evaluate : callable
        One evaluation: reads ``ins``, writes ``outs``.
    """
    buf, evaluate = f.buffer()
    # The stub declares set_arg(i, a, size) from the C++ signature; SWIG's buffer typemap takes
    # the size from the memoryview itself, so Python passes two arguments (casadi's docstring).
    for i, a in enumerate(ins):
        buf.set_arg(i, a.data)  # type: ignore[call-arg]
    for i, a in enumerate(outs):
        buf.set_res(i, a.data)  # type: ignore[call-arg]
    return buf, evaluate


class FastFunction:
    """Call a :class:`casadi.Function` through its buffer interface (~1 us overhead per call).

    A plain ``f(a, b, ...)`` call converts every argument to ``DM`` and costs ~40 us in Python; the
    buffer interface writes into preallocated NumPy arrays instead. Outputs are returned as *views*
    on the internal buffers: copy them before the next call if they must be kept.

    Parameters
    ----------
    f : casadi.Function
        Dense column-vector inputs and outputs.
    """

    def __init__(self, f: ca.Function) -> None:
        self.f = f
        self.ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        self._buf, self._trigger = bind_buffers(f, self.ins, self.outs)

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for dst, src in zip(self.ins, args, strict=True):
            dst[:] = src
        self._trigger()
        return self.outs
