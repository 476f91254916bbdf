"""Section ``regions``: the regions in r and in x (docs/spec.md, ``regions.reaching`` and
``regions.desired``).

``regions.reaching`` lists the external and internal regions in r (Eqs. 14-15, 17-21): joint
bands, superellipses, boxes (external only, Eq. 15), free expressions and ``kind: matched``
entries (Remark 2), which are parsed here into a
:class:`~regfb_codegen.symbolic.matching.MatchRequest` and resolved by
:func:`regfb_codegen.load.builder.resolve_all` once the x-regions are known.
``regions.desired`` gives, per feature point of x, the external x-region (Eqs. 22, 34-36), the
internal ones (Eqs. 23, 37-38, 40), each with its weight-factor region (Eq. 47, App. A), and the
task-oriented region (Eqs. 26-27, 39). Sets ``state.desired_listed`` and ``state.task_regions``.
"""

from __future__ import annotations

from typing import Any

from regfb_codegen.core.expr import parse_expression
from regfb_codegen.core.limits import MAX_ORDER, MAX_REGIONS
from regfb_codegen.errors import ExpressionError
from regfb_codegen.load.checker import Checker
from regfb_codegen.load.messages import describe, fmt
from regfb_codegen.load.state import LoadState
from regfb_codegen.spec.types import (
    BoxRegion,
    DesiredExternal,
    DesiredInternal,
    ExpressionRegion,
    JointRegion,
    ReachingRegion,
    SuperellipseRegion,
    TaskRegion,
    Weight,
)
from regfb_codegen.symbolic.matching import MatchRequest

__all__ = ["KEY", "read", "FeatureRegions"]

#: The top-level key this module reads.
KEY = "regions"

#: The x-regions of one feature point: external, internal ones, task-oriented.
FeatureRegions = tuple[DesiredExternal, tuple[DesiredInternal, ...], TaskRegion]

_REACHING_KEYS: dict[str, tuple[str, ...]] = {
    "joint": ("kind", "joint", "center", "half_width", "k_r"),
    "superellipse": ("kind", "center", "semi_axes", "order", "k_r"),
    "box": ("kind", "center", "lower", "upper", "k_r"),
    "expression": ("kind", "expression", "k_r"),
    "matched": ("kind", "from", "margin", "k_r"),
}
#: optional keys of a matched r-region (Remark 2, regfb_codegen.symbolic.matching)
_MATCHED_OPTIONAL = ("shape", "order", "level")
# Relative slack of the weight-region containment checks of Eq. (47) (c = kappa_E a is allowed).
_CONTAIN_RTOL = 1e-9


def read(
    value: Any, chk: Checker, state: LoadState
) -> tuple[tuple[ReachingRegion | MatchRequest, ...], list[FeatureRegions]]:
    """Read ``regions``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``regions``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Gives ``n``, ``r_kind``, ``m`` and the dimensions; receives ``desired_listed`` and
        ``task_regions``.

    Returns
    -------
    reaching : tuple
        The r-regions in the order listed (external, then internal), a ``kind: matched`` entry
        as its unresolved :class:`~regfb_codegen.symbolic.matching.MatchRequest`.
    desired : list of FeatureRegions
        Per feature point of x: its external x-region, its internal x-regions, its task region.

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    m = c.mapping(value, "regions", ("reaching", "desired"))
    rm = c.mapping(m["reaching"], "regions.reaching", ("external",), ("internal",))
    reaching: list[ReachingRegion | MatchRequest] = []
    for side in ("external", "internal"):
        p = f"regions.reaching.{side}"
        items = c.list_(rm.get(side, []), p, what=f"{side} regions in r")
        c.at_most(p, len(reaching) + len(items), MAX_REGIONS,
                  "r-regions (external and internal together)")
        for i, item in enumerate(items):
            reaching.append(_reaching_region(chk, state, item, f"{p}[{i}]", side))

    raw = m["desired"]
    state.desired_listed = isinstance(raw, list)
    if isinstance(raw, list):
        items = c.list_(raw, "regions.desired", what="feature-point mappings",
                        length=state.m, why=f" (one per feature point of x: {state.m})")
        paths = [f"regions.desired[{i}]" for i in range(len(items))]
    else:
        if state.m != 1:
            raise c.error("regions.desired", f"expected a list of {state.m} mappings (one "
                          f"per feature point of x), found {describe(raw)}")
        items, paths = [raw], ["regions.desired"]
    desired = [_feature_regions(chk, state, item, pd)
               for item, pd in zip(items, paths, strict=True)]
    state.task_regions = [d[2] for d in desired]
    return tuple(reaching), desired


def _feature_regions(chk: Checker, state: LoadState, value: Any, pd: str) -> FeatureRegions:
    """The x-regions of one feature point (``regions.desired`` or ``regions.desired[i]``)."""
    c = chk
    dm = c.mapping(value, pd, ("external", "task"), ("internal",),
                   " (the x-regions of a feature point)")
    ext_items = c.list_(
        dm["external"],
        f"{pd}.external",
        what="external x-region",
        length=1,
        why=" (exactly one per feature point; for several feature points list them in "
        "task.x.points and make regions.desired a list, one mapping per point)",
    )
    external = _desired_external(chk, state, ext_items[0], f"{pd}.external[0]")
    int_items = c.list_(dm.get("internal", []), f"{pd}.internal", what="internal x-regions")
    c.at_most(f"{pd}.internal", len(int_items), MAX_REGIONS,
              "internal x-regions per feature point")
    internal = tuple(
        _desired_internal(chk, state, item, f"{pd}.internal[{j}]")
        for j, item in enumerate(int_items)
    )
    task = _task_region(chk, state, dm["task"], f"{pd}.task")
    return external, internal, task


def _reaching_region(
    chk: Checker, state: LoadState, value: Any, p: str, side: str
) -> ReachingRegion | MatchRequest:
    """One region in r (``side``: the list it is in), Eqs. (14)-(21), or a matched request."""
    c = chk
    if not isinstance(value, dict):
        raise c.error(p, f"expected a mapping (a region in r), found {describe(value)}")
    if "kind" not in value:
        raise c.error(
            f"{p}.kind",
            f"missing key 'kind' in '{p}' (one of {', '.join(_REACHING_KEYS)})",
        )
    kind = c.choice(value["kind"], f"{p}.kind", tuple(_REACHING_KEYS))
    if kind == "matched":
        return _matched_region(chk, state, value, p, side)
    m = c.mapping(value, p, _REACHING_KEYS[kind], what=f" (a {kind} region)")
    if kind == "box" and side != "external":
        raise c.error(
            f"{p}.kind",
            "a box region (Eq. 15) can only be external; found it in the internal list",
        )
    k_r = c.number(m["k_r"], f"{p}.k_r", "k_r", gt=0)
    s: Any = side
    if kind == "joint":
        if state.r_kind != "joint":
            raise c.error(
                f"{p}.kind",
                "a joint region needs task.r.kind 'joint' (r = q), found task.r.kind "
                f"'{state.r_kind}'",
            )
        return JointRegion(
            side=s,
            k_r=k_r,
            joint=c.integer(m["joint"], f"{p}.joint", "joint", ge=1, le=state.n),
            center=c.number(m["center"], f"{p}.center", "center"),
            half_width=c.number(m["half_width"], f"{p}.half_width", "half_width", gt=0),
        )
    if kind == "superellipse":
        return SuperellipseRegion(
            side=s,
            k_r=k_r,
            center=c.vector(
                m["center"], f"{p}.center", "center", length=state.dim_r, why=state.why_r
            ),
            semi_axes=c.vector(
                m["semi_axes"],
                f"{p}.semi_axes",
                "semi_axes",
                length=state.dim_r,
                why=state.why_r,
                gt=0,
            ),
            order=c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                            cap=MAX_ORDER),
        )
    if kind == "box":
        center = c.vector(
            m["center"], f"{p}.center", "center", length=state.dim_r, why=state.why_r
        )
        lower = c.vector(m["lower"], f"{p}.lower", "lower", length=state.dim_r, why=state.why_r)
        upper = c.vector(m["upper"], f"{p}.upper", "upper", length=state.dim_r, why=state.why_r)
        for k in range(state.dim_r):
            if not lower[k] < center[k]:
                raise c.error(
                    f"{p}.lower[{k}]",
                    f"expected lower[{k}] < center[{k}] = {fmt(center[k])}, found "
                    f"{fmt(lower[k])}",
                )
            if not center[k] < upper[k]:
                raise c.error(
                    f"{p}.upper[{k}]",
                    f"expected upper[{k}] > center[{k}] = {fmt(center[k])}, found "
                    f"{fmt(upper[k])}",
                )
        return BoxRegion(side="external", k_r=k_r, center=center, lower=lower, upper=upper)
    # expression
    allowed = [f"r{k + 1}" for k in range(state.dim_r)]
    if state.r_kind == "joint":
        allowed += [f"q{k + 1}" for k in range(state.n)]
    text = m["expression"]
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise c.error(
            f"{p}.expression",
            f"expected an expression of {', '.join(allowed)} (a string), found "
            f"{describe(text)}",
        )
    try:
        expr = parse_expression(str(text), allowed)
    except ExpressionError as exc:
        raise c.expr_error(f"{p}.expression", exc) from None
    return ExpressionRegion(side=s, k_r=k_r, expression=expr.text)


def _matched_region(
    chk: Checker, state: LoadState, value: dict[str, Any], p: str, side: str
) -> MatchRequest:
    """``kind: matched`` (Remark 2): parsed here, resolved once the x-regions are known."""
    c = chk
    m = c.mapping(value, p, _REACHING_KEYS["matched"], _MATCHED_OPTIONAL,
                  what=" (a matched region)")
    k_r = c.number(m["k_r"], f"{p}.k_r", "k_r", gt=0)
    src = m["from"]
    if not isinstance(src, str):
        raise c.error(f"{p}.from", "expected the key path of an x-region of this spec "
                      f"(e.g. regions.desired.{side}[0]), found {describe(src)}")
    raw = m["margin"]
    mp = f"{p}.margin"
    if isinstance(raw, dict):
        mm = c.mapping(raw, mp, (), ("relative", "absolute"),
                       " (the overlap margin: relative or absolute)")
        if len(mm) != 1:
            raise c.error(mp, "expected a number (relative margin) or a mapping with "
                          f"exactly one of 'relative', 'absolute', found {describe(raw)}")
        (which, val), = mm.items()
        margin = c.number(val, f"{mp}.{which}", which, gt=0)
        absolute = which == "absolute"
    else:
        margin = c.number(raw, mp, "margin", gt=0)
        absolute = False
    joint = state.r_kind == "joint"
    shapes = ("joint",) if joint else (("superellipse",) if side == "internal"
                                       else ("box", "superellipse"))
    shape = None
    if "shape" in m:
        shape = c.choice(m["shape"], f"{p}.shape", ("joint", "box", "superellipse"))
        if shape not in shapes:
            why = ("task.r.kind 'joint' gives a band of one joint" if joint else
                   "a box region (Eq. 15) can only be external" if shape == "box" else
                   "a joint band needs task.r.kind 'joint'")
            raise c.error(f"{p}.shape", f"expected one of {', '.join(repr(v) for v in shapes)}"
                          f" ({why}), found '{shape}'")
    order = None
    if "order" in m:
        eff = shape or shapes[0]
        if eff != "superellipse":
            raise c.error(f"{p}.order", f"'order' is only used with shape 'superellipse', "
                          f"found shape '{eff}'")
        order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER)
    level = c.choice(m.get("level", "region"), f"{p}.level", ("region", "reference"))
    return MatchRequest(key=p, side=side, k_r=k_r, source=src, margin=margin,
                        absolute=absolute, shape=shape, order=order, level=level)


def _weight(chk: Checker, state: LoadState, value: Any, p: str, name: str) -> Weight:
    """A weight-factor region (Eq. 47): semi-axes, kappa, and the beyond-reference flag."""
    c = chk
    m = c.mapping(
        value, p, ("semi_axes", "kappa"), ("beyond_reference_region",),
        what=" (a weight-factor region)",
    )
    beyond = m.get("beyond_reference_region", False)
    if not isinstance(beyond, bool):
        raise c.error(
            f"{p}.beyond_reference_region", f"expected true or false, found {describe(beyond)}"
        )
    return Weight(
        semi_axes=c.vector(
            m["semi_axes"], f"{p}.semi_axes", name, length=state.dim_x, why=state.why_x, gt=0
        ),
        kappa=c.number(m["kappa"], f"{p}.kappa", "kappa", gt=0, lt=1),
        beyond_reference_region=beyond,
    )


def _desired_external(chk: Checker, state: LoadState, value: Any, p: str) -> DesiredExternal:
    """The external x-region (Eqs. 22, 34-36), its weight region inside its reference region."""
    c = chk
    m = c.mapping(
        value,
        p,
        ("center", "semi_axes", "order", "kappa", "k_x", "weight"),
        what=" (an external x-region)",
    )
    center = c.vector(m["center"], f"{p}.center", "center", length=state.dim_x, why=state.why_x)
    a = c.vector(
        m["semi_axes"], f"{p}.semi_axes", "semi_axes", length=state.dim_x, why=state.why_x, gt=0
    )
    order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                      cap=MAX_ORDER)
    kappa = c.number(m["kappa"], f"{p}.kappa", "kappa", gt=0, lt=1)
    k_x = c.number(m["k_x"], f"{p}.k_x", "k_x", gt=0)
    weight = _weight(chk, state, m["weight"], f"{p}.weight", "semi_axes")
    for k in range(state.dim_x):  # Eq. (47) / App. A: weight region inside reference region
        bound = kappa * a[k]
        if weight.semi_axes[k] > bound * (1 + _CONTAIN_RTOL) and not weight.beyond_reference_region:
            raise c.error(
                f"{p}.weight.semi_axes[{k}]",
                f"expected semi_axes[{k}] <= kappa * a[{k}] = {fmt(bound)} (the weight "
                "region must lie inside the reference region for Eq. 47), found "
                f"{fmt(weight.semi_axes[k])}; set weight.beyond_reference_region: true to "
                "accept it deliberately",
            )
    return DesiredExternal(
        center=center, semi_axes=a, order=order, kappa=kappa, k_x=k_x, weight=weight
    )


def _desired_internal(chk: Checker, state: LoadState, value: Any, p: str) -> DesiredInternal:
    """An internal x-region (Eqs. 23, 37-38, 40), kappa_w d >= kappa_I b (Eq. 47)."""
    c = chk
    m = c.mapping(
        value,
        p,
        ("center", "semi_axes", "order", "kappa", "k_x", "k_c", "weight"),
        what=" (an internal x-region)",
    )
    center = c.vector(m["center"], f"{p}.center", "center", length=state.dim_x, why=state.why_x)
    b = c.vector(
        m["semi_axes"], f"{p}.semi_axes", "semi_axes", length=state.dim_x, why=state.why_x, gt=0
    )
    order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                      cap=MAX_ORDER)
    kappa = c.number(m["kappa"], f"{p}.kappa", "kappa", gt=1)
    k_x = c.number(m["k_x"], f"{p}.k_x", "k_x", gt=0)
    k_c = c.number(m["k_c"], f"{p}.k_c", "k_c", ge=0)
    weight = _weight(chk, state, m["weight"], f"{p}.weight", "semi_axes")
    for k in range(state.dim_x):  # Eq. (47): kappa_w d >= kappa_I b
        need = kappa * b[k]
        have = weight.kappa * weight.semi_axes[k]
        if have < need * (1 - _CONTAIN_RTOL) and not weight.beyond_reference_region:
            raise c.error(
                f"{p}.weight.semi_axes[{k}]",
                f"expected weight kappa * semi_axes[{k}] >= kappa * b[{k}] = {fmt(need)} "
                "(the reference region must lie inside the weight region's w = 0 part for "
                f"Eq. 47), found {fmt(weight.kappa)} * {fmt(weight.semi_axes[k])} = "
                f"{fmt(have)}; set weight.beyond_reference_region: true to accept it "
                "deliberately",
            )
    return DesiredInternal(
        center=center, semi_axes=b, order=order, kappa=kappa, k_x=k_x, k_c=k_c, weight=weight
    )


def _task_region(chk: Checker, state: LoadState, value: Any, p: str) -> TaskRegion:
    """The task-oriented region (Eqs. 26-27, 39): a non-degenerate box with gain k_T."""
    c = chk
    m = c.mapping(value, p, ("lower", "upper", "k_T"), ("boundary", "width"),
                  what=" (the task-oriented region)")
    lower = c.vector(m["lower"], f"{p}.lower", "lower", length=state.dim_x, why=state.why_x)
    upper = c.vector(m["upper"], f"{p}.upper", "upper", length=state.dim_x, why=state.why_x)
    for k in range(state.dim_x):
        if not lower[k] < upper[k]:
            raise c.error(
                f"{p}.lower[{k}]",
                f"expected lower[{k}] < upper[{k}] = {fmt(upper[k])} (a non-degenerate "
                f"task region), found {fmt(lower[k])}",
            )
    k_T = c.number(m["k_T"], f"{p}.k_T", "k_T", gt=0)
    # boundary selection of (27): the paper's per-side switch, or the smooth blend of
    # docs/theory.md "Smooth task boundary" (a deviation) over |x_k - x_dk| < width
    boundary = c.choice(m.get("boundary", "per_side"), f"{p}.boundary", ("per_side", "smooth"))
    width = 0.0
    if boundary == "smooth":
        if "width" not in m:
            raise c.error(f"{p}.width", "missing key 'width' (boundary: smooth needs the width "
                          "of the blend around x_d, in the units of x)")
        width = c.number(m["width"], f"{p}.width", "width", gt=0)
    elif "width" in m:
        raise c.error(f"{p}.width", "width applies only to boundary: smooth (found boundary: "
                      "per_side)")
    return TaskRegion(lower=lower, upper=upper, k_T=k_T, boundary=boundary, width=width)
