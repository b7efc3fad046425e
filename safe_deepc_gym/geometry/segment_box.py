"""Exact distance of segments to axis-aligned boxes, in compiled loops (A* path visibility).

``t -> dist^2(p + t dv, box)`` (``t in [0, 1]``) is a convex piecewise quadratic with
breakpoints where a coordinate crosses a face; on every piece the active gaps are affine in
``t``, ``alpha_k + beta_k t``, and the minimiser is in closed form (``-sum alpha beta / sum
beta^2``, clipped to the piece). Per pair of segment and box:

* the breakpoints ``(lo - p) / dv`` and ``(hi - p) / dv`` clipped to ``[0, 1]`` (0 where not
  finite), sorted with 0 and 1;
* per piece the active gaps at its midpoint, the clipped minimiser and the squared gaps there;
* the smallest of the pieces' squared distances, then its root.

The operations and their order are numpy's broadcast form's (``np.clip`` as ``minimum(maximum(x,
lo), hi)``, ``np.maximum`` keeping the first of equal values, sums over the axes from the first
term), so the distances are the same bits; :func:`segments_clear_boxes` stops at the first
obstacle within the threshold.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit, sort_head
from .._typing import BoolArray, FloatArray

__all__ = ["active_gap", "pair_distances", "segment_box_distance", "segments_clear_boxes",
           "table_distances"]


@jit
def _mx(a: float, b: float) -> float:
    """``np.maximum(a, b)``: ``a`` if ``a >= b`` or NaN."""
    return a if a >= b or a != a else b


@jit
def _mn(a: float, b: float) -> float:
    """``np.minimum(a, b)``: ``a`` if ``a <= b`` or NaN."""
    return a if a <= b or a != a else b


@jit
def active_gap(x: float, lo: float, hi: float, a: float, e: float) -> tuple[float, float]:
    """``(c0, c1)``: the gap ``c0 + c1 t`` of the coordinate ``a + t e`` to ``[lo, hi]``.

    On the piece of ``t`` where the coordinate is ``x``: below ``lo``, above ``hi``, or inside
    (``0 + 0 t``).
    """
    if x < lo:
        return lo - a, -e
    if x > hi:
        return a - hi, e
    return 0.0, 0.0


@jit
def segment_box_distance(p: FloatArray, dv: FloatArray, lo: FloatArray, hi: FloatArray
                         ) -> float:
    """Distance of the segment ``p + t dv`` (``t in [0, 1]``) to the box ``[lo, hi]``."""
    n = p.shape[0]
    m = 2 * n + 2
    ts = np.empty(m)
    ts[0] = 0.0
    ts[m - 1] = 1.0
    for i in range(n):
        a = (lo[i] - p[i]) / dv[i]
        b = (hi[i] - p[i]) / dv[i]
        ts[1 + i] = _mn(_mx(a, 0.0), 1.0) if abs(a) < np.inf else 0.0
        ts[1 + n + i] = _mn(_mx(b, 0.0), 1.0) if abs(b) < np.inf else 0.0
    sort_head(ts, m)
    best = np.inf
    for q in range(m - 1):
        a0, a1 = ts[q], ts[q + 1]
        mid = 0.5 * (a0 + a1)
        s = 0.0
        bc = 0.0
        for i in range(n):
            al, be = active_gap(p[i] + mid * dv[i], lo[i], hi[i], p[i], dv[i])
            if i == 0:  # numpy's sum over the axis: from the first term
                s, bc = be * be, al * be
            else:
                s += be * be
                bc += al * be
        t = -bc / s if s > 0 else a0
        t = _mn(_mx(t, a0), a1)
        d2 = 0.0
        for i in range(n):
            x = p[i] + t * dv[i]
            g = _mx(_mx(lo[i] - x, x - hi[i]), 0.0)
            d2 = g * g if i == 0 else d2 + g * g
        if d2 < best or d2 != d2:  # .min(): NaN propagates
            best = d2
            if d2 != d2:
                break
    return math.sqrt(best)


@jit
def pair_distances(P0: FloatArray, P1: FloatArray, lo: FloatArray, hi: FloatArray,  # noqa: N803
                   out: FloatArray) -> None:
    """``out[k]``: segment ``[P0_k, P1_k]`` to box ``[lo_k, hi_k]``."""
    for k in range(P0.shape[0]):
        out[k] = segment_box_distance(P0[k], P1[k] - P0[k], lo[k], hi[k])


@jit
def table_distances(P0: FloatArray, P1: FloatArray, lo: FloatArray, hi: FloatArray,  # noqa: N803
                    out: FloatArray) -> None:
    """``out[k, j]``: segment ``[P0_k, P1_k]`` to box ``[lo_j, hi_j]``."""
    for k in range(P0.shape[0]):
        dv = P1[k] - P0[k]
        for j in range(lo.shape[0]):
            out[k, j] = segment_box_distance(P0[k], dv, lo[j], hi[j])


@jit
def segments_clear_boxes(P0: FloatArray, P1: FloatArray, olo: FloatArray,  # noqa: N803
                         ohi: FloatArray, thr: FloatArray, guard: float, out: BoolArray
                         ) -> None:
    """``out[k]`` False where segment ``k`` comes within ``thr[k]`` of a box obstacle.

    An obstacle whose box keeps more than ``thr[k] + guard`` from the segment's bounding box
    is skipped (``guard`` covers the rounding of that bound); the exact distance decides the
    rest, the first within the threshold ending the segment's loop.
    """
    n = P0.shape[1]
    for k in range(P0.shape[0]):
        p0, p1 = P0[k], P1[k]
        dv = p1 - p0
        for j in range(olo.shape[0]):
            g2 = 0.0
            for i in range(n):
                g = _mx(_mx(olo[j, i] - _mx(p0[i], p1[i]), _mn(p0[i], p1[i]) - ohi[j, i]), 0.0)
                g2 += g * g
            if math.sqrt(g2) > thr[k] + guard:
                continue
            if not segment_box_distance(p0, dv, olo[j], ohi[j]) > thr[k]:
                out[k] = False
                break
