"""Axis-aligned safe boxes against general convex obstacles (rotated boxes, any polytopes).

A box ``B = [lo, hi]`` keeps ``d`` from a convex obstacle ``O`` iff ``B ∩ (O ⊕ d-ball) = {}``,
i.e. iff the polytope distance ``dist(B, O) >= d``. Moving one face, ``hi_k = t`` (or
``lo_k = t``), ``dist(t)`` is convex and non-increasing in how far the face has moved (partial
minimisation over the jointly convex set ``{(x, t) : x in B(t)}``). For a unit ``u`` the
separation

    ``sep_u(t) = min_{x in O} u.x - max_{z in B(t)} u.z``

is affine in ``t`` with slope ``-max(u_k, 0)`` (``min(u_k, 0)`` for a lower face) and a lower
bound of ``dist(t)`` for every ``t``; with ``u`` the direction between the closest points of
``B(t)`` and ``O`` it is the tangent of ``dist`` (Danskin). Newton from the left on all obstacles
at once (:func:`~safe_deepc_gym.geometry.distance.poly_dist` for the closest pairs) therefore
never overshoots the crossing ``dist(t) = d``, and every iterate is certified by a separating
hyperplane; the face limit is the smallest crossing over the obstacles.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..._typing import FloatArray
from ...geometry.distance import PolyArrays, poly_dist
from ...geometry.sets import box_rows

__all__ = ["face_limit_general", "grow_box_general", "sat_axes"]

#: Newton iterations per face (the convex crossing converges in a handful).
_MAX_NEWTON = 30


def _box_arrays(lo: FloatArray, hi: FloatArray, k: int, side: int, t: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
    """Bounds ``(m, n)`` of the boxes ``[lo, hi]`` with the face ``(k, side)`` moved to ``t_j``."""
    m = t.size
    Lo = np.repeat(lo[None], m, axis=0)
    Hi = np.repeat(hi[None], m, axis=0)
    if side > 0:
        Hi[:, k] = t
    else:
        Lo[:, k] = t
    return Lo, Hi


def _box_dist(ob: PolyArrays, Lo: FloatArray, Hi: FloatArray
              ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``dist([Lo_j, Hi_j], O_j)`` and the closest points (exact for disjoint sets)."""
    m, n = Lo.shape
    bits = _BITS[n]
    V = np.where(bits[None], Hi[:, None, :], Lo[:, None, :])  # (m, 2^n, n)
    e0, e1 = _EDGES[n]
    A = np.broadcast_to(box_rows(n), (m, 2 * n, n))
    return poly_dist(V, V[:, e0], V[:, e1], A, np.concatenate([Hi, -Lo], axis=1), ob)


def _sep(ob: PolyArrays, Lo: FloatArray, Hi: FloatArray, U: FloatArray) -> FloatArray:
    """``sep_{U_j}([Lo_j, Hi_j], O_j)``: a certified lower bound of their distance, ``(m,)``."""
    s_o = np.min(np.einsum("mvn,mn->mv", ob.V, U), axis=1)
    return s_o - np.sum(np.where(U > 0, U * Hi, U * Lo), axis=1)


def _edges(n: int) -> tuple[list[int], list[int]]:
    """Vertex index pairs of the edges of a box (vertices in :data:`_BITS` order)."""
    e0, e1 = [], []
    for i in range(2**n):
        for k in range(n):
            if not (i >> (n - 1 - k)) & 1:
                e0.append(i)
                e1.append(i | (1 << (n - 1 - k)))
    return e0, e1


def sat_axes(ob: PolyArrays) -> tuple[FloatArray, FloatArray]:
    """Candidate separating directions per obstacle and their obstacle support values.

    ``D (m, nd, n)``: the obstacle's inward facet normals and ``+-e_i`` (the box's normals);
    ``s_o (m, nd)``: ``min_{x in O_j} D_jq . x``. Computed once per scene.
    """
    m, _, n = ob.A.shape
    eye = np.vstack([np.eye(n), -np.eye(n)])
    D = np.concatenate([-ob.A, np.broadcast_to(eye, (m, 2 * n, n))], axis=1)
    return D, np.min(np.einsum("mqn,mvn->mqv", D, ob.V), axis=2)


_BITS = {n: np.array(list(itertools.product((0, 1), repeat=n)), dtype=bool) for n in (1, 2, 3)}
_EDGES = {n: _edges(n) for n in (1, 2, 3)}


def face_limit_general(ob: PolyArrays, sat: tuple[FloatArray, FloatArray], lo: FloatArray,
                       hi: FloatArray, k: int, side: int, t_max: float, d: float, tol: float
                       ) -> tuple[float, bool]:
    """Furthest position ``t`` (towards ``t_max``) of the face ``(k, side)`` keeping ``d``.

    ``[lo, hi]`` must keep ``d`` from every obstacle. Obstacles whose bounding box keeps ``d``
    from the whole swept box are culled, then those a separating axis of :func:`sat_axes`
    certifies; the rest run Newton, started at the best certified axis root. Returns the
    position and whether an obstacle limits it (else it is ``t_max``).
    """
    t0 = float(hi[k] if side > 0 else lo[k])
    if (t_max - t0) * side <= 0 or ob.m == 0:
        return t0, False
    Ls, Hs = _box_arrays(lo, hi, k, side, np.array([t_max]))
    gap = np.maximum(np.maximum(ob.lo - Hs, Ls - ob.hi), 0.0)
    near = np.flatnonzero(np.sum(gap * gap, axis=1) < d * d)
    if near.size == 0:
        return t_max, False
    D, s_o = sat[0][near], sat[1][near]
    h_sw = np.sum(np.where(D > 0, D * Hs[:, None, :], D * Ls[:, None, :]), axis=2)
    cert = np.max(s_o - h_sw, axis=1) >= d
    near = near[~cert]
    if near.size == 0:
        return t_max, False
    D, s_o = D[~cert], s_o[~cert]
    obn = ob.take(near)
    Lo, Hi = _box_arrays(lo, hi, k, side, np.full(near.size, t_max))
    dist, p, q = _box_dist(obn, Lo, Hi)
    U = (q - p) / np.maximum(dist, 1e-300)[:, None]
    free = _sep(obn, Lo, Hi, U) >= d  # certified: the swept box keeps d from these
    if np.all(free):
        return t_max, False
    keep = np.flatnonzero(~free)
    obn, D, s_o = obn.take(keep), D[keep], s_o[keep]
    # start: the furthest position an axis certifies (affine sep_u, slope max(u_k side, 0))
    L0, H0 = _box_arrays(lo, hi, k, side, np.full(obn.m, t0))
    sep0 = s_o - np.sum(np.where(D > 0, D * H0[:, None, :], D * L0[:, None, :]), axis=2)
    sl0 = np.maximum(D[:, :, k] * side, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        adv = np.where(sep0 >= d, np.where(sl0 > 0, (sep0 - d) / sl0, np.inf), 0.0)
    t = t0 + side * np.minimum(np.max(adv, axis=1), abs(t_max - t0))
    for _ in range(_MAX_NEWTON):
        Lo, Hi = _box_arrays(lo, hi, k, side, t)
        dist, p, q = _box_dist(obn, Lo, Hi)
        U = (q - p) / np.maximum(dist, 1e-300)[:, None]
        sep = _sep(obn, Lo, Hi, U)
        slope = np.maximum(U[:, k] * side, 0.0)  # -d sep / d(face motion)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope > 0, (sep - d) / slope, np.inf)
        new = t + side * np.maximum(step, 0.0)
        new = np.minimum(new, t_max) if side > 0 else np.maximum(new, t_max)
        done = (dist - d <= tol) | (np.abs(new - t) <= tol) | (new == t_max)
        t = new
        if np.all(done):
            break
    lim = float(np.min(t) if side > 0 else np.max(t))
    return lim, lim != t_max


def grow_box_general(ob: PolyArrays, sat: tuple[FloatArray, FloatArray], lo: FloatArray,
                     hi: FloatArray, ws_lo: FloatArray, ws_hi: FloatArray,
                     deltas: list[FloatArray], d: float, tol: float
                     ) -> tuple[FloatArray, FloatArray]:
    """Push the faces of ``[lo, hi]`` round robin (bounded by ``deltas[r]``, then unbounded).

    The same schedule as the closed-form growth of box obstacles, with
    :func:`face_limit_general` as the limit of each face.
    """
    n = lo.size
    lo, hi = lo.copy(), hi.copy()
    rounds = len(deltas)
    # a face stopped by an obstacle never moves again: the other faces only grow, so its swept
    # box only gets larger (and closer to that obstacle)
    blocked: set[tuple[int, int]] = set()
    for rnd in range(rounds + 1):
        delta = deltas[rnd] if rnd < rounds else np.full(n, np.inf)
        grew = False
        for k in range(n):
            for side in (1, -1):
                if (k, side) in blocked:
                    continue
                if side > 0:
                    t_max = min(float(ws_hi[k]), float(hi[k] + delta[k]))
                else:
                    t_max = max(float(ws_lo[k]), float(lo[k] - delta[k]))
                new, limited = face_limit_general(ob, sat, lo, hi, k, side, t_max, d, tol)
                if limited:
                    blocked.add((k, side))
                if side > 0 and new > hi[k] + 1e-12:
                    hi[k] = new
                    grew = True
                elif side < 0 and new < lo[k] - 1e-12:
                    lo[k] = new
                    grew = True
        if not grew and rnd >= rounds:
            break
    return lo, hi
