"""Low-overhead numeric evaluation of CasADi functions (shared by the simulation and the sensor
models)."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["FastFunction"]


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
        self._buf, self._trigger = f.buffer()
        for i, a in enumerate(self.ins):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self.outs):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for dst, src in zip(self.ins, args, strict=True):
            dst[:] = src
        self._trigger()
        return self.outs
