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
(per obstacle and ``(k, sg)`` the features are sorted rows, built on first use; the 3-D
pass is :func:`~.box_slab3d.extreme_3d`). :func:`slab_extreme` is compiled, on the obstacles'
features packed in float arrays (:class:`SlabData`), and so is
:meth:`ConvexObstacles.clearance`, the exact distance of a point (the box's seed) to the
obstacles, pruned by their bounding boxes.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..._jit import jit, plain
from ..._typing import BoolArray, FloatArray, IntArray
from ...geometry.distance import PolyArrays
from .._errors import PlanningError
from .box_kernels import box_gap2
from .box_slab3d import build_orders, extreme_3d

__all__ = ["ConvexObstacles", "SlabData", "k_extreme", "k_range", "slab_extreme"]

#: Rounding tolerance (x the obstacle's coordinates' size): a facet candidate's foot in ``O``,
#: the narrowing of a slab where ``K`` touches the box.
_IN_TOL = 1e-12


class SlabData(NamedTuple):
    """The obstacles' features packed in arrays for the compiled face limits.

    Obstacle ``i``'s rows of a feature ``X`` are ``X[xo[i]:xo[i + 1]]``.
    """

    #: bounding boxes, ``(m, n)``
    lo: FloatArray
    hi: FloatArray
    #: per axis ``k``: the obstacles by ``lo_k`` ascending and by ``hi_k`` descending, ``(n, m)``
    by_lo: IntArray
    by_hi: IntArray
    #: per obstacle: the rounding tolerance of a foot's test and of a contact's narrowed slab
    tol: FloatArray
    #: vertices ``(nv, n)`` and offsets ``(m + 1,)``
    V: FloatArray
    vo: IntArray
    #: edges ``(a, b - a, min(a_j, b_j), max(a_j, b_j))`` (``(ne, 4 n)``) and (2-D) the
    #: offset edges ``(a + d n, b + d n)``, ``n`` the outward normal (``(ne, 4)``)
    E: FloatArray
    offset: FloatArray
    eo: IntArray
    #: facets ``(n_0, n_1, n_2, b)`` with unit outward normals (``n_2 = 0`` in 2-D, ``(nf,
    #: 4)``), the foot's test rows ``(n, b + tol)``, and offsets
    F: FloatArray
    member: FloatArray
    fo: IntArray
    #: per obstacle (3-D): the tolerance of a vertex on a facet
    on_tol: FloatArray
    #: per obstacle and slot ``s = 2 k + (sg < 0)`` (3-D): whether its rows of ``VS``, ``ES``,
    #: ``FS`` (:func:`~.box_slab3d.build_orders`) are built, and its number of facets in ``FS``
    built: BoolArray
    nfs: IntArray
    VS: FloatArray
    ES: FloatArray
    FS: FloatArray


def _unpadded(x: FloatArray) -> list[list[float]]:
    """The rows of a :func:`~safe_deepc_gym.geometry.distance.pad_stack` block, padding removed."""
    rows = x.tolist()
    while len(rows) > 1 and rows[-1] == rows[0]:
        rows.pop()
    return rows


def _offsets(counts: list[int]) -> IntArray:
    return np.concatenate([[0], np.cumsum(counts, dtype=np.intp)]).astype(np.intp)


class ConvexObstacles:
    """The obstacles' features (padding removed) for the box faces that keep ``d`` from them.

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
        #: ``sqrt(d^2)``, the radius of the edge capsules
        self.dq = math.sqrt(self.d2)
        n, d, m = self.n, self.d, ob.m
        olo = np.array(ob.lo, dtype=np.float64).reshape(m, n)
        ohi = np.array(ob.hi, dtype=np.float64).reshape(m, n)
        # the edges of all obstacles (duplicates of the padding removed) in one array
        E0, E1 = ob.E0.tolist(), ob.E1.tolist()
        pairs = [sorted({(tuple(a), tuple(b)) for a, b in zip(E0[i], E1[i], strict=True)})
                 for i in range(m)]
        P = np.array([p for pi in pairs for p in pi], dtype=float).reshape(-1, 2, n)
        PA, PB = P[:, 0], P[:, 1]
        E = np.concatenate([PA, PB - PA, np.minimum(PA, PB), np.maximum(PA, PB)], axis=1)
        # the rounding tolerances (x the obstacle's coordinates' size)
        size = np.maximum(1.0, np.abs(np.concatenate([olo, ohi], axis=1)).max(axis=1,
                                                                             initial=0.0))
        tol = _IN_TOL * size
        verts: list[list[float]] = []
        offset: list[list[float]] = []
        facets: list[list[float]] = []
        member: list[list[float]] = []
        nv, nf = [], []
        ea, ee, eb = PA.tolist(), E[:, n:2 * n].tolist(), PB.tolist()
        q = 0
        for i in range(m):
            V = _unpadded(ob.V[i])
            verts += V
            nv.append(len(V))
            r = slice(q, q + len(pairs[i]))
            q = r.stop
            if n == 2:  # the offset edges, along the outward normals (Python floats)
                cen = [sum(c) / len(V) for c in zip(*V, strict=True)]
                for a, e, b in zip(ea[r], ee[r], eb[r], strict=True):
                    nrm = math.hypot(e[0], e[1])
                    nv0, nv1 = e[1] / nrm, -e[0] / nrm
                    if nv0 * (cen[0] - a[0]) + nv1 * (cen[1] - a[1]) > 0.0:
                        nv0, nv1 = -nv0, -nv1
                    offset.append([a[0] + d * nv0, a[1] + d * nv1, b[0] + d * nv0, b[1] + d * nv1])
            A = _unpadded(ob.A[i])
            fbs = ob.b[i].tolist()[:len(A)]
            # (n_0, n_1, n_2, b), n_2 = 0 in 2-D
            rows = [[f[0], f[1], f[2] if n == 3 else 0.0, fb] for f, fb in zip(A, fbs, strict=True)]
            facets += rows
            t = float(tol[i])
            member += [[f0, f1, f2, fb + t] for f0, f1, f2, fb in rows]
            nf.append(len(rows))
        n_v, n_e = len(verts), E.shape[0]
        three = n == 3
        #: the packed features of :func:`slab_extreme` and the face limits
        self.data = SlabData(
            lo=olo, hi=ohi,  # stable sorts: equal bounds by index
            by_lo=np.ascontiguousarray(np.argsort(olo.T, axis=1, kind="stable"), dtype=np.intp),
            by_hi=np.ascontiguousarray(np.argsort(-ohi.T, axis=1, kind="stable"), dtype=np.intp),
            tol=tol,
            V=np.array(verts, dtype=np.float64).reshape(n_v, n), vo=_offsets(nv),
            E=E,
            offset=np.array(offset, dtype=np.float64).reshape(-1, 4),
            eo=_offsets([len(pi) for pi in pairs]),
            F=np.array(facets, dtype=np.float64).reshape(-1, 4),
            member=np.array(member, dtype=np.float64).reshape(-1, 4), fo=_offsets(nf),
            on_tol=1e-9 * size,
            built=np.zeros((m, 6), dtype=np.bool_), nfs=np.zeros((m, 6), dtype=np.intp),
            VS=np.zeros((6, n_v if three else 0, 3)), ES=np.zeros((6, n_e if three else 0, 12)),
            FS=np.zeros((6, len(facets) if three else 0, 7)))

    @property
    def m(self) -> int:
        """Number of obstacles."""
        return int(self.data.lo.shape[0])

    def vertices(self, i: int) -> FloatArray:
        """The vertices of obstacle ``i`` (padding removed)."""
        x = self.data
        return x.V[x.vo[i]:x.vo[i + 1]]

    def clearance(self, y: ArrayLike) -> float:
        """Distance of the point ``y`` to the nearest obstacle (0 inside one, ``inf`` without).

        The obstacles in the order of their bounding-box distance, each only while that lower
        bound is below the best so far: the distance to the edges (and, in 3-D, to the facets
        whose foot is in the obstacle) of an obstacle ``y`` is outside of (compiled).
        """
        y_a = plain(y)
        if y_a.shape != (self.n,):
            raise PlanningError(f"the point must have {self.n} coordinates, got shape {y_a.shape}")
        return float(_clearance(self.data, y_a))


@jit
def _clearance(x: SlabData, y: FloatArray) -> float:
    """:meth:`ConvexObstacles.clearance`, compiled."""
    m, n = x.lo.shape[0], y.shape[0]
    g = np.empty(m)
    order = np.empty(m, dtype=np.intp)  # by g ascending, equal bounds by index (stable)
    for i in range(m):
        s = box_gap2(x.lo, x.hi, i, y, y, -1)  # the bounding box's squared distance
        g[i] = s
        q = i
        while q > 0 and g[order[q - 1]] > s:
            order[q] = order[q - 1]
            q -= 1
        order[q] = i
    best = math.inf
    three = n == 3
    y0, y1, y2 = y[0], y[1], y[2] if three else 0.0
    F, M = x.F, x.member
    for q in range(m):
        i = order[q]
        if not g[i] < best:
            break
        f0, f1 = x.fo[i], x.fo[i + 1]
        worst = -math.inf
        for t in range(f0, f1):
            sv = (F[t, 0] * y0 + F[t, 1] * y1 + F[t, 2] * y2 if three
                  else F[t, 0] * y0 + F[t, 1] * y1) - F[t, 3]
            if t == f0 or sv > worst:
                worst = sv
        if worst <= 0.0:
            return 0.0
        for t in range(x.eo[i], x.eo[i + 1]):
            a0, a1 = x.E[t, 0], x.E[t, 1]
            if three:
                a2, e0, e1, e2 = x.E[t, 2], x.E[t, 3], x.E[t, 4], x.E[t, 5]
            else:
                a2, e0, e1, e2 = 0.0, x.E[t, 2], x.E[t, 3], 0.0
            ee = e0 * e0 + e1 * e1 + e2 * e2
            r0, r1, r2 = y0 - a0, y1 - a1, y2 - a2
            u = (r0 * e0 + r1 * e1 + r2 * e2) / ee if ee > 0.0 else 0.0
            u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
            dd = (r0 - u * e0) ** 2 + (r1 - u * e1) ** 2 + (r2 - u * e2) ** 2
            best = dd if dd < best else best
        if three:
            for t in range(f0, f1):
                sv = F[t, 0] * y0 + F[t, 1] * y1 + F[t, 2] * y2 - F[t, 3]
                if sv > 0.0 and sv * sv < best:
                    p0, p1, p2 = y0 - sv * F[t, 0], y1 - sv * F[t, 1], y2 - sv * F[t, 2]
                    inside = True
                    for r in range(f0, f1):
                        if not M[r, 0] * p0 + M[r, 1] * p1 + M[r, 2] * p2 <= M[r, 3]:
                            inside = False
                            break
                    if inside:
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

    Only values on the near side of ``cap`` are sought (:func:`slab_extreme`); no cap: ``None``.
    """
    lo_a, hi_a = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
    best = math.inf if cap is None else sg * cap
    return float(slab_extreme(obs.data, obs.d, obs.d2, obs.dq, i, lo_a, hi_a, int(k), float(sg),
                              best))


@jit
def slab_extreme(x: SlabData, d: float, d2: float, dq: float, i: int, lo: FloatArray,
                 hi: FloatArray, k: int, sg: float, best: float) -> float:
    """``sg min(sg x_k)`` over ``K`` of obstacle ``i``, of which only ``sg x_k < best`` is sought.

    The result is exact when ``sg`` times it is below ``best``, else it is ``sg best`` (the
    extreme is not nearer; ``best = inf``: no cap). The vertices first (``h`` at the point of
    ``R`` nearest each), then in 2-D the offset edges on the strip lines, in 3-D the edges whose
    capsule could still pass that extreme and the corner lines. ``inf * sg`` when ``K`` is
    empty.
    """
    if lo.shape[0] == 2:
        j = 1 - k
        lj, hj = lo[j], hi[j]
        for t in range(x.vo[i], x.vo[i + 1]):
            vj = x.V[t, j]
            g = lj - vj if vj < lj else vj - hj if vj > hj else 0.0
            if g <= d:
                v = sg * x.V[t, k] - (math.sqrt(d2 - g * g) if g > 0.0 else d)
                if v < best:
                    best = v
        for t in range(x.eo[i], x.eo[i + 1]):
            pj, qj = x.offset[t, j], x.offset[t, 2 + j]
            if pj == qj:
                continue
            pk, qk = x.offset[t, k], x.offset[t, 2 + k]
            for c in (lj, hj):
                if (pj - c) * (qj - c) <= 0.0:
                    v = sg * (pk + (c - pj) / (qj - pj) * (qk - pk))
                    if v < best:
                        best = v
        return sg * best
    s = 2 * k + (1 if sg < 0.0 else 0)
    if not x.built[i, s]:
        x.nfs[i, s] = build_orders(x.V, x.vo, x.E, x.eo, x.F, x.fo, x.on_tol[i], d, i, s, x.VS,
                                   x.ES, x.FS)
        x.built[i, s] = True
    v0, v1, e0, e1, f0 = x.vo[i], x.vo[i + 1], x.eo[i], x.eo[i + 1], x.fo[i]
    return sg * extreme_3d(x.VS[s, v0:v1], x.ES[s, e0:e1], x.FS[s, f0:f0 + x.nfs[i, s]],
                           x.member[f0:x.fo[i + 1]], d, d2, dq, lo, hi, k, sg, best)
