"""The 3-D extreme of :mod:`.box_slab` in one pass: vertices, edge capsules, corner lines.

``sg min(sg x_k)`` over ``K = (O ⊕ d-ball) ∩ slab`` (the theory is in :mod:`.box_slab`): the
vertices, then the edges whose capsule could pass the extreme so far (the stationary point of
each interval of fixed clamping pattern, clipped), then the corner lines' crossings of the offset
facets facing ``-sg e_k``. The features of an obstacle are sorted per ``(k, sg)`` by a lower
bound of what they can give, on first use (:func:`feature_orders`; many ``(k, sg)`` of an
obstacle are never asked), so that each loop stops at the first feature that cannot pass the
extreme so far. One function without helpers: a call takes ~10 us in Python, where each
further call and tuple of arguments showed.
"""

from __future__ import annotations

from math import sqrt
from operator import itemgetter

__all__ = ["Orders", "extreme_3d", "feature_orders"]

#: Per ``(k, sg)``, the other axes ``ja < jb``: a vertex ``(sg v_k, v_ja, v_jb)``, an edge
#: ``(key, sg a_k, sg e_k, a_ja, a_jb, e_ja, e_jb, min_ja, max_ja, min_jb, max_jb, (sg e_k)^2)``
#: and a facet ``(key, n_k, n_ja, n_jb, b + d, ia, ib, member)`` (``ia``, ``ib``: the corners of
#: the slab's rectangle on each axis, 1 the upper, 0 the lower, 2 both; ``member``: the facets
#: ``(n_0, n_1, n_2, b + tol)`` of the foot's test), each sorted by its key.
_V3 = tuple[float, float, float]
_E3 = tuple[float, float, float, float, float, float, float, float, float, float, float, float]
_M3 = tuple[float, float, float, float]
_F3 = tuple[float, float, float, float, float, int, int, list[_M3]]
Orders = tuple[list[_V3], list[_E3], list[_F3]]
#: The other axes of each axis.
_OTHER = ((1, 2), (0, 2), (0, 1))
_first = itemgetter(0)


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
                       1 if na < 0.0 else 0 if na > 0.0 else 2,
                       1 if nb < 0.0 else 0 if nb > 0.0 else 2, member))
    fs.sort(key=_first)
    return vs, es, fs


def extreme_3d(orders: Orders, d: float, d2: float, dq: float, lo: list[float],
               hi: list[float], k: int, sg: float, best: float) -> float:
    """``min(sg x_k)`` over ``K``, or ``best`` when that is not larger (3-D).

    ``orders``: :func:`feature_orders` of the obstacle for ``(k, sg)``; ``dq`` is ``sqrt(d2)``
    (the capsules' radius).
    """
    vs, es, fs = orders
    ja, jb = _OTHER[k]
    la, ha, lb, hb = lo[ja], hi[ja], lo[jb], hi[jb]
    # the vertices: h at the point of R nearest each
    for key, va, vb in vs:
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
    for key, ak, u, aa, ab, ea, eb, mna, mxa, mnb, mxb, uu in es:
        if not key - dq < best:
            break
        ga = la - mxa if mxa < la else mna - ha if mna > ha else 0.0
        gb = lb - mxb if mxb < lb else mnb - hb if mnb > hb else 0.0
        G = ga * ga + gb * gb
        if G > d2 or not key - sqrt(d2 - G) < best:
            continue
        if la <= mna and mxa <= ha and lb <= mnb and mxb <= hb:
            # inside R: no breakpoint in (0, 1), the midpoint inside, h affine on the edge
            continue
        br = [0.0, 1.0]  # the breakpoints: where the edge crosses the slab's four sides
        for c, a0, e in ((la, aa, ea), (ha, aa, ea), (lb, ab, eb), (hb, ab, eb)):
            if e != 0.0 and 0.0 < (s := (c - a0) / e) < 1.0:
                br.append(s)
        if len(br) > 2:
            br.sort()
        s1 = br[0]
        for s2 in br[1:]:
            s_lo, s1 = s1, s2
            if not s2 > s_lo or not ak + (s_lo if u > 0.0 else s2) * u - dq < best:
                continue
            sm = 0.5 * (s_lo + s2)
            # the active gaps c0 + c1 s on this interval (0 + 0 s where inside)
            pa, pb = aa + sm * ea, ab + sm * eb
            ca0, ca1 = (la - aa, -ea) if pa < la else (aa - ha, ea) if pa > ha else (0.0, 0.0)
            cb0, cb1 = (lb - ab, -eb) if pb < lb else (ab - hb, eb) if pb > hb else (0.0, 0.0)
            qa = ca1 * ca1 + cb1 * cb1
            if not qa > 0.0:
                # h is affine here: its minimum is at an end, a vertex or the end of the
                # neighbouring interval, where the clipped minimum is no larger
                continue
            s0 = -(ca0 * ca1 + cb0 * cb1) / qa
            rem = d2 - (ca0 + ca1 * s0) ** 2 - (cb0 + cb1 * s0) ** 2
            if rem < 0.0:
                continue
            s = s0 - u * sqrt(rem / (qa * (qa + uu)))
            s = s_lo if s < s_lo else s2 if s > s2 else s
            g = d2 - (ca0 + ca1 * s) ** 2 - (cb0 + cb1 * s) ** 2
            if g >= 0.0:
                x = ak + s * u - sqrt(g)
                if x < best:
                    best = x
    # the corner lines' crossings of the offset facets facing -sg e_k (fs by the lowest
    # x_k = y_k + d n_k a facet can give), kept where the foot y = x - d n is in O
    cas, cbs = ((la,), (ha,), (la, ha)), ((lb,), (hb,), (lb, hb))
    for key, nk, na, nb, bd, ia, ib, member in fs:
        if not key < best:
            break
        for ca in cas[ia]:
            for cb in cbs[ib]:
                xk = (bd - na * ca - nb * cb) / nk
                if not sg * xk < best:
                    continue
                ya, yb, yk = ca - d * na, cb - d * nb, xk - d * nk
                y0, y1, y2 = (yk, ya, yb) if k == 0 else (ya, yk, yb) if k == 1 else (ya, yb, yk)
                for f0, f1, f2, fbt in member:
                    if not f0 * y0 + f1 * y1 + f2 * y2 <= fbt:
                        break
                else:
                    best = sg * xk
    return best
