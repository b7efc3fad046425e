"""Axis-aligned safe boxes against general convex obstacles (rotated boxes, any polytopes).

The same face-by-face growth as for box obstacles (:mod:`.box`): a face ``(k, side)`` of the
safe box ``[lo, hi]`` sweeps the slab of the other axes, and moves up to the nearest point along
``k`` of ``K = (O ⊕ d-ball) ∩ slab`` over the obstacles ahead of it, given in closed form by
:func:`~.box_slab.k_range` (exact up to rounding). ``K`` is convex and misses the interior of the
safe box, so ``O`` limits the upper face iff ``K`` reaches beyond it (``max x_k > hi_k``), at
``max(min x_k, hi_k)`` (mirrored for the lower face); an obstacle only touching the box on a side
(where another face stopped) does not block the face. Pure Python floats: a handful of nearby
obstacles per face, where numpy's per-call overhead dominates.
"""

from __future__ import annotations

import math

from .box_slab import ConvexObstacles, k_range

__all__ = ["ConvexObstacles", "face_limit_general", "grow_box_general"]


def face_limit_general(obs: ConvexObstacles, lo: list[float], hi: list[float], k: int,
                       side: int, t_max: float, cache: dict[int, tuple[float, float]]
                       ) -> tuple[float, bool]:
    """Furthest position ``t`` (towards ``t_max``) of the face ``(k, side)`` keeping ``d``.

    ``[lo, hi]`` must keep ``d`` from every obstacle. ``cache`` holds the :func:`k_range` of
    obstacles for the current slab (the caller clears it when a face of another axis moves); of
    the others, those whose bounding box keeps ``d`` from the whole swept box, or cannot lower
    the limit so far, are culled (the exact range would leave the limit unchanged). Returns the
    position and whether an obstacle limits it (else it is ``t_max``).
    """
    t0 = hi[k] if side > 0 else lo[k]
    if (t_max - t0) * side <= 0 or obs.m == 0:
        return t0, False
    n = obs.n
    d, d2 = obs.d, obs.d2
    lim = t_max
    limited = False
    for i in range(obs.m):
        rng = cache.get(i)
        if rng is None:
            ol, oh = obs.lo[i], obs.hi[i]
            # the bounding box's distance to the swept box (stops once a gap alone reaches d)
            g2 = 0.0
            for j in range(n):
                if j != k:
                    a, b = ol[j] - hi[j], lo[j] - oh[j]
                elif side > 0:
                    a, b = ol[j] - t_max, lo[j] - oh[j]
                else:
                    a, b = ol[j] - hi[j], t_max - oh[j]
                gj = a if a >= b else b
                if gj > 0.0:
                    g2 += gj * gj
                    if not g2 < d2:
                        break
            if not g2 < d2:
                continue
            # K lies within d of the bounding box along k: skip what cannot lower the limit
            if (ol[k] - d >= lim) if side > 0 else (oh[k] + d <= lim):
                continue
            rng = cache[i] = k_range(obs, i, lo, hi, k)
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
                     ws_lo: list[float], ws_hi: list[float], deltas: list[list[float]]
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
                new, limited = face_limit_general(obs, lo, hi, k, side, t_max, caches[k])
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
