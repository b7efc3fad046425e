"""Axis-aligned safe boxes against general convex obstacles (rotated boxes, any polytopes).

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

Every candidate is a point of ``K`` (rounding aside), so the extremes are exact. ``K`` is convex and
misses the interior of the safe box, so the upper face is limited by ``O`` iff ``K`` reaches
beyond it (``max x_k > hi_k``), at ``max(min x_k, hi_k)`` (mirrored for the lower face). A box
only touching ``O_d`` on a side (the face that stopped there) does not block the other faces.
Pure Python floats: a handful of nearby obstacles per face, where numpy's overhead dominates.
"""

from __future__ import annotations

import math

from ..._typing import FloatArray
from ...geometry.distance import PolyArrays

__all__ = ["ConvexObstacles", "face_limit_general", "grow_box_general", "k_range"]

#: Tolerance (x the obstacle's size) of the test that a facet candidate's foot lies in ``O``.
_IN_TOL = 1e-12


def _unpadded(x: FloatArray) -> list[list[float]]:
    """The rows of a :func:`~safe_deepc_gym.geometry.distance.pad_stack` block, padding removed."""
    rows = x.tolist()
    while len(rows) > 1 and rows[-1] == rows[0]:
        rows.pop()
    return rows


class ConvexObstacles:
    """Per-scene lists of the obstacles' features (Python floats, padding removed).

    Parameters
    ----------
    ob : PolyArrays
        The obstacles' padded arrays (:attr:`~safe_deepc_gym.planning.SceneGeometry.obs`).
    """

    def __init__(self, ob: PolyArrays) -> None:
        self.n = int(ob.V.shape[2])
        self.lo: list[list[float]] = ob.lo.tolist()
        self.hi: list[list[float]] = ob.hi.tolist()
        #: per obstacle: edges ``(a, b - a)``
        self.edges: list[list[tuple[list[float], list[float]]]] = []
        #: per obstacle: facets ``(n, b)`` (unit outward normals)
        self.facets: list[list[tuple[list[float], float]]] = []
        #: per obstacle: the tolerance of the membership test of a facet candidate's foot
        self.tol: list[float] = []
        for i in range(ob.m):
            pairs = sorted({(tuple(a), tuple(b)) for a, b in zip(
                ob.E0[i].tolist(), ob.E1[i].tolist(), strict=True)})
            self.edges.append([(list(a), [q - p for p, q in zip(a, b, strict=True)])
                               for a, b in pairs])
            A = _unpadded(ob.A[i])
            b = ob.b[i].tolist()[:len(A)]
            self.facets.append(list(zip(A, b, strict=True)))
            size = max(1.0, max(abs(v) for v in self.lo[i] + self.hi[i]))
            self.tol.append(_IN_TOL * size)

    @property
    def m(self) -> int:
        """Number of obstacles."""
        return len(self.edges)


def k_range(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int, d: float
            ) -> tuple[float, float]:
    """``(min, max)`` of ``x_k`` over ``K = (O_i ⊕ d-ball) ∩ slab`` (``(inf, -inf)`` if empty).

    The slab is ``lo_j <= x_j <= hi_j`` for ``j != k`` (``lo[k]``, ``hi[k]`` are not read).
    """
    n = obs.n
    J = [j for j in range(n) if j != k]
    d2 = d * d
    kmin, kmax = math.inf, -math.inf
    for a, e in obs.edges[i]:
        br = [0.0, 1.0]
        miss = False
        for j in J:
            aj, ej, lj, hj = a[j], e[j], lo[j], hi[j]
            bj = aj + ej
            if (aj if aj < bj else bj) > hj + d or (aj if aj > bj else bj) < lj - d:
                miss = True
                break
            if ej != 0.0:
                s = (lj - aj) / ej
                if 0.0 < s < 1.0:
                    br.append(s)
                s = (hj - aj) / ej
                if 0.0 < s < 1.0:
                    br.append(s)
        if miss:
            continue
        br.sort()
        ak, u = a[k], e[k]
        for q in range(len(br) - 1):
            s1, s2 = br[q], br[q + 1]
            if not s2 > s1:
                continue
            sm = 0.5 * (s1 + s2)
            cs: list[tuple[float, float]] = []  # active gaps c0 + c1 s
            qa = 0.0
            for j in J:
                pj = a[j] + sm * e[j]
                if pj < lo[j]:
                    cs.append((lo[j] - a[j], -e[j]))
                elif pj > hi[j]:
                    cs.append((a[j] - hi[j], e[j]))
                else:
                    continue
                qa += cs[-1][1] * cs[-1][1]
            if qa > 0.0:
                s0 = -sum(c0 * c1 for c0, c1 in cs) / qa
                g0 = sum((c0 + c1 * s0) ** 2 for c0, c1 in cs)
                rem = d2 - g0
                if rem < 0.0:
                    continue
                r = u * math.sqrt(rem / (qa * (qa + u * u)))
                lo_s, hi_s = s0 - r, s0 + r
                lo_s = s1 if lo_s < s1 else s2 if lo_s > s2 else lo_s
                hi_s = s1 if hi_s < s1 else s2 if hi_s > s2 else hi_s
            else:
                lo_s, hi_s = (s1, s2) if u > 0.0 else (s2, s1)
            for s, up in ((lo_s, False), (hi_s, True)):
                g = 0.0
                for j in J:
                    pj = a[j] + s * e[j]
                    gj = lo[j] - pj
                    if pj - hi[j] > gj:
                        gj = pj - hi[j]
                    if gj > 0.0:
                        g += gj * gj
                if g > d2:
                    continue
                w = math.sqrt(d2 - g)
                if up:
                    v = ak + s * u + w
                    if v > kmax:
                        kmax = v
                else:
                    v = ak + s * u - w
                    if v < kmin:
                        kmin = v
    if n == 3:
        kmin, kmax = _corner_lines(obs, i, lo, hi, k, J, d, kmin, kmax)
    return kmin, kmax


def _corner_lines(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int,
                  J: list[int], d: float, kmin: float, kmax: float) -> tuple[float, float]:
    """Fold in the crossings of the slab's corner lines with the offset facets (3-D)."""
    ja, jb = J
    facets = obs.facets[i]
    tol = obs.tol[i]
    for nv, beta in facets:
        nk = nv[k]
        if nk == 0.0:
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
                    if xk < kmin:
                        kmin = xk
                    if xk > kmax:
                        kmax = xk
    return kmin, kmax


def face_limit_general(obs: ConvexObstacles, lo: list[float], hi: list[float], k: int,
                       side: int, t_max: float, d: float,
                       cache: dict[int, tuple[float, float]]) -> tuple[float, bool]:
    """Furthest position ``t`` (towards ``t_max``) of the face ``(k, side)`` keeping ``d``.

    ``[lo, hi]`` must keep ``d`` from every obstacle. Obstacles whose bounding box keeps ``d``
    from the whole swept box are culled; ``cache`` holds the :func:`k_range` of the others for
    the current slab (the caller clears it when a face of another axis moves). Returns the
    position and whether an obstacle limits it (else it is ``t_max``).
    """
    t0 = hi[k] if side > 0 else lo[k]
    if (t_max - t0) * side <= 0 or obs.m == 0:
        return t0, False
    n = obs.n
    d2 = d * d
    lim = t_max
    limited = False
    for i in range(obs.m):
        ol, oh = obs.lo[i], obs.hi[i]
        g2 = 0.0
        for j in range(n):
            if j == k:
                a, b = (ol[j] - t_max, lo[j] - oh[j]) if side > 0 else (ol[j] - hi[j],
                                                                         t_max - oh[j])
            else:
                a, b = ol[j] - hi[j], lo[j] - oh[j]
            gj = a if a >= b else b
            if gj > 0.0:
                g2 += gj * gj
        if not g2 < d2:
            continue
        # K is at least d - |gap_k| from the obstacle's bounding box along k: skip the obstacles
        # that cannot lower the current limit
        if (ol[k] - d >= lim) if side > 0 else (oh[k] + d <= lim):
            continue
        rng = cache.get(i)
        if rng is None:
            rng = cache[i] = k_range(obs, i, lo, hi, k, d)
        kmin, kmax = rng
        if side > 0:
            if kmax > t0:
                t = kmin if kmin > t0 else t0
                if t < lim:
                    lim, limited = t, True
        elif kmin < t0:
            t = kmax if kmax < t0 else t0
            if t > lim:
                lim, limited = t, True
    return lim, limited


def grow_box_general(obs: ConvexObstacles, lo: list[float], hi: list[float],
                     ws_lo: list[float], ws_hi: list[float], deltas: list[list[float]], d: float
                     ) -> tuple[list[float], list[float]]:
    """Push the faces of ``[lo, hi]`` round robin (bounded by ``deltas[r]``, then unbounded).

    The same schedule as the closed-form growth of box obstacles, with
    :func:`face_limit_general` as the limit of each face. ``lo`` and ``hi`` are updated in place.
    """
    n = len(lo)
    rounds = len(deltas)
    # a face stopped by an obstacle never moves again: the other faces only grow, so its swept
    # box only gets larger (and closer to that obstacle)
    blocked: set[tuple[int, int]] = set()
    caches: list[dict[int, tuple[float, float]]] = [{} for _ in range(n)]
    for rnd in range(rounds + 1):
        delta = deltas[rnd] if rnd < rounds else [math.inf] * n
        grew = False
        for k in range(n):
            for side in (1, -1):
                if (k, side) in blocked:
                    continue
                if side > 0:
                    t_max = min(ws_hi[k], hi[k] + delta[k])
                else:
                    t_max = max(ws_lo[k], lo[k] - delta[k])
                new, limited = face_limit_general(obs, lo, hi, k, side, t_max, d, caches[k])
                if limited:
                    blocked.add((k, side))
                moved = False
                if side > 0 and new > hi[k] + 1e-12:
                    hi[k] = new
                    grew = moved = True
                elif side < 0 and new < lo[k] - 1e-12:
                    lo[k] = new
                    grew = moved = True
                if moved:  # the slabs of the other axes changed
                    for j in range(n):
                        if j != k:
                            caches[j].clear()
        if not grew and rnd >= rounds:
            break
    return lo, hi
