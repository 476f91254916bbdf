"""The law's task-space quantities with a visibility flag per feature point (measured ``x``).

docs/theory.md, deviation 4: the paper assumes ``x`` available wherever x-feedback acts; a camera
loses a feature point outside its field of view or behind an occlusion. A point that is not
visible has no x-feedback (its block of Delta epsilon_x (41) is zero) and zero weight, so its
``x_d = x_c`` (49) and its blocks of ``A`` and ``xd_f`` (51)-(52) vanish. With every point hidden
the law is the r-feedback law of Remark 6.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.model.law.desired import Desired, DesiredTerms, desired_terms
from regfb_codegen.model.law.potentials import Potentials
from regfb_codegen.model.law.symbols import Symbols
from regfb_codegen.model.law.task import FeatureBlocks
from regfb_codegen.spec.types import Spec

__all__ = ["Visible", "visibility"]


@dataclass(frozen=True)
class Visible:
    """The quantities the law uses, in the symbols ``x``, ``r``, ``t``, ``visible``.

    ``per_axis``: the visibility flags repeated over each point's axes; ``w``, ``dw_dx``: the
    weight and its Jacobian times the flags; ``terms``: ``x_d``, ``A``, ``xd_f`` of that weight;
    ``P_D``, ``de_x``: the desired potential at that ``x_d`` and Delta epsilon_x times the flags;
    ``P_R``, ``de_r``: the reaching potential and Delta epsilon_r.
    """

    per_axis: ca.SX
    w: ca.SX
    dw_dx: ca.SX
    terms: DesiredTerms
    P_D: ca.SX
    de_x: ca.SX
    P_R: ca.SX
    de_r: ca.SX


def visibility(spec: Spec, sym: Symbols, blocks: FeatureBlocks, pot: Potentials,
               des: Desired) -> Visible:
    """Weight, desired terms (48)-(52) and regional errors (33), (41) with visibility flags.

    ``x_d(x, t)`` of (49) is substituted into ``P_D`` and Delta epsilon_x after their
    differentiation in ``x`` (41 treats ``x_d`` as given).

    Parameters
    ----------
    spec : Spec
        A validated spec.
    sym : Symbols
        The law's symbols (``x``, ``r``, ``visible``).
    blocks : FeatureBlocks
        The feature-point blocks.
    pot : Potentials
        The potential functions.
    des : Desired
        The weight and the trajectory.

    Returns
    -------
    Visible
        The law's task-space quantities.
    """
    vis = sym.visible
    vis_full = blocks.per_axis(vis)
    w_v = vis * des.w
    dw_v = ca.mtimes(ca.diag(vis), des.dw_dx)
    terms = desired_terms(spec.features, blocks, sym.x, des.trajectory, w_v, dw_v)
    PD_v, dex_raw = pot.potential_x(sym.x, terms.x_d)
    dex_v = vis_full * dex_raw
    PR_v, der_v = pot.potential_r(sym.r)
    return Visible(per_axis=vis_full, w=w_v, dw_dx=dw_v, terms=terms, P_D=PD_v, de_x=dex_v,
                   P_R=PR_v, de_r=der_v)
