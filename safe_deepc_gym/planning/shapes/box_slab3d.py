"""The 3-D extreme of :mod:`.box_slab` in one pass: vertices, edge capsules, corner lines.

``sg min(sg x_k)`` over ``K = (O ⊕ d-ball) ∩ slab`` (the theory is in :mod:`.box_slab`): the
vertices, then the edges whose capsule could pass the extreme so far (the stationary point of
each interval of fixed clamping pattern, clipped), then the corner lines' crossings of the offset
facets facing ``-sg e_k``. The features of an obstacle are sorted per ``(k, sg)`` by a lower
bound of what they can give, on first use (:func:`build_orders`; many ``(k, sg)`` of an
obstacle are never asked), so that each loop stops at the first feature that cannot pass the
extreme so far. Compiled (:mod:`safe_deepc_gym._jit`), on the features as float arrays.
"""

from __future__ import annotations

from math import sqrt

import numpy as np

from ..._jit import jit, sort_head
from ..._typing import FloatArray, IntArray
from ...geometry.segment_box import active_gap

__all__ = ["build_orders", "extreme_3d"]


@jit
def _insert(buf: FloatArray, start: int, q: int) -> int:
    """Move the row ``buf[q]`` down past the rows of ``buf[start:q]`` with a larger key.

    The key is column 0: a stable insertion sort, one row at a time, in the order of
    ``list.sort``. Returns the row's new index.
    """
    key = buf[q, 0]
    j = q
    while j > start and buf[j - 1, 0] > key:
        j -= 1
    if j < q:
        for c in range(buf.shape[1]):
            x = buf[q, c]
            for r in range(q, j, -1):
                buf[r, c] = buf[r - 1, c]
            buf[j, c] = x
    return j


@jit
def build_orders(V: FloatArray, vo: IntArray, E: FloatArray, eo: IntArray, F: FloatArray,
                 fo: IntArray, on_tol: float, d: float, i: int, s: int, VS: FloatArray,
                 ES: FloatArray, FS: FloatArray) -> int:
    """Sort the features of obstacle ``i`` for ``(k, sg)`` (slot ``s = 2 k + (sg < 0)``).

    ``V[vo[i]:vo[i + 1]]`` its vertices, ``E[eo[i]:eo[i + 1]]`` its edges ``(a, b - a,
    min(a_j, b_j), max(a_j, b_j))``, ``F[fo[i]:fo[i + 1]]`` its facets ``(n, b)``. Written, in
    increasing order of their key, to the obstacle's rows of the slot (``ja < jb`` the other
    axes): in ``VS[s]`` the vertices ``(sg v_k, v_ja, v_jb)``, in ``ES[s]`` the edges ``(key, sg
    a_k, sg e_k, a_ja, a_jb, e_ja, e_jb, min_ja, max_ja, min_jb, max_jb, (sg e_k)^2)`` (key: the
    edge's lowest ``sg x_k``), in ``FS[s]`` the facets facing ``-sg e_k`` ``(key, n_k, n_ja,
    n_jb, b + d, ia, ib)`` (key: the lowest ``sg v_k`` of the facet's vertices, those within
    ``on_tol`` of it or else all, plus ``d sg n_k``; ``ia``, ``ib``: the corners of the slab's
    rectangle on each axis, 1 the upper, 0 the lower, 2 both). Returns the number of facets.
    """
    k = s // 2
    neg = s % 2 == 1
    sg = -1.0 if neg else 1.0
    ja = 1 if k == 0 else 0
    jb = 1 if k == 2 else 2
    v0, v1 = vo[i], vo[i + 1]
    vs = VS[s]
    for t in range(v0, v1):
        vs[t, 0] = -V[t, k] if neg else V[t, k]
        vs[t, 1], vs[t, 2] = V[t, ja], V[t, jb]
        _insert(vs, v0, t)
    es = ES[s]
    for t in range(eo[i], eo[i + 1]):
        row = E[t]
        ak, ek = row[k], row[3 + k]
        if neg:
            es[t, 0], es[t, 1], es[t, 2] = -row[9 + k], -ak, -ek
        else:
            es[t, 0], es[t, 1], es[t, 2] = row[6 + k], ak, ek
        es[t, 3], es[t, 4], es[t, 5], es[t, 6] = row[ja], row[jb], row[3 + ja], row[3 + jb]
        es[t, 7], es[t, 8] = row[6 + ja], row[9 + ja]
        es[t, 9], es[t, 10] = row[6 + jb], row[9 + jb]
        es[t, 11] = es[t, 2] * es[t, 2]
        _insert(es, eo[i], t)
    fs = FS[s]
    f0 = fo[i]
    nf = 0
    for t in range(f0, fo[i + 1]):
        n0, n1, n2, fb = F[t, 0], F[t, 1], F[t, 2], F[t, 3]
        fk = F[t, k]
        nk = sg * fk
        if not nk < 0.0:
            continue
        # the lowest sg v_k of the facet's vertices (the first of equals, as min and max)
        low = 0.0
        seen = False
        for every in range(2):
            for u in range(v0, v1):
                if every == 0 and not abs(n0 * V[u, 0] + n1 * V[u, 1] + n2 * V[u, 2]
                                          - fb) <= on_tol:
                    continue
                x = V[u, k]
                if not seen or (x < low if not neg else x > low):
                    low = x
                    seen = True
            if seen:
                break
        if neg:
            low = -low
        na, nb = F[t, ja], F[t, jb]
        q = f0 + nf
        fs[q, 0], fs[q, 1], fs[q, 2], fs[q, 3], fs[q, 4] = low + d * nk, fk, na, nb, fb + d
        fs[q, 5] = 1.0 if na < 0.0 else 0.0 if na > 0.0 else 2.0
        fs[q, 6] = 1.0 if nb < 0.0 else 0.0 if nb > 0.0 else 2.0
        _insert(fs, f0, q)
        nf += 1
    return nf


@jit
def extreme_3d(vs: FloatArray, es: FloatArray, fs: FloatArray, member: FloatArray, d: float,
               d2: float, dq: float, lo: FloatArray, hi: FloatArray, k: int, sg: float,
               best: float) -> float:
    """``min(sg x_k)`` over ``K``, or ``best`` when that is not larger (3-D, compiled).

    ``vs, es, fs``: the obstacle's rows of :func:`build_orders` for ``(k, sg)``; ``member``: its
    facets ``(n_0, n_1, n_2, b + tol)`` (the test of a facet candidate's foot); ``dq`` is
    ``sqrt(d2)`` (the capsules' radius); ``lo``, ``hi`` the box.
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
