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
(per obstacle and ``(k, sg)`` the features are sorted flat tuples, built on first use; the 3-D
pass is :func:`~.box_slab3d.extreme_3d`).
:meth:`ConvexObstacles.clearance` is the exact distance of a point (the box's seed) to the
obstacles, pruned by their bounding boxes. Pure Python floats: a handful of obstacles per call.
"""

from __future__ import annotations

import math

import numpy as np

from ..._typing import FloatArray
from ...geometry.distance import PolyArrays
from .._errors import PlanningError
from .box_slab3d import Orders, extreme_3d, feature_orders

__all__ = ["ConvexObstacles", "k_extreme", "k_range"]

#: An edge ``(a, b - a, min(a_j, b_j), max(a_j, b_j))`` and a facet ``(n, b)``.
_Edge = tuple[list[float], list[float], list[float], list[float]]
_Facet = tuple[list[float], float]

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
        #: per obstacle and ``(k, sg)`` at ``2 k + (sg < 0)`` (3-D): the vertices, edges and
        #: facets facing ``-sg e_k`` in increasing order of a lower bound of their ``sg x_k``
        #: over ``K`` (plus ``d``), built on first use (:meth:`orders`)
        self.order: list[list[Orders | None]] = []
        #: per obstacle (3-D): the facets ``(n_0, n_1, n_2, b + tol)``, and per facet its
        #: vertices (on first use)
        self.member: list[list[tuple[float, float, float, float]]] = []
        self._on_f: list[list[list[list[float]]] | None] = []
        self._on_tol: list[float] = []
        #: ``sqrt(d^2)``, the radius of the edge capsules
        self.dq = math.sqrt(self.d2)
        #: per axis ``k``: the obstacles by ``lo_k`` ascending and by ``hi_k`` descending
        self.by_lo = [sorted(range(ob.m), key=lambda i: self.lo[i][k]) for k in range(self.n)]
        self.by_hi = [sorted(range(ob.m), key=lambda i: -self.hi[i][k]) for k in range(self.n)]
        n, d = self.n, self.d
        # the edges of all obstacles (duplicates of the padding removed) in one array
        E0, E1 = ob.E0.tolist(), ob.E1.tolist()
        pairs = [sorted({(tuple(a), tuple(b)) for a, b in zip(E0[i], E1[i], strict=True)})
                 for i in range(ob.m)]
        P = np.array([p for pi in pairs for p in pi], dtype=float).reshape(-1, 2, n)
        PA, PB = P[:, 0], P[:, 1]
        # b - a, min, max: the same IEEE operations as Python's on the floats
        ea, ee = PA.tolist(), (PB - PA).tolist()
        emn, emx = np.minimum(PA, PB).tolist(), np.maximum(PA, PB).tolist()
        #: per obstacle: the edges ``(a_0, a_1, a_2, e_0, e_1, e_2, |e|^2)`` (``a_2 = e_2 = 0``
        #: in 2-D) and the facets ``(n_0, n_1, n_2, b)`` of :meth:`clearance`
        self.flat_edges: list[list[tuple[float, float, float, float, float, float, float]]] = []
        self.flat_facets: list[list[tuple[float, float, float, float]]] = []
        q = 0
        for i in range(ob.m):
            V = _unpadded(ob.V[i])
            self.verts.append(V)
            r = slice(q, q + len(pairs[i]))
            q = r.stop
            edges = list(zip(ea[r], ee[r], emn[r], emx[r], strict=True))
            self.edges.append(edges)
            flat = []
            for a, e, _, _ in edges:
                a2, e2 = (a[2], e[2]) if n == 3 else (0.0, 0.0)
                flat.append((a[0], a[1], a2, e[0], e[1], e2, e[0] * e[0] + e[1] * e[1] + e2 * e2))
            self.flat_edges.append(flat)
            if n == 2:
                cen = [sum(c) / len(V) for c in zip(*V, strict=True)]
                offset = []
                for (a, e, _, _), b in zip(edges, PB[r].tolist(), strict=True):
                    nrm = math.hypot(e[0], e[1])
                    nv = [e[1] / nrm, -e[0] / nrm]
                    if nv[0] * (cen[0] - a[0]) + nv[1] * (cen[1] - a[1]) > 0.0:
                        nv = [-nv[0], -nv[1]]
                    offset.append(([a[0] + d * nv[0], a[1] + d * nv[1]],
                                   [b[0] + d * nv[0], b[1] + d * nv[1]]))
                self.offset.append(offset)
            else:
                self.offset.append([])
            A = _unpadded(ob.A[i])
            facets = list(zip(A, ob.b[i].tolist()[:len(A)], strict=True))
            self.facets.append(facets)
            self.flat_facets.append([(f[0], f[1], f[2] if n == 3 else 0.0, fb)
                                     for f, fb in facets])
            size = max(1.0, max(abs(v) for v in self.lo[i] + self.hi[i]))
            tol = _IN_TOL * size
            self.tol.append(tol)
            if n == 3:
                self.order.append([None] * 6)
                self.member.append([(f[0], f[1], f[2], fb + tol) for f, fb in facets])
                self._on_f.append(None)
                self._on_tol.append(1e-9 * size)
        if n == 3:  # the compiled extreme loaded now (the first of a process), on no features
            z3 = np.zeros((0, 3))
            extreme_3d(z3, np.zeros((0, 12)), np.zeros((0, 7)), np.zeros((0, 4)), d, self.d2,
                       self.dq, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0, 1.0, math.inf)

    def orders(self, i: int, k: int, sg: float) -> Orders:
        """The sorted features of obstacle ``i`` for ``(k, sg)`` (:attr:`order`, 3-D)."""
        slot = 2 * k + (1 if sg < 0.0 else 0)
        got = self.order[i][slot]
        if got is not None:
            return got
        on_f = self._on_f[i]
        if on_f is None:
            # per facet its vertices (the same residuals for every (k, sg))
            V = self.verts[i]
            tol = self._on_tol[i]
            on_f = self._on_f[i] = [
                [v for v in V if abs(f[0] * v[0] + f[1] * v[1] + f[2] * v[2] - fb) <= tol]
                for f, fb in self.facets[i]]
        got = self.order[i][slot] = feature_orders(self.verts[i], self.edges[i], self.facets[i],
                                                   on_f, self.member[i], self.d, k, sg)
        return got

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
        olo, ohi = self.lo, self.hi
        order = []
        for i in range(self.m):
            ol, oh = olo[i], ohi[i]
            g = 0.0
            for j in range(n):
                yj = y[j]
                gj = ol[j] - yj
                if yj - oh[j] > gj:
                    gj = yj - oh[j]
                if gj > 0.0:
                    g += gj * gj
            order.append((g, i))
        order.sort()
        best = math.inf
        y0, y1, y2 = (y[0], y[1], y[2]) if n == 3 else (y[0], y[1], 0.0)
        for g, i in order:
            if not g < best:
                break
            facets = self.flat_facets[i]
            if n == 3:
                viol = [f0 * y0 + f1 * y1 + f2 * y2 - fb for f0, f1, f2, fb in facets]
            else:
                viol = [f0 * y0 + f1 * y1 - fb for f0, f1, _, fb in facets]
            if max(viol) <= 0.0:
                return 0.0
            for a0, a1, a2, e0, e1, e2, ee in self.flat_edges[i]:
                r0, r1, r2 = y0 - a0, y1 - a1, y2 - a2
                t = (r0 * e0 + r1 * e1 + r2 * e2) / ee if ee > 0.0 else 0.0
                t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
                dd = (r0 - t * e0) ** 2 + (r1 - t * e1) ** 2 + (r2 - t * e2) ** 2
                best = dd if dd < best else best
            if n == 3:
                member = self.member[i]
                for (f0, f1, f2, _), sv in zip(facets, viol, strict=True):
                    if sv > 0.0 and sv * sv < best:
                        p0, p1, p2 = y0 - sv * f0, y1 - sv * f1, y2 - sv * f2
                        for h0, h1, h2, hbt in member:
                            if not h0 * p0 + h1 * p1 + h2 * p2 <= hbt:
                                break
                        else:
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
    vs, es, fs, member = obs.orders(i, k, sg)
    lo3, hi3 = (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2])  # the kernel's type: three floats
    return sg * extreme_3d(vs, es, fs, member, d, d2, obs.dq, lo3, hi3, k, sg, best)
