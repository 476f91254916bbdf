"""Where samples lie, in words and in groups: which side of every region boundary, which
connected piece of the joint window, and the joint intervals they span.

The equilibrium and plateau findings (:mod:`regfb_codegen.checks.lint.conditions.equilibria`)
group their points with these and describe each group in its message.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from regfb_codegen.checks.lint.geometry import Geometry
from regfb_codegen.checks.lint.report import num

__all__ = ["components", "describe_set", "describe_signature", "extent", "intervals", "signature"]

_SIDES = ("E", "Er", "I", "Ir")  # the x-region functions whose sign names a place


def signature(geo: Geometry, d: dict[str, np.ndarray], idx: np.ndarray) -> list[tuple[Any, ...]]:
    """Which side of the region boundaries each sample is on.

    Parameters
    ----------
    geo : Geometry
        The region functions (labels and signs).
    d : dict
        Samples with ``"h"`` (N, components) and ``"f"`` (N, x-functions).
    idx : numpy.ndarray
        The rows of ``d`` to describe.

    Returns
    -------
    list of tuple
        Per row: the r-components acting, then the sign of every f_E, f_Er, f_I, f_Ir; samples
        with one signature are one kind of place.
    """
    ks = [k for k, lb in enumerate(geo.f_labels) if lb.kind in _SIDES]
    sh = d["h"][idx] * geo.h_sign[None, :] if d["h"].size else np.zeros((idx.size, 0))
    F = d["f"][idx][:, ks]
    return [tuple((sh[a] > 0).tolist()) + tuple((F[a] > 0).tolist())
            for a in range(idx.size)]


def components(Q: np.ndarray, q_range: np.ndarray, samples: int) -> np.ndarray:
    """Connected pieces of a set of configurations.

    Samples closer than ``max(0.1, 2.5 N^(-1/n))`` of the window (per joint, N the number of
    uniform samples) are linked.

    Parameters
    ----------
    Q : numpy.ndarray
        The configurations, (m, n).
    q_range : numpy.ndarray
        The joint window, (n, 2).
    samples : int
        The number of uniform joint samples of the run.

    Returns
    -------
    numpy.ndarray
        The piece label of every configuration.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = q_range.shape[0]
    width = q_range[:, 1] - q_range[:, 0]
    radius = max(0.1, 2.5 * samples ** (-1.0 / n))
    P = (Q - q_range[:, 0]) / width
    pairs = cKDTree(P).query_pairs(radius, output_type="ndarray")
    m = Q.shape[0]
    A = (coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
         if len(pairs) else coo_matrix((m, m)))
    labels: np.ndarray = connected_components(A, directed=False)[1]
    return labels


def describe_set(geo: Geometry, d: dict[str, np.ndarray], multi: bool) -> str:
    """The sides of the region boundaries a set of samples is on (``<>`` when mixed).

    Parameters
    ----------
    geo : Geometry
        The region functions.
    d : dict
        The samples' ``"h"`` and ``"f"``.
    multi : bool
        Whether the spec has several feature points (then the full region labels are used).

    Returns
    -------
    str
    """
    parts = []
    for k, lb in enumerate(geo.h_labels):
        act = geo.h_sign[k] * d["h"][:, k] > 0
        if np.all(act):
            parts.append(f"in {lb.name}")
        elif np.any(act):
            parts.append(f"partly in {lb.name}")
    if not parts:
        parts.append("no r-feedback")
    for k, lb in enumerate(geo.f_labels):
        if lb.kind in _SIDES:
            name = lb.name if multi else lb.name.rsplit(".", 1)[1]
            le = d["f"][:, k] <= 0
            op = "<=" if np.all(le) else (">" if not np.any(le) else "<>")
            parts.append(f"{name} {op} 0")
    return ", ".join(parts)


def describe_signature(geo: Geometry, d: dict[str, np.ndarray], i: int, multi: bool) -> str:
    """The r-regions acting at one sample and the side of every x-boundary it is on.

    Parameters
    ----------
    geo : Geometry
        The region functions.
    d : dict
        Samples with ``"h"`` and ``"f"``.
    i : int
        The row of the sample.
    multi : bool
        Whether the spec has several feature points.

    Returns
    -------
    str
    """
    acting = [lb.name for k, lb in enumerate(geo.h_labels)
              if geo.h_sign[k] * d["h"][i, k] > 0]
    xs = []
    for k, lb in enumerate(geo.f_labels):
        if lb.kind in _SIDES:
            name = (f"{lb.name.rsplit('.', 1)[1]}" if not multi else lb.name)
            xs.append(f"{name} {'<=' if d['f'][i, k] <= 0 else '>'} 0")
    r = ("r-feedback from " + ", ".join(acting)) if acting else "no r-feedback"
    return f"{r}; " + ", ".join(xs)


def intervals(qs: np.ndarray, q_range: np.ndarray) -> list[list[tuple[float, float]]]:
    """Per joint, the sampled values merged into intervals (gaps > 5 % of the window).

    Parameters
    ----------
    qs : numpy.ndarray
        Configurations, (m, n), m >= 1.
    q_range : numpy.ndarray
        The joint window, (n, 2).

    Returns
    -------
    list of list of (float, float)
    """
    out = []
    for j in range(q_range.shape[0]):
        v = np.sort(qs[:, j])
        gap = 0.05 * float(q_range[j, 1] - q_range[j, 0])
        cuts = np.flatnonzero(np.diff(v) > gap)
        starts = np.concatenate([[0], cuts + 1])
        ends = np.concatenate([cuts, [v.size - 1]])
        out.append([(float(v[a]), float(v[b])) for a, b in zip(starts, ends, strict=True)])
    return out


def extent(qs: np.ndarray, q_range: np.ndarray) -> str:
    """The joint intervals of a set of configurations in words (``q1 anywhere`` when one
    interval spans the window).

    Parameters
    ----------
    qs : numpy.ndarray
        Configurations, (m, n), m >= 1.
    q_range : numpy.ndarray
        The joint window, (n, 2).

    Returns
    -------
    str
    """
    parts = []
    for j, iv in enumerate(intervals(qs, q_range)):
        lo, hi = q_range[j]
        if len(iv) == 1 and iv[0][0] - lo < 0.05 * (hi - lo) and hi - iv[0][1] < 0.05 * (hi - lo):
            parts.append(f"q{j + 1} anywhere")
        else:
            parts.append(f"q{j + 1} in " + " u ".join(f"[{num(a)}, {num(b)}]"
                                                      for a, b in iv))
    return ", ".join(parts)
