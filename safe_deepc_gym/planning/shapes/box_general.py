"""Axis-aligned safe boxes against general convex obstacles (rotated boxes, any polytopes).

The same face-by-face growth as for box obstacles (:mod:`.box`): a face ``(k, side)`` of the
safe box ``[lo, hi]`` sweeps the slab of the other axes, and moves up to the nearest point along
``k`` of ``K = (O ⊕ d-ball) ∩ slab`` over the obstacles ahead of it, given in closed form by
:func:`~.box_slab.k_extreme` (exact up to rounding). ``K`` is convex and misses the interior of the
safe box, so ``O`` limits the upper face iff ``K`` reaches beyond it (``max x_k > hi_k``), at
``max(min x_k, hi_k)`` (mirrored for the lower face). Where ``K`` touches the box (another face
stopped at ``O``) and reaches past the face, the slab narrowed by rounding decides: a contact
along a side (a flat offset facet) does not block the face, a corner contact does. Pure Python
floats: a handful of nearby obstacles per face, where numpy's per-call overhead dominates.
"""

from __future__ import annotations

import math
from typing import Any

from .._errors import PlanningError
from .box_slab import ConvexObstacles, k_extreme

__all__ = ["ConvexObstacles", "SlantedRow", "cube_in_workspace", "face_limit_general",
           "grow_box_general", "slanted_rows", "workspace_bound"]

#: Per dimension and axis ``k``, the other axes in increasing order.
_OTHERS = {2: ((1,), (0,)), 3: ((1, 2), (0, 2), (0, 1))}


def face_limit_general(obs: ConvexObstacles, lo: list[float], hi: list[float], k: int,
                       side: int, t_max: float, cache: dict[int, list[Any]]
                       ) -> tuple[float, bool]:
    """Furthest position ``t`` (towards ``t_max``) of the face ``(k, side)`` keeping ``d``.

    ``[lo, hi]`` must keep ``d`` from every obstacle. ``cache`` holds ``[min, exact, max, exact,
    G]`` per obstacle for the current slab (cleared by the caller when a face of another axis
    moves): the extremes of ``x_k`` over ``K``, exact or bounds (first the bounding box's ``-+
    d``, then a search capped at the limit so far), and ``G`` the bounding box's squared
    distance to the slab. The obstacles are visited nearest first along ``k`` (the first ``d`` or
    more ahead of the swept box ends the loop); those whose bounding box keeps ``d`` from the
    swept box, or whose bounds show that they cannot lower the limit so far, are skipped (the
    exact extremes would leave the limit unchanged: the limit is a minimum, the same for any
    order). For the upper face the minimum decides when it is beyond the face (``K`` is ahead),
    else the maximum tells whether ``K`` reaches past the face (mirrored for the lower face).
    Returns the position and whether an obstacle limits it (else it is ``t_max``).
    """
    t0 = hi[k] if side > 0 else lo[k]
    if (t_max - t0) * side <= 0:
        return t0, False
    if obs.m == 0:  # nothing ahead (a general workspace without obstacles)
        return t_max, False
    d, d2 = obs.d, obs.d2
    olo, ohi = obs.lo, obs.hi
    others = _OTHERS[obs.n][k]
    sg = float(side)
    up = side > 0
    # near: the extreme facing the face (the minimum for the upper face), far: the other;
    # each is exact or, where the search was capped, a bound on the far side of it
    near, far = (0, 2) if up else (2, 0)
    lk, hk = lo[k], hi[k]
    lim = t_max
    limited = False
    # nearest first along k: the rest are d or more ahead of the swept box (which they skip)
    for i in (obs.by_lo[k] if up else obs.by_hi[k]):
        olk, ohk = olo[i][k], ohi[i][k]
        if up:
            if not olk - t_max < d:
                break
        elif not t_max - ohk < d:
            break
        ext = cache.get(i)
        if ext is None:
            # the bounding box's squared distance to the slab (stops once it reaches d^2: then
            # K is empty); the bounding box bounds the extremes until they are searched
            ol, oh = olo[i], ohi[i]
            g2 = 0.0
            for j in others:
                a, b = ol[j] - hi[j], lo[j] - oh[j]
                gj = a if a >= b else b
                if gj > 0.0:
                    g2 += gj * gj
                    if not g2 < d2:
                        break
            ext = cache[i] = ([math.inf, True, -math.inf, True, g2] if not g2 < d2
                              else [olk - d, False, ohk + d, False, g2])
        # the bounding box's distance to the swept box
        a, b = (olk - t_max, lk - ohk) if up else (olk - hk, t_max - ohk)
        gj = a if a >= b else b
        if not (ext[4] + gj * gj if gj > 0.0 else ext[4]) < d2:
            continue
        e_far = ext[far]
        if not (e_far - t0) * sg > 0.0:
            continue  # K does not reach past the face
        e_near, exact = ext[near], ext[near + 1]
        if not exact and (e_near - lim) * sg < 0.0:
            # bounded short of the limit so far: search up to that limit
            e_near = k_extreme(obs, i, lo, hi, k, sg, lim)
            exact = (e_near - lim) * sg < 0.0
            ext[near], ext[near + 1] = e_near, exact
        if not exact:
            continue  # not nearer than the limit so far
        if (e_near - t0) * sg > 0.0:
            t = e_near  # K is ahead of the face
        else:
            if not ext[far + 1]:
                e_far = ext[far] = k_extreme(obs, i, lo, hi, k, -sg)
                ext[far + 1] = True
            if not (e_far - t0) * sg > 0.0:
                continue
            # K reaches past the face and touches the box (where a face of another axis
            # stopped): decided on the slab narrowed by rounding, so that a contact along a
            # side (a flat offset facet) does not block the face, a corner contact does
            t = _touching_limit(obs, i, lo, hi, k, sg, t0)
            if t is None:
                continue
        if (t - lim) * sg < 0.0:
            lim, limited = t, True
    return lim, limited


def _touching_limit(obs: ConvexObstacles, i: int, lo: list[float], hi: list[float], k: int,
                    sg: float, t0: float) -> float | None:
    """The limit from obstacle ``i``, whose ``K`` straddles the face, on the narrowed slab.

    The slab's sides move in by ``eps`` (:attr:`ConvexObstacles.tol`, rounding): a box at
    ``d`` from ``O`` along a side stays within ``d - eps sqrt(n - 1)`` of it whatever the face
    does. ``None`` when ``O`` no longer limits the face.
    """
    eps = obs.tol[i]
    lo_e = [x + eps if j != k and hi[j] - x > 2.0 * eps else x for j, x in enumerate(lo)]
    hi_e = [x - eps if j != k and x - lo[j] > 2.0 * eps else x for j, x in enumerate(hi)]
    if not (k_extreme(obs, i, lo_e, hi_e, k, -sg) - t0) * sg > 0.0:
        return None
    near = k_extreme(obs, i, lo_e, hi_e, k, sg)
    return near if (near - t0) * sg > 0.0 else t0


#: A workspace facet ``a . y <= b`` that is not axis-aligned, as ``(a, b)`` in Python floats.
SlantedRow = tuple[list[float], float]


def slanted_rows(A: Any, b: Any) -> list[SlantedRow]:
    """The facets ``a . y <= b`` of a workspace that are not axis-aligned (``A``, ``b``: its rows).

    A box inside the workspace's bounding box keeps every axis-aligned facet; the others bound
    its faces through :func:`workspace_bound`.
    """
    return [(list(map(float, a)), float(bi)) for a, bi in zip(A, b, strict=True)
            if sum(1 for x in a if x != 0.0) > 1]


def workspace_bound(rows: list[SlantedRow], lo: list[float], hi: list[float], k: int,
                    side: int, bound: float) -> float:
    """How far the face ``(k, side)`` of ``[lo, hi]`` may move before a vertex leaves a row.

    The box's largest ``a . y`` takes ``hi_j`` where ``a_j > 0`` and ``lo_j`` where ``a_j < 0``,
    so a row with ``side a_k > 0`` bounds the face at ``(b - sum_{j != k} ...) / a_k``; ``bound``
    (the workspace's bounding box) when none is nearer.
    """
    for a, b in rows:
        ak = a[k]
        if not ak * side > 0.0:
            continue
        rest = b
        for j, aj in enumerate(a):
            if j != k and aj != 0.0:
                rest -= aj * (hi[j] if aj > 0.0 else lo[j])
        t = rest / ak
        if (t - bound) * side < 0.0:
            bound = t
    return bound


def cube_in_workspace(rows: list[SlantedRow], y: list[float], h0: float) -> float:
    """``h0``, or less, so that the cube of half-side ``h0`` around ``y`` keeps every row.

    ``a . y + h ||a||_1 <= b`` (with 0.1 % to spare); a ``y`` outside a row is an error.
    """
    for a, b in rows:
        room = b - sum(x * v for x, v in zip(a, y, strict=True))
        if not room > 0.0:
            raise PlanningError(f"center {y} is not inside the workspace (facet {a} . y <= {b} "
                                f"misses it by {-room:.3g}); move it inside")
        h0 = min(h0, 0.999 * room / sum(abs(x) for x in a))
    return h0


def grow_box_general(obs: ConvexObstacles, lo: list[float], hi: list[float],
                     ws_lo: list[float], ws_hi: list[float], deltas: list[list[float]],
                     ws_rows: list[SlantedRow] | None = None
                     ) -> tuple[list[float], list[float]]:
    """Push the faces of ``[lo, hi]`` round robin (bounded by ``deltas[r]``, then unbounded).

    The same schedule as the closed-form growth of box obstacles, with
    :func:`face_limit_general` as the limit of each face. ``lo`` and ``hi`` are updated in place.
    ``ws_rows``: the workspace's slanted facets (:func:`slanted_rows`; none for a box workspace,
    whose bounds ``ws_lo``, ``ws_hi`` bound the faces alone). A face at its workspace bound stays
    there: the other faces only grow, which only lowers that bound.
    """
    n = len(lo)
    rounds = len(deltas)
    # a face stopped by an obstacle never moves again: the other faces only grow, so its swept
    # box only gets larger (and closer to that obstacle); nor does one at the workspace (its
    # limit is its position)
    blocked = [[False, False] for _ in range(n)]  # per axis: the upper, the lower face
    caches: list[dict[int, list[Any]]] = [{} for _ in range(n)]
    others = _OTHERS[obs.n]
    inf = [math.inf] * n
    for rnd in range(rounds + 1):
        delta = deltas[rnd] if rnd < rounds else inf
        grew = False
        for k in range(n):
            for side in (1, -1):
                bk = blocked[k]
                if bk[side < 0]:
                    continue
                if side > 0:
                    w = workspace_bound(ws_rows, lo, hi, k, 1, ws_hi[k]) if ws_rows else ws_hi[k]
                    if not hi[k] < w:
                        bk[0] = True
                        continue
                    t_max = min(w, hi[k] + delta[k])
                else:
                    w = workspace_bound(ws_rows, lo, hi, k, -1, ws_lo[k]) if ws_rows else ws_lo[k]
                    if not lo[k] > w:
                        bk[1] = True
                        continue
                    t_max = max(w, lo[k] - delta[k])
                new, limited = face_limit_general(obs, lo, hi, k, side, t_max, caches[k])
                if limited:
                    bk[side < 0] = True
                moved = False
                if side > 0 and new > hi[k] + 1e-12:
                    hi[k] = new
                    grew = moved = True
                elif side < 0 and new < lo[k] - 1e-12:
                    lo[k] = new
                    grew = moved = True
                if moved:  # the slabs of the other axes changed
                    for j in others[k]:
                        caches[j].clear()
        if not grew and rnd >= rounds:
            break
    return lo, hi
