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
  meets it); ``A = 0``: ``h`` is affine, an end is the minimum. The vertices are edge ends. In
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
capsule could pass the vertices' extremes, a facet only where it could pass those found so far.
:meth:`ConvexObstacles.clearance` is the exact distance of a point (the box's seed) to the
obstacles, pruned by their bounding boxes. Pure Python floats: a handful of obstacles per call.
"""

from __future__ import annotations

import math

from ..._typing import FloatArray
from ...geometry.distance import PolyArrays
from .._errors import PlanningError

__all__ = ["ConvexObstacles", "k_range"]

#: Tolerance (x the obstacle's size) of the test that a facet candidate's foot lies in ``O``.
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
        self.edges: list[list[tuple[list[float], list[float], list[float], list[float]]]] = []
        #: per obstacle (2-D): the offset edges ``(a + d n, b + d n)``, ``n`` the outward normal
        self.offset: list[list[tuple[list[float], list[float]]]] = []
        #: per obstacle: facets ``(n, b)`` (unit outward normals)
        self.facets: list[list[tuple[list[float], float]]] = []
        #: per obstacle: the tolerance of the membership test of a facet candidate's foot
        self.tol: list[float] = []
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
    The vertices first (``h`` at the point of ``R`` nearest each), then in 2-D the offset edges
    on the strip lines, in 3-D the edges whose capsule could still pass those extremes
    (``min(a_k, b_k) - d`` below the minimum, or the mirror) and the corner lines.
    """
    n = obs.n
    d, d2 = obs.d, obs.d2
    kmin, kmax = math.inf, -math.inf
    if n == 2:
        j = 1 - k
        lj, hj = lo[j], hi[j]
        for v in obs.verts[i]:
            vj = v[j]
            g = lj - vj if vj < lj else vj - hj if vj > hj else 0.0
            if g <= d:
                w = math.sqrt(d2 - g * g) if g > 0.0 else d
                vk = v[k]
                if vk - w < kmin:
                    kmin = vk - w
                if vk + w > kmax:
                    kmax = vk + w
        for p, q in obs.offset[i]:
            pj, qj = p[j], q[j]
            if pj == qj:
                continue
            for c in (lj, hj):
                if (pj - c) * (qj - c) <= 0.0:
                    x = p[k] + (c - pj) / (qj - pj) * (q[k] - p[k])
                    if x < kmin:
                        kmin = x
                    if x > kmax:
                        kmax = x
        return kmin, kmax
    J = [j for j in range(n) if j != k]
    for v in obs.verts[i]:
        g = 0.0
        for j in J:
            vj = v[j]
            gj = lo[j] - vj
            if vj - hi[j] > gj:
                gj = vj - hi[j]
            if gj > 0.0:
                g += gj * gj
        if g <= d2:
            w = math.sqrt(d2 - g)
            if v[k] - w < kmin:
                kmin = v[k] - w
            if v[k] + w > kmax:
                kmax = v[k] + w
    kmin, kmax = _capsules(obs, i, lo, hi, k, J, kmin, kmax)
    return _corner_lines(obs, i, lo, hi, k, J, kmin, kmax)


def _capsules(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int,
              J: list[int], kmin: float, kmax: float) -> tuple[float, float]:
    """Fold in the stationary points of ``h`` inside the edges (3-D; clipped per interval).

    An edge is skipped when its capsule misses the slab or cannot pass the extremes so far:
    its points of ``K`` lie within ``sqrt(d^2 - G)`` of the edge's range along ``k``, ``G`` the
    squared distance of its bounding box to ``R``.
    """
    d2 = obs.d2
    ja, jb = J
    la, ha, lb, hb = lo[ja], hi[ja], lo[jb], hi[jb]
    for a, e, emin, emax in obs.edges[i]:
        ga = la - emax[ja] if emax[ja] < la else emin[ja] - ha if emin[ja] > ha else 0.0
        gb = lb - emax[jb] if emax[jb] < lb else emin[jb] - hb if emin[jb] > hb else 0.0
        G = ga * ga + gb * gb
        if G > d2:
            continue
        wb = math.sqrt(d2 - G)
        want_lo = emin[k] - wb < kmin
        want_hi = emax[k] + wb > kmax
        if not (want_lo or want_hi):
            continue
        aa, ab, ea, eb = a[ja], a[jb], e[ja], e[jb]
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
        ak, u = a[k], e[k]
        for q in range(len(br) - 1):
            s1, s2 = br[q], br[q + 1]
            if not s2 > s1:
                continue
            sm = 0.5 * (s1 + s2)
            # the active gaps c0 + c1 s on this interval (0 + 0 s where inside)
            pa, pb = aa + sm * ea, ab + sm * eb
            ca0, ca1 = (la - aa, -ea) if pa < la else (aa - ha, ea) if pa > ha else (0.0, 0.0)
            cb0, cb1 = (lb - ab, -eb) if pb < lb else (ab - hb, eb) if pb > hb else (0.0, 0.0)
            qa = ca1 * ca1 + cb1 * cb1
            if qa > 0.0:
                s0 = -(ca0 * ca1 + cb0 * cb1) / qa
                rem = d2 - (ca0 + ca1 * s0) ** 2 - (cb0 + cb1 * s0) ** 2
                if rem < 0.0:
                    continue
                r = u * math.sqrt(rem / (qa * (qa + u * u)))
                lo_s, hi_s = s0 - r, s0 + r
                lo_s = s1 if lo_s < s1 else s2 if lo_s > s2 else lo_s
                hi_s = s1 if hi_s < s1 else s2 if hi_s > s2 else hi_s
            else:
                lo_s, hi_s = (s1, s2) if u > 0.0 else (s2, s1)
            if want_lo:
                g = d2 - (ca0 + ca1 * lo_s) ** 2 - (cb0 + cb1 * lo_s) ** 2
                if g >= 0.0 and ak + lo_s * u - math.sqrt(g) < kmin:
                    kmin = ak + lo_s * u - math.sqrt(g)
            if want_hi:
                g = d2 - (ca0 + ca1 * hi_s) ** 2 - (cb0 + cb1 * hi_s) ** 2
                if g >= 0.0 and ak + hi_s * u + math.sqrt(g) > kmax:
                    kmax = ak + hi_s * u + math.sqrt(g)
    return kmin, kmax


def _corner_lines(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int,
                  J: list[int], kmin: float, kmax: float) -> tuple[float, float]:
    """Fold in the crossings of the slab's corner lines with the offset facets (3-D)."""
    d = obs.d
    ja, jb = J
    facets = obs.facets[i]
    tol = obs.tol[i]
    olk, ohk = obs.lo[i][k], obs.hi[i][k]
    for nv, beta in facets:
        nk = nv[k]
        # the lowest point of a corner line in O_d is on a facet facing down (n_k < 0), the
        # highest on one facing up; x_k = y_k + d n_k with y in O
        if not (olk + d * nk < kmin if nk < 0.0 else ohk + d * nk > kmax if nk > 0.0 else False):
            continue
        na, nb = nv[ja], nv[jb]
        cas = (hi[ja],) if na < 0.0 else (lo[ja],) if na > 0.0 else (lo[ja], hi[ja])
        cbs = (hi[jb],) if nb < 0.0 else (lo[jb],) if nb > 0.0 else (lo[jb], hi[jb])
        for ca in cas:
            for cb in cbs:
                xk = (beta + d - na * ca - nb * cb) / nk
                y = [0.0, 0.0, 0.0]
                y[ja], y[jb], y[k] = ca - d * na, cb - d * nb, xk - d * nk
                if all(f[0] * y[0] + f[1] * y[1] + f[2] * y[2] <= fb + tol for f, fb in facets):
                    if nk < 0.0:
                        kmin = xk if xk < kmin else kmin
                    else:
                        kmax = xk if xk > kmax else kmax
    return kmin, kmax
