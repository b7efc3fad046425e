"""The extent along an axis of ``(O ⊕ d-ball) ∩ slab``: exact face limits of boxes near polytopes.

A box ``B = [lo, hi]`` keeps ``d`` from a convex obstacle ``O`` iff it misses the interior of
``O_d = O ⊕ d-ball``. Moving the face ``(k, side)`` sweeps the slab
``S = {x : lo_j <= x_j <= hi_j, j != k}`` along axis ``k``, so the face may move up to the
nearest point, along ``k``, of ``K = O_d ∩ S`` (closed form, exact up to rounding):

``min_{x in K} x_k = min_{y in O} h(y)``, ``h(y) = y_k - sqrt(d^2 - g(y))`` with
``g(y) = dist^2(y_{-k}, R)`` (``R`` the slab's rectangle: the lowest point of the ball around
``y`` inside ``S`` lies above the point of ``R`` nearest ``y_{-k}``); ``max x_k`` is the same with
``+ sqrt``. ``h`` is convex (a partial minimisation of a jointly convex problem), ``C^1`` (``g``
is), and on each region of a fixed clamping pattern of ``y_{-k}`` against ``R`` it is
``y_k - sqrt(d^2 - q(y))`` with ``q`` a quadratic. Its minimum over the polytope is in the relative
interior of a face of ``O``, where it is stationary on the face's affine hull:

* on an edge ``p(s) = a + s e``: per interval of ``s`` between the crossings of ``p_j(s)`` with
  ``lo_j``/``hi_j``, ``q(s) = A (s - s0)^2 + q0``, and ``h`` has the single stationary point
  ``s* = s0 - e_k sqrt((d^2 - q0) / (A (A + e_k^2)))`` (``+`` for the maximum), clipped to the
  interval (``h`` is convex there; a clipped point stays where ``q <= d^2`` whenever the interval
  meets it); ``A = 0``: ``h`` is affine, its minimum at an end: a vertex, or the end of a
  neighbouring interval (whose clipped minimum is no larger). The vertices are edge ends. In
  2-D these are the vertex arcs ``v - d e_k`` and ``v_k - sqrt(d^2 - (v_j - c)^2)`` and the
  offset edges crossing the strip lines.
* (3-D) in a facet with outward unit normal ``n``: the gradient of ``h`` is ``(y - x) / w``
  (``x`` the point of ``K``, ``w = y_k - x_k``), parallel to ``n`` only where ``x = y + d n``
  lies on a corner line of the slab (``x_{-k}`` a corner of ``R``, the one ``n_{-k}`` points
  away from; both when a component is 0), i.e. the corner line's crossing of the offset facet,
  kept when ``y = x - d n`` is in ``O``. Elsewhere the gradient is not parallel to ``n`` unless
  ``n`` has a zero component ``j != k``, where ``h`` is constant along a direction of the facet
  and its minimum is also reached on an edge or at a corner line (both evaluated).

``O``'s interior holds no stationary point (``dh/dy_k = 1``). Every candidate is a point of
``K`` (rounding aside), so the extremes are exact; in 3-D an edge is evaluated only where its
capsule could pass the vertices' extremes, a facet only where it could pass those found so far
(per obstacle and ``(k, sg)`` the features are precomputed as sorted flat tuples).
:meth:`ConvexObstacles.clearance` is the exact distance of a point (the box's seed) to the
obstacles, pruned by their bounding boxes. Pure Python floats: a handful of obstacles per call.
"""

from __future__ import annotations

import math

from ..._typing import FloatArray
from ...geometry.distance import PolyArrays
from .._errors import PlanningError

__all__ = ["ConvexObstacles", "k_extreme", "k_range"]

#: An edge ``(a, b - a, min(a_j, b_j), max(a_j, b_j))`` and a facet ``(n, b)``.
_Edge = tuple[list[float], list[float], list[float], list[float]]
_Facet = tuple[list[float], float]
#: Per ``(k, sg)`` (3-D), the other axes ``ja < jb``: a vertex ``(sg v_k, v_ja, v_jb)``, an
#: edge ``(key, sg a_k, sg e_k, a_ja, a_jb, e_ja, e_jb, min_ja, max_ja, min_jb, max_jb)`` and a
#: facet ``(key, n_k, n_ja, n_jb, b, ia, ib)`` (``ia``, ``ib``: the corners of the slab's
#: rectangle on each axis, 1 the upper, 0 the lower, 2 both), each sorted by its first entry.
_V3 = tuple[float, float, float]
_E3 = tuple[float, float, float, float, float, float, float, float, float, float, float]
_F3 = tuple[float, float, float, float, float, int, int]
_Orders = tuple[list[_V3], list[_E3], list[_F3]]

#: Rounding tolerance (x the obstacle's coordinates' size): a facet candidate's foot in ``O``,
#: the narrowing of a slab where ``K`` touches the box.
_IN_TOL = 1e-12


def _unpadded(x: FloatArray) -> list[list[float]]:
    """The rows of a :func:`~safe_deepc_gym.geometry.distance.pad_stack` block, padding removed."""
    rows = x.tolist()
    while len(rows) > 1 and rows[-1] == rows[0]:
        rows.pop()
    return rows


class ConvexObstacles:
    """Per-scene lists of the obstacles' features (Python floats, padding removed) for ``d``.

    Parameters
    ----------
    ob : PolyArrays
        The obstacles' padded arrays (:attr:`~safe_deepc_gym.planning.SceneGeometry.obs`).
    d : float
        The distance the boxes keep (m, > 0).
    """

    def __init__(self, ob: PolyArrays, d: float) -> None:
        if not (math.isfinite(d) and d > 0.0):
            raise PlanningError(f"the distance to keep must be finite and > 0, got {d}")
        self.n = int(ob.V.shape[2])
        if self.n not in (2, 3):
            raise PlanningError(f"boxes near general polytopes need 2-D or 3-D, got {self.n}-D")
        self.d = float(d)
        self.d2 = self.d * self.d
        self.lo: list[list[float]] = ob.lo.tolist()
        self.hi: list[list[float]] = ob.hi.tolist()
        #: per obstacle: vertices
        self.verts: list[list[list[float]]] = []
        #: per obstacle: edges ``(a, b - a, min(a_j, b_j), max(a_j, b_j))``
        self.edges: list[list[_Edge]] = []
        #: per obstacle (2-D): the offset edges ``(a + d n, b + d n)``, ``n`` the outward normal
        self.offset: list[list[tuple[list[float], list[float]]]] = []
        #: per obstacle: facets ``(n, b)`` (unit outward normals)
        self.facets: list[list[_Facet]] = []
        #: per obstacle: the rounding tolerance (x its coordinates' size) of the membership
        #: test of a facet candidate's foot and of the narrowed slab of a contact
        self.tol: list[float] = []
        #: per obstacle and ``(k, sg)`` (3-D): the vertices, edges and facets facing ``-sg e_k``
        #: in increasing order of a lower bound of their ``sg x_k`` over ``K`` (plus ``d``)
        self.order: list[dict[tuple[int, float], _Orders]] = []
        #: per axis ``k``: the obstacles by ``lo_k`` ascending and by ``hi_k`` descending
        self.by_lo = [sorted(range(ob.m), key=lambda i: self.lo[i][k]) for k in range(self.n)]
        self.by_hi = [sorted(range(ob.m), key=lambda i: -self.hi[i][k]) for k in range(self.n)]
        for i in range(ob.m):
            V = _unpadded(ob.V[i])
            self.verts.append(V)
            cen = [sum(c) / len(V) for c in zip(*V, strict=True)]
            pairs = sorted({(tuple(a), tuple(b)) for a, b in zip(
                ob.E0[i].tolist(), ob.E1[i].tolist(), strict=True)})
            edges, offset = [], []
            for a, b in pairs:
                e = [q - p for p, q in zip(a, b, strict=True)]
                edges.append((list(a), e, [min(p, q) for p, q in zip(a, b, strict=True)],
                              [max(p, q) for p, q in zip(a, b, strict=True)]))
                if self.n == 2:
                    nrm = math.hypot(e[0], e[1])
                    nv = [e[1] / nrm, -e[0] / nrm]
                    if nv[0] * (cen[0] - a[0]) + nv[1] * (cen[1] - a[1]) > 0.0:
                        nv = [-nv[0], -nv[1]]
                    offset.append(([a[0] + self.d * nv[0], a[1] + self.d * nv[1]],
                                   [b[0] + self.d * nv[0], b[1] + self.d * nv[1]]))
            self.edges.append(edges)
            self.offset.append(offset)
            A = _unpadded(ob.A[i])
            self.facets.append(list(zip(A, ob.b[i].tolist()[:len(A)], strict=True)))
            size = max(1.0, max(abs(v) for v in self.lo[i] + self.hi[i]))
            self.tol.append(_IN_TOL * size)
            if self.n == 3:
                self.order.append(self._orders(i, 1e-9 * size))

    def _orders(self, i: int, tol: float) -> dict[tuple[int, float], _Orders]:
        """The sorted features of obstacle ``i`` per ``(k, sg)`` (:attr:`order`)."""
        V, d = self.verts[i], self.d
        # per facet its vertices (the same residuals for every (k, sg))
        on_f = [[v for v in V if abs(f[0] * v[0] + f[1] * v[1] + f[2] * v[2] - fb) <= tol]
                for f, fb in self.facets[i]]
        out = {}
        for k in range(3):
            ja, jb = (1, 2) if k == 0 else (0, 2) if k == 1 else (0, 1)
            for sg in (1.0, -1.0):
                vs = sorted(((sg * v[k], v[ja], v[jb]) for v in V), key=lambda x: x[0])
                es = sorted((((c0[k] if sg > 0.0 else -c1[k]), sg * a[k], sg * e[k], a[ja],
                              a[jb], e[ja], e[jb], c0[ja], c1[ja], c0[jb], c1[jb])
                             for a, e, c0, c1 in self.edges[i]), key=lambda x: x[0])
                fs = []
                for (f, fb), on in zip(self.facets[i], on_f, strict=True):
                    nk = sg * f[k]
                    if nk < 0.0:
                        low = min(sg * v[k] for v in (on or V))
                        na, nb = f[ja], f[jb]
                        fs.append((low + d * nk, f[k], na, nb, fb,
                                   1 if na < 0.0 else 0 if na > 0.0 else 2,
                                   1 if nb < 0.0 else 0 if nb > 0.0 else 2))
                fs.sort(key=lambda x: x[0])
                out[(k, sg)] = (vs, es, fs)
        return out

    @property
    def m(self) -> int:
        """Number of obstacles."""
        return len(self.edges)

    def clearance(self, y: list[float]) -> float:
        """Distance of the point ``y`` to the nearest obstacle (0 inside one, ``inf`` without).

        The obstacles in the order of their bounding-box distance, each only while that lower
        bound is below the best so far: the distance to the edges (and, in 3-D, to the facets
        whose foot is in the obstacle) of an obstacle ``y`` is outside of.
        """
        n = self.n
        order = []
        for i in range(self.m):
            g = 0.0
            for j in range(n):
                gj = self.lo[i][j] - y[j]
                if y[j] - self.hi[i][j] > gj:
                    gj = y[j] - self.hi[i][j]
                if gj > 0.0:
                    g += gj * gj
            order.append((g, i))
        order.sort()
        best = math.inf
        y0, y1, y2 = (y[0], y[1], y[2]) if n == 3 else (y[0], y[1], 0.0)
        for g, i in order:
            if not g < best:
                break
            facets = self.facets[i]
            if n == 3:
                viol = [f[0] * y0 + f[1] * y1 + f[2] * y2 - fb for f, fb in facets]
            else:
                viol = [f[0] * y0 + f[1] * y1 - fb for f, fb in facets]
            if max(viol) <= 0.0:
                return 0.0
            for a, e, _, _ in self.edges[i]:
                r0, r1 = y0 - a[0], y1 - a[1]
                r2 = y2 - a[2] if n == 3 else 0.0
                e0, e1 = e[0], e[1]
                e2 = e[2] if n == 3 else 0.0
                ee = e0 * e0 + e1 * e1 + e2 * e2
                t = (r0 * e0 + r1 * e1 + r2 * e2) / ee if ee > 0.0 else 0.0
                t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
                dd = (r0 - t * e0) ** 2 + (r1 - t * e1) ** 2 + (r2 - t * e2) ** 2
                best = dd if dd < best else best
            if n == 3:
                tol = self.tol[i]
                for (f, _), sv in zip(facets, viol, strict=True):
                    if sv > 0.0 and sv * sv < best:
                        p0, p1, p2 = y0 - sv * f[0], y1 - sv * f[1], y2 - sv * f[2]
                        if all(h[0] * p0 + h[1] * p1 + h[2] * p2 <= hb + tol
                               for h, hb in facets):
                            best = sv * sv
        return math.sqrt(best)


def k_range(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int
            ) -> tuple[float, float]:
    """``(min, max)`` of ``x_k`` over ``K = (O_i ⊕ d-ball) ∩ slab`` (``(inf, -inf)`` if empty).

    The slab is ``lo_j <= x_j <= hi_j`` for ``j != k`` (``lo[k]``, ``hi[k]`` are not read).
    """
    return k_extreme(obs, i, lo, hi, k, 1.0), k_extreme(obs, i, lo, hi, k, -1.0)


def k_extreme(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int,
              sg: float, cap: float | None = None) -> float:
    """``min`` (``sg = 1``) or ``max`` (``sg = -1``) of ``x_k`` over ``K`` of :func:`k_range`.

    Computed as ``sg min(sg x_k)``, of which only values below ``sg cap`` are sought: the result
    is exact when it is on the near side of ``cap`` (``< cap`` for ``sg = 1``; no cap: ``None``),
    else ``cap`` itself (the extreme is not nearer). The vertices first (``h`` at the point of ``R``
    nearest each), then in 2-D the offset edges on the strip lines, in 3-D the edges whose
    capsule could still pass that extreme and the corner lines. ``inf * sg`` when ``K`` is empty.
    """
    d, d2 = obs.d, obs.d2
    best = math.inf if cap is None else sg * cap  # of sg x_k
    if obs.n == 2:
        j = 1 - k
        lj, hj = lo[j], hi[j]
        for v in obs.verts[i]:
            vj = v[j]
            g = lj - vj if vj < lj else vj - hj if vj > hj else 0.0
            if g <= d:
                x = sg * v[k] - (math.sqrt(d2 - g * g) if g > 0.0 else d)
                if x < best:
                    best = x
        for p, q in obs.offset[i]:
            pj, qj = p[j], q[j]
            if pj == qj:
                continue
            for c in (lj, hj):
                if (pj - c) * (qj - c) <= 0.0:
                    x = sg * (p[k] + (c - pj) / (qj - pj) * (q[k] - p[k]))
                    if x < best:
                        best = x
        return sg * best
    ja, jb = (1, 2) if k == 0 else (0, 2) if k == 1 else (0, 1)
    la, ha, lb, hb = lo[ja], hi[ja], lo[jb], hi[jb]
    vs, es, fs = obs.order[i][(k, sg)]
    for key, va, vb in vs:
        if not key - d < best:
            break
        ga = la - va if va < la else va - ha if va > ha else 0.0
        gb = lb - vb if vb < lb else vb - hb if vb > hb else 0.0
        g = ga * ga + gb * gb
        if g <= d2:
            x = key - math.sqrt(d2 - g)
            if x < best:
                best = x
    best = _capsules(es, la, ha, lb, hb, d2, best)
    return sg * _corner_lines(obs, i, fs, la, ha, lb, hb, k, ja, jb, sg, best)


def _capsules(es: list[_E3], la: float, ha: float, lb: float, hb: float, d2: float,
              best: float) -> float:
    """Fold into ``best`` (of ``sg x_k``) the minima of ``sg h`` inside the edges (3-D).

    Per interval of ``s`` the stationary point, clipped. An edge is skipped when its capsule
    misses the slab or cannot pass ``best``: its points of ``K`` lie within ``sqrt(d^2 - G)``
    of the edge's range along ``k``, ``G`` the squared distance of its bounding box to ``R``
    (``es`` is in increasing order of that range's end: the rest is skipped once ``d`` cannot
    bridge the gap).
    """
    d = math.sqrt(d2)
    for key, ak, u, aa, ab, ea, eb, mna, mxa, mnb, mxb in es:
        if not key - d < best:
            break
        ga = la - mxa if mxa < la else mna - ha if mna > ha else 0.0
        gb = lb - mxb if mxb < lb else mnb - hb if mnb > hb else 0.0
        G = ga * ga + gb * gb
        if G > d2 or not key - math.sqrt(d2 - G) < best:
            continue
        br = [0.0, 1.0]
        if ea != 0.0:
            for c in (la, ha):
                s = (c - aa) / ea
                if 0.0 < s < 1.0:
                    br.append(s)
        if eb != 0.0:
            for c in (lb, hb):
                s = (c - ab) / eb
                if 0.0 < s < 1.0:
                    br.append(s)
        if len(br) > 2:
            br.sort()
        for q in range(len(br) - 1):
            s1, s2 = br[q], br[q + 1]
            if not s2 > s1 or not ak + (s1 if u > 0.0 else s2) * u - d < best:
                continue
            sm = 0.5 * (s1 + s2)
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
            s = s0 - u * math.sqrt(rem / (qa * (qa + u * u)))
            s = s1 if s < s1 else s2 if s > s2 else s
            g = d2 - (ca0 + ca1 * s) ** 2 - (cb0 + cb1 * s) ** 2
            if g >= 0.0 and ak + s * u - math.sqrt(g) < best:
                best = ak + s * u - math.sqrt(g)
    return best


def _corner_lines(obs: ConvexObstacles, i: int, fs: list[_F3], la: float, ha: float,
                  lb: float, hb: float, k: int, ja: int, jb: int, sg: float,
                  best: float) -> float:
    """Fold into ``best`` (of ``sg x_k``) the corner lines' crossings of the offset facets (3-D).

    The lowest point of a corner line in ``O_d`` is on a facet facing down (``n_k < 0``), the
    highest on one facing up; ``x_k = y_k + d n_k`` with ``y`` in the facet bounds what it can
    give (``fs``: those facets in increasing order of that bound).
    """
    d = obs.d
    facets = obs.facets[i]
    tol = obs.tol[i]
    ca_all, cb_all = ((la,), (ha,), (la, ha)), ((lb,), (hb,), (lb, hb))
    y = [0.0, 0.0, 0.0]
    for key, nk, na, nb, beta, ia, ib in fs:
        if not key < best:
            break
        for ca in ca_all[ia]:
            for cb in cb_all[ib]:
                xk = (beta + d - na * ca - nb * cb) / nk
                if not sg * xk < best:
                    continue
                y[ja], y[jb], y[k] = ca - d * na, cb - d * nb, xk - d * nk
                y0, y1, y2 = y
                for f, fb in facets:
                    if not f[0] * y0 + f[1] * y1 + f[2] * y2 <= fb + tol:
                        break
                else:
                    best = sg * xk
    return best
