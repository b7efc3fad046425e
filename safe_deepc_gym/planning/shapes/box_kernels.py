"""The box grower's compiled loops (:class:`~.box.BoxSetGrower`, the shield's every step).

The closed form of :mod:`.box` (a face of axis ``k`` may move until the gap on ``k`` to an
obstacle ahead is ``sqrt(d^2 - sum_{j != k} gap_j^2)``) on the obstacles as arrays:

* :func:`first_unsafe`: the box test (workspace, then every obstacle, the last unsafe box's
  first);
* :func:`grow_seed`: the test, then each face pushed once as far as it can go, the faces facing
  the direction first, the obstacles of a face nearest first (those behind it skipped, the loop
  ended by the first that cannot lower the limit: the limit is a minimum of the same values in
  any order, none of them ``-0.0``, so it is that of testing every obstacle);
* :func:`grow_rows`: :func:`grow_seed` from :func:`tail_bounds`, the bounding box of a point
  and the rows of a plan.

The IEEE operations and their order are those of the Python loops they replace (compiled by
:mod:`safe_deepc_gym._jit`, no reassociation), so the boxes are the same bits.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import jit
from ..._typing import FloatArray, IntArray

__all__ = ["NOT_FINITE", "WORKSPACE", "box_gap2", "face_order", "first_unsafe", "grow_rows",
           "grow_seed", "tail_bounds"]

#: :func:`grow_rows`' code of a non-finite point or plan.
NOT_FINITE = -3
#: The code of a seed box outside the (shrunk) workspace.
WORKSPACE = -2


@jit
def box_gap2(olo: FloatArray, ohi: FloatArray, i: int, lo: FloatArray, hi: FloatArray,
             skip: int) -> float:
    """Squared distance of ``[lo, hi]`` and obstacle ``i`` over the axes but ``skip``, in order.

    ``[olo[i], ohi[i]]`` is the obstacle's box (or bounding box: the growth near general
    obstacles and their clearance cull with it too); ``skip = -1``: every axis.
    """
    g2 = 0.0
    for j in range(lo.shape[0]):
        if j == skip:
            continue
        gj = olo[i, j] - hi[j]
        gj2 = lo[j] - ohi[i, j]
        if gj2 > gj:
            gj = gj2
        if gj > 0.0:
            g2 += gj * gj
    return g2


@jit
def first_unsafe(olo: FloatArray, ohi: FloatArray, lo: FloatArray, hi: FloatArray,
                 wl: FloatArray, wh: FloatArray, d2m: float, first: int, only_first: bool
                 ) -> int:
    """The obstacle that makes the box ``[lo, hi]`` unsafe (``-1``: none).

    :data:`WORKSPACE` if the box leaves the workspace (``1e-12`` slack), else the first
    obstacle within ``sqrt(d2m)``, ``first`` (the last unsafe box's) tested first.
    ``only_first``: the obstacle ``first`` alone (``-1``: not shown unsafe).
    """
    for k in range(lo.shape[0]):
        if lo[k] < wl[k] - 1e-12 or hi[k] > wh[k] + 1e-12:
            return WORKSPACE
    if first >= 0 and box_gap2(olo, ohi, first, lo, hi, -1) < d2m:
        return first
    if only_first:
        return -1
    for i in range(olo.shape[0]):
        if box_gap2(olo, ohi, i, lo, hi, -1) < d2m:
            return i
    return -1


@jit
def face_order(v: FloatArray, n: int) -> IntArray:
    """Faces ``2 k`` (upper) / ``2 k + 1`` (lower) facing ``v`` first, largest ``|v_k|`` first.

    A stable sort of the axes by ``-|v_k|`` (as Python's ``sorted``), each axis's face on the
    side of ``v_k >= 0`` first, then the opposite faces in the same order.
    """
    order = np.arange(n)
    for i in range(1, n):  # stable insertion sort by -|v_k|
        j = i
        while j > 0 and -abs(v[order[j]]) < -abs(v[order[j - 1]]):
            order[j], order[j - 1] = order[j - 1], order[j]
            j -= 1
    faces = np.empty(2 * n, dtype=np.intp)
    for t in range(n):
        k = order[t]
        up = 0 if v[k] >= 0 else 1
        faces[t] = 2 * k + up
        faces[n + t] = 2 * k + 1 - up
    return faces


@jit
def grow_seed(lo: FloatArray, hi: FloatArray, v: FloatArray, near_c: FloatArray,
              near_i: IntArray, olo: FloatArray, ohi: FloatArray, wl: FloatArray,
              wh: FloatArray, d2: float, first: int) -> int:
    """Grow the seed box ``[lo, hi]`` in place towards ``v``; ``-1``, or why it is not safe.

    ``near_c[f]``, ``near_i[f]``: face ``f``'s obstacles nearest first, ``c`` the obstacle's
    near side along the face's outward axis (``ol[k]``; ``-oh[k]`` for a lower face, which runs
    negated: exact). Returns :func:`first_unsafe`'s code of the seed (``d2 - 1e-12``).
    """
    code = first_unsafe(olo, ohi, lo, hi, wl, wh, d2 - 1e-12, first, False)
    if code != -1:
        return code
    dd = math.sqrt(d2)
    for f in face_order(v, lo.shape[0]):
        k = f // 2
        up = f % 2 == 0
        if up:
            lim, edge = wh[k], hi[k] - 1e-12
        else:
            lim, edge = -wl[k], -(lo[k] + 1e-12)
        cs, ids = near_c[f], near_i[f]
        for t in range(cs.shape[0]):
            c = cs[t]
            if not c >= edge:  # behind the face (a NaN edge: every obstacle)
                continue
            if c - dd >= lim:
                break
            r2 = box_gap2(olo, ohi, ids[t], lo, hi, k)
            if r2 < d2:
                x = c - math.sqrt(d2 - r2)
                if x < lim:
                    lim = x
        if up:
            if lim > hi[k]:
                hi[k] = lim
        elif -lim < lo[k]:
            lo[k] = -lim
    return -1


@jit
def tail_bounds(y: FloatArray, start: int, p: FloatArray, lo: FloatArray, hi: FloatArray
                ) -> bool:
    """The bounding box ``[lo, hi]`` of ``p`` and ``y[start:]``; False if not finite.

    Per axis the running minimum and maximum from ``p_k``, replaced only by a strictly smaller
    or larger value (Python's ``min``/``max`` of ``[p_k, *column_k]``, the sign of a tied zero
    included); finite: the sum ``s = s + sum(y[start:, k]) + p_k`` over the axes, in order.
    """
    s = 0.0
    for k in range(p.shape[0]):
        a = p[k]
        b = a
        cs = 0.0
        for r in range(start, y.shape[0]):
            x = y[r, k]
            cs += x
            if x < a:
                a = x
            if x > b:
                b = x
        s = s + cs + p[k]
        lo[k] = a
        hi[k] = b
    return abs(s) < np.inf


@jit
def grow_rows(y: FloatArray, start: int, p: FloatArray, v: FloatArray, near_c: FloatArray,
              near_i: IntArray, olo: FloatArray, ohi: FloatArray, wl: FloatArray,
              wh: FloatArray, d2: float, first: int, out: FloatArray) -> int:
    """:func:`grow_seed` from the bounding box of ``p`` and ``y[start:]``; ``out = [hi; -lo]``.

    Returns :data:`NOT_FINITE` (``out`` untouched) when :func:`tail_bounds` finds a point not
    finite, else :func:`grow_seed`'s code.
    """
    n = p.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    if not tail_bounds(y, start, p, lo, hi):
        return NOT_FINITE
    code = grow_seed(lo, hi, v, near_c, near_i, olo, ohi, wl, wh, d2, first)
    for k in range(n):
        out[k] = hi[k]
        out[n + k] = -lo[k]
    return code
