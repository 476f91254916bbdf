"""The feature-point blocks of the task symbols: ``x = [x_1; ...; x_m]`` and the same for ``x_d``.

The regions, potentials and weight factors of feature point i (Eqs. 20-27, 34-41, A.1-A.3) act on
its block ``x_i``; a per-point quantity (a weight ``w_i``, a visibility flag) is repeated over the
point's axes where it multiplies ``x``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.spec.types import Spec

__all__ = ["FeatureBlocks", "feature_blocks"]


@dataclass(frozen=True)
class FeatureBlocks:
    """``dims[i]`` = dim x_i, ``slices[i]`` its rows in ``x``; ``x``, ``x_d``: the blocks of the
    symbols ``x`` and ``x_d``."""

    dims: tuple[int, ...]
    slices: tuple[slice, ...]
    x: tuple[ca.SX, ...]
    x_d: tuple[ca.SX, ...]

    def per_axis(self, values: ca.SX) -> ca.SX:
        """A vector of one value per feature point repeated over each point's axes (size nx).

        Parameters
        ----------
        values : casadi.SX
            One entry per feature point.

        Returns
        -------
        casadi.SX
            ``[values[0] * ones(dims[0]); ...; values[m-1] * ones(dims[m-1])]``.
        """
        return ca.vertcat(*[ca.repmat(values[i], self.dims[i], 1) for i in range(len(self.dims))])


def feature_blocks(spec: Spec, sym: Symbols) -> FeatureBlocks:
    """Split the task symbols ``x`` and ``x_d`` into the blocks of the feature points.

    Parameters
    ----------
    spec : Spec
        A validated spec.
    sym : Symbols
        The law's symbols.

    Returns
    -------
    FeatureBlocks
        The block sizes, their rows and the blocks of ``x`` and ``x_d``.
    """
    feats = spec.features
    dims = [len(ft.external.center) for ft in feats]
    offs = np.cumsum([0] + dims)
    blk = [slice(int(offs[i]), int(offs[i + 1])) for i in range(len(feats))]
    x_blocks = [sym.x[b] for b in blk]
    xd_blocks = [sym.x_d[b] for b in blk]
    return FeatureBlocks(dims=tuple(dims), slices=tuple(blk), x=tuple(x_blocks),
                         x_d=tuple(xd_blocks))
