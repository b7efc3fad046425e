"""The 3-D extreme of :mod:`.box_slab` in one pass: vertices, edge capsules, corner lines.

``sg min(sg x_k)`` over ``K = (O ⊕ d-ball) ∩ slab`` (the theory is in :mod:`.box_slab`): the
vertices, then the edges whose capsule could pass the extreme so far (the stationary point of
each interval of fixed clamping pattern, clipped), then the corner lines' crossings of the offset
facets facing ``-sg e_k``. The features of an obstacle are sorted per ``(k, sg)`` by a lower
bound of what they can give, on first use (:func:`feature_orders`; many ``(k, sg)`` of an
obstacle are never asked), so that each loop stops at the first feature that cannot pass the
extreme so far. Compiled (:mod:`safe_deepc_gym._jit`): the features as float arrays, the same
IEEE operations in the same order as the Python loops it replaced.
"""

from __future__ import annotations

from math import sqrt
from operator import itemgetter

import numpy as np

from ..._jit import jit, sort_head
from ..._typing import FloatArray
from ...geometry.segment_box import active_gap

__all__ = ["Orders", "extreme_3d", "feature_orders"]

#: Per ``(k, sg)``, the other axes ``ja < jb``, as float arrays (the kernel's): the vertices
#: ``(sg v_k, v_ja, v_jb)``, the edges ``(key, sg a_k, sg e_k, a_ja, a_jb, e_ja, e_jb, min_ja,
#: max_ja, min_jb, max_jb, (sg e_k)^2)``, the facets ``(key, n_k, n_ja, n_jb, b + d, ia, ib)``
#: (``ia``, ``ib``: the corners of the slab's rectangle on each axis, 1 the upper, 0 the lower,
#: 2 both) and the obstacle's facets ``(n_0, n_1, n_2, b + tol)`` of the foot's test, each but
#: the last sorted by its key.
Orders = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
#: The other axes of each axis.
_OTHER = ((1, 2), (0, 2), (0, 1))
_first = itemgetter(0)
_M3 = tuple[float, float, float, float]


def feature_orders(V: list[list[float]], edges: list[tuple[list[float], list[float],
                   list[float], list[float]]], facets: list[tuple[list[float], float]],
                   on_f: list[list[list[float]]], member: list[_M3], d: float, k: int,
                   sg: float) -> Orders:
    """The vertices, edges and facets (facing ``-sg e_k``) of one obstacle for ``(k, sg)``.

    ``on_f``: per facet its vertices (or none, then all of ``V`` bound it); a facet's key is the
    lowest ``sg v_k`` of its vertices plus ``d n_k``, an edge's its lowest ``sg x_k``;
    ``member``: the obstacle's facets ``(n_0, n_1, n_2, b + tol)`` (the test of a facet
    candidate's foot).
    """
    ja, jb = _OTHER[k]
    # sg = +-1: sg x is x or -x exactly (and min(-x) is -max(x))
    if sg > 0.0:
        vs = [(v[k], v[ja], v[jb]) for v in V]
        es = [(c0[k], a[k], e[k], a[ja], a[jb], e[ja], e[jb], c0[ja], c1[ja], c0[jb], c1[jb],
               e[k] * e[k]) for a, e, c0, c1 in edges]
    else:
        vs = [(-v[k], v[ja], v[jb]) for v in V]
        es = [(-c1[k], -a[k], -e[k], a[ja], a[jb], e[ja], e[jb], c0[ja], c1[ja], c0[jb], c1[jb],
               (-e[k]) * (-e[k])) for a, e, c0, c1 in edges]
    vs.sort(key=_first)
    es.sort(key=_first)
    fs = []
    for (f, fb), on in zip(facets, on_f, strict=True):
        nk = sg * f[k]
        if nk < 0.0:
            ks = [v[k] for v in (on or V)]
            low = min(ks) if sg > 0.0 else -max(ks)
            na, nb = f[ja], f[jb]
            fs.append((low + d * nk, f[k], na, nb, fb + d,
                       1.0 if na < 0.0 else 0.0 if na > 0.0 else 2.0,
                       1.0 if nb < 0.0 else 0.0 if nb > 0.0 else 2.0))
    fs.sort(key=_first)
    return (np.array(vs, dtype=np.float64).reshape(-1, 3),
            np.array(es, dtype=np.float64).reshape(-1, 12),
            np.array(fs, dtype=np.float64).reshape(-1, 7),
            np.array(member, dtype=np.float64).reshape(-1, 4))


@jit
def extreme_3d(vs: FloatArray, es: FloatArray, fs: FloatArray, member: FloatArray, d: float,
               d2: float, dq: float, lo: tuple[float, float, float],
               hi: tuple[float, float, float], k: int, sg: float, best: float) -> float:
    """``min(sg x_k)`` over ``K``, or ``best`` when that is not larger (3-D, compiled).

    ``vs, es, fs, member``: :func:`feature_orders` of the obstacle for ``(k, sg)``; ``dq`` is
    ``sqrt(d2)`` (the capsules' radius); ``lo``, ``hi`` the box (tuples of three floats: a
    tuple is passed faster than an array is made).
    """
    ja = 1 if k == 0 else 0
    jb = 1 if k == 2 else 2
    la, ha, lb, hb = lo[ja], hi[ja], lo[jb], hi[jb]
    # the vertices: h at the point of R nearest each
    for t in range(vs.shape[0]):
        key, va, vb = vs[t, 0], vs[t, 1], vs[t, 2]
        if not key - d < best:
            break
        ga = la - va if va < la else va - ha if va > ha else 0.0
        gb = lb - vb if vb < lb else vb - hb if vb > hb else 0.0
        g = ga * ga + gb * gb
        if g <= d2:
            x = key - sqrt(d2 - g)
            if x < best:
                best = x
    # the edges whose capsule meets the slab and could pass best: per interval of s the
    # stationary point, clipped (es by the edge's lowest sg x_k: the rest is skipped once
    # d cannot bridge the gap)
    br = np.empty(6)
    for t in range(es.shape[0]):
        key, ak, u = es[t, 0], es[t, 1], es[t, 2]
        if not key - dq < best:
            break
        aa, ab, ea, eb = es[t, 3], es[t, 4], es[t, 5], es[t, 6]
        mna, mxa, mnb, mxb, uu = es[t, 7], es[t, 8], es[t, 9], es[t, 10], es[t, 11]
        ga = la - mxa if mxa < la else mna - ha if mna > ha else 0.0
        gb = lb - mxb if mxb < lb else mnb - hb if mnb > hb else 0.0
        G = ga * ga + gb * gb  # noqa: N806
        if G > d2 or not key - sqrt(d2 - G) < best:
            continue
        if la <= mna and mxa <= ha and lb <= mnb and mxb <= hb:
            # inside R: no breakpoint in (0, 1), the midpoint inside, h affine on the edge
            continue
        # the breakpoints: where the edge crosses the slab's four sides, sorted
        br[0], br[1] = 0.0, 1.0
        nb = 2
        for c, a0, e in ((la, aa, ea), (ha, aa, ea), (lb, ab, eb), (hb, ab, eb)):
            if e != 0.0:
                sb = (c - a0) / e
                if 0.0 < sb < 1.0:
                    br[nb] = sb
                    nb += 1
        sort_head(br, nb)  # as list.sort: ascending
        s1 = br[0]
        for q in range(1, nb):
            s2 = br[q]
            s_lo, s1 = s1, s2
            if not s2 > s_lo or not ak + (s_lo if u > 0.0 else s2) * u - dq < best:
                continue
            sm = 0.5 * (s_lo + s2)
            # the active gaps c0 + c1 s on this interval (0 + 0 s where inside)
            ca0, ca1 = active_gap(aa + sm * ea, la, ha, aa, ea)
            cb0, cb1 = active_gap(ab + sm * eb, lb, hb, ab, eb)
            qa = ca1 * ca1 + cb1 * cb1
            if not qa > 0.0:
                # h is affine here: its minimum is at an end, a vertex or the end of the
                # neighbouring interval, where the clipped minimum is no larger
                continue
            s0 = -(ca0 * ca1 + cb0 * cb1) / qa
            rem = d2 - (ca0 + ca1 * s0) ** 2 - (cb0 + cb1 * s0) ** 2
            if rem < 0.0:
                continue
            sx = s0 - u * sqrt(rem / (qa * (qa + uu)))
            sx = s_lo if sx < s_lo else s2 if sx > s2 else sx
            g = d2 - (ca0 + ca1 * sx) ** 2 - (cb0 + cb1 * sx) ** 2
            if g >= 0.0:
                x = ak + sx * u - sqrt(g)
                if x < best:
                    best = x
    # the corner lines' crossings of the offset facets facing -sg e_k (fs by the lowest
    # x_k = y_k + d n_k a facet can give), kept where the foot y = x - d n is in O
    for t in range(fs.shape[0]):
        key, nk, na, nb_, bd = fs[t, 0], fs[t, 1], fs[t, 2], fs[t, 3], fs[t, 4]
        if not key < best:
            break
        ia, ib = fs[t, 5], fs[t, 6]
        for ua in range(2):
            if (ia == 0.0 and ua == 1) or (ia == 1.0 and ua == 1):
                continue
            ca = (ha if ia == 1.0 else la) if ua == 0 else ha  # (la,), (ha,) or (la, ha)
            for ub in range(2):
                if (ib == 0.0 and ub == 1) or (ib == 1.0 and ub == 1):
                    continue
                cb = (hb if ib == 1.0 else lb) if ub == 0 else hb
                xk = (bd - na * ca - nb_ * cb) / nk
                if not sg * xk < best:
                    continue
                ya, yb, yk = ca - d * na, cb - d * nb_, xk - d * nk
                if k == 0:
                    y0, y1, y2 = yk, ya, yb
                elif k == 1:
                    y0, y1, y2 = ya, yk, yb
                else:
                    y0, y1, y2 = ya, yb, yk
                inside = True
                for r in range(member.shape[0]):
                    if not member[r, 0] * y0 + member[r, 1] * y1 + member[r, 2] * y2 \
                            <= member[r, 3]:
                        inside = False
                        break
                if inside:
                    best = sg * xk
    return best
