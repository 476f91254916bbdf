"""Batch evaluation of CasADi functions on many samples at once, with ``Function.map``.

Every check of the lint evaluates the model's functions and the region functions on thousands of
samples; one mapped call per batch (the map cached per function and batch size) replaces a
Python loop over the samples.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["Evaluator"]


class Evaluator:
    """Column-wise evaluation of CasADi functions with ``Function.map`` (maps cached)."""

    def __init__(self) -> None:
        self._maps: dict[tuple[int, int], ca.Function] = {}

    def __call__(self, f: ca.Function, *args: Any) -> list[np.ndarray]:
        """Evaluate ``f`` on N samples.

        Parameters
        ----------
        f : casadi.Function
            The function, with column-vector inputs.
        *args : array_like
            One per input of ``f``: an (N, k) array (one row per sample) or a constant
            (broadcast to every sample).

        Returns
        -------
        list of numpy.ndarray
            Output j as (N, rows) for a column output, else (N, rows, cols).
        """
        arrs = [np.asarray(a, dtype=float) for a in args]
        N = max((a.shape[0] for a in arrs if a.ndim == 2), default=1)
        if N == 0:
            return [np.zeros((0, f.size1_out(j)) if f.size2_out(j) == 1 else
                             (0, f.size1_out(j), f.size2_out(j))) for j in range(f.n_out())]
        cols = []
        for j, a in enumerate(arrs):
            if a.ndim == 2:
                cols.append(ca.DM(a.T))
            else:
                v = np.broadcast_to(np.atleast_1d(a), (f.size1_in(j),))
                cols.append(ca.DM(np.tile(v[:, None], (1, N))))
        key = (id(f), N)
        fm = self._maps.get(key)
        if fm is None:
            fm = f.map(N)
            self._maps[key] = fm
        res = fm(*cols)
        results: list[Any] = list(res) if isinstance(res, (list, tuple)) else [res]
        out: list[np.ndarray] = []
        for j, r in enumerate(results):
            a = np.array(r)
            rows, c2 = f.size1_out(j), f.size2_out(j)
            if c2 == 1:
                out.append(a.T.reshape(N, rows))
            else:
                out.append(a.reshape(rows, N, c2).transpose(1, 0, 2))
        return out
