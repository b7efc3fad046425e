"""Axis-aligned safe boxes against general convex obstacles (rotated boxes, any polytopes).

The same face-by-face growth as for box obstacles (:mod:`.box`): a face ``(k, side)`` of the
safe box ``[lo, hi]`` sweeps the slab of the other axes, and moves up to the nearest point along
``k`` of ``K = (O ⊕ d-ball) ∩ slab`` over the obstacles ahead of it, given in closed form by
:func:`~.box_slab.k_extreme` (exact up to rounding). ``K`` is convex and misses the interior of the
safe box, so ``O`` limits the upper face iff ``K`` reaches beyond it (``max x_k > hi_k``), at
``max(min x_k, hi_k)`` (mirrored for the lower face). Where ``K`` touches the box (another face
stopped at ``O``) and reaches past the face, the slab narrowed by rounding decides: a contact
along a side (a flat offset facet) does not block the face, a corner contact does. The growth of a
box is one compiled call (:mod:`safe_deepc_gym._jit`) on the packed features of
:class:`~.box_slab.SlabData`: a handful of nearby obstacles per face, whose Python loops cost
more than their arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..._jit import jit, plain
from ..._typing import FloatArray, IntArray
from .._errors import PlanningError
from .box_kernels import box_gap2
from .box_slab import ConvexObstacles, SlabData, slab_extreme

__all__ = ["ConvexObstacles", "SlantedRows", "cube_in_workspace", "face_limit_general",
           "grow_box_general", "slanted_rows", "workspace_bound"]


def face_limit_general(obs: ConvexObstacles, lo: ArrayLike, hi: ArrayLike, k: int,
                       side: int, t_max: float) -> tuple[float, bool]:
    """Furthest position ``t`` (towards ``t_max``) of the face ``(k, side)`` keeping ``d``.

    ``[lo, hi]`` must keep ``d`` from every obstacle. Returns the position and whether an
    obstacle limits it (else it is ``t_max``): :func:`_face_limit` on a fresh cache.
    """
    m = obs.m
    lo_a, hi_a = plain(lo), plain(hi)
    ext = np.empty((m, 5))
    stamp = np.full(m, -1, dtype=np.intp)
    t, limited = _face_limit(obs.data, obs.d, obs.d2, obs.dq, lo_a, hi_a, int(k), int(side),
                             float(t_max), ext, stamp, 0, np.empty(lo_a.size),
                             np.empty(lo_a.size))
    return float(t), bool(limited)


@jit
def _face_limit(x: SlabData, d: float, d2: float, dq: float, lo: FloatArray, hi: FloatArray,
                k: int, side: int, t_max: float, ext: FloatArray, stamp: IntArray, epoch: int,
                lo_e: FloatArray, hi_e: FloatArray) -> tuple[float, bool]:
    """The limit of the face ``(k, side)`` (:func:`face_limit_general`), compiled.

    ``ext`` holds ``[min, exact, max, exact, G]`` per obstacle for the current slab where
    ``stamp`` is ``epoch`` (the caller moves on the epoch when a face of another axis moves):
    the extremes of ``x_k`` over ``K``, exact or bounds (first the bounding box's ``-+ d``, then
    a search capped at the limit so far), and ``G`` the bounding box's squared distance to the
    slab. The obstacles are visited nearest first along ``k`` (the first ``d`` or more ahead of
    the swept box ends the loop); those whose bounding box keeps ``d`` from the swept box, or
    whose bounds show that they cannot lower the limit so far, are skipped (the exact extremes
    would leave the limit unchanged: the limit is a minimum, the same for any order). For the
    upper face the minimum decides when it is beyond the face (``K`` is ahead), else the maximum
    tells whether ``K`` reaches past the face (mirrored for the lower face). ``lo_e``, ``hi_e``:
    scratch for the narrowed slab of a contact.
    """
    t0 = hi[k] if side > 0 else lo[k]
    if (t_max - t0) * side <= 0:
        return t0, False
    m = x.lo.shape[0]
    if m == 0:  # nothing ahead (a general workspace without obstacles)
        return t_max, False
    sg = float(side)
    up = side > 0
    # near: the extreme facing the face (the minimum for the upper face), far: the other;
    # each is exact or, where the search was capped, a bound on the far side of it
    near, far = (0, 2) if up else (2, 0)
    lk, hk = lo[k], hi[k]
    lim = t_max
    limited = False
    order = x.by_lo[k] if up else x.by_hi[k]
    # nearest first along k: the rest are d or more ahead of the swept box (which they skip)
    for q in range(m):
        i = order[q]
        olk, ohk = x.lo[i, k], x.hi[i, k]
        if up:
            if not olk - t_max < d:
                break
        elif not t_max - ohk < d:
            break
        if stamp[i] != epoch:
            # the bounding box's squared distance to the slab (d^2 or more: K is empty); the
            # bounding box bounds the extremes until they are searched
            stamp[i] = epoch
            g2 = box_gap2(x.lo, x.hi, i, lo, hi, k)
            if not g2 < d2:
                ext[i, 0], ext[i, 1], ext[i, 2], ext[i, 3] = math.inf, 1.0, -math.inf, 1.0
            else:
                ext[i, 0], ext[i, 1], ext[i, 2], ext[i, 3] = olk - d, 0.0, ohk + d, 0.0
            ext[i, 4] = g2
        # the bounding box's distance to the swept box
        a, b = (olk - t_max, lk - ohk) if up else (olk - hk, t_max - ohk)
        gj = a if a >= b else b
        if not (ext[i, 4] + gj * gj if gj > 0.0 else ext[i, 4]) < d2:
            continue
        e_far = ext[i, far]
        if not (e_far - t0) * sg > 0.0:
            continue  # K does not reach past the face
        e_near, exact = ext[i, near], ext[i, near + 1] != 0.0
        if not exact and (e_near - lim) * sg < 0.0:
            # bounded short of the limit so far: search up to that limit
            e_near = slab_extreme(x, d, d2, dq, i, lo, hi, k, sg, sg * lim)
            exact = (e_near - lim) * sg < 0.0
            ext[i, near], ext[i, near + 1] = e_near, 1.0 if exact else 0.0
        if not exact:
            continue  # not nearer than the limit so far
        if (e_near - t0) * sg > 0.0:
            t = e_near  # K is ahead of the face
        else:
            if ext[i, far + 1] == 0.0:
                e_far = ext[i, far] = slab_extreme(x, d, d2, dq, i, lo, hi, k, -sg, math.inf)
                ext[i, far + 1] = 1.0
            if not (e_far - t0) * sg > 0.0:
                continue
            # K reaches past the face and touches the box (where a face of another axis
            # stopped): decided on the slab narrowed by rounding, so that a contact along a
            # side (a flat offset facet) does not block the face, a corner contact does
            t = _touching_limit(x, d, d2, dq, i, lo, hi, k, sg, t0, lo_e, hi_e)
            if math.isnan(t):
                continue
        if (t - lim) * sg < 0.0:
            lim, limited = t, True
    return lim, limited


@jit
def _touching_limit(x: SlabData, d: float, d2: float, dq: float, i: int, lo: FloatArray,
                    hi: FloatArray, k: int, sg: float, t0: float, lo_e: FloatArray,
                    hi_e: FloatArray) -> float:
    """The limit from obstacle ``i``, whose ``K`` straddles the face, on the narrowed slab.

    The slab's sides move in by ``eps`` (:attr:`SlabData.tol`, rounding): a box at ``d`` from
    ``O`` along a side stays within ``d - eps sqrt(n - 1)`` of it whatever the face does. NaN
    when ``O`` no longer limits the face.
    """
    eps = x.tol[i]
    for j in range(lo.shape[0]):
        a, b = lo[j], hi[j]
        lo_e[j] = a + eps if j != k and b - a > 2.0 * eps else a
        hi_e[j] = b - eps if j != k and b - a > 2.0 * eps else b
    if not (slab_extreme(x, d, d2, dq, i, lo_e, hi_e, k, -sg, math.inf) - t0) * sg > 0.0:
        return math.nan
    near = slab_extreme(x, d, d2, dq, i, lo_e, hi_e, k, sg, math.inf)
    return near if (near - t0) * sg > 0.0 else t0


#: A workspace's facets ``A y <= b`` that are not axis-aligned: ``(A, b)``, ``(r, n)`` and ``(r,)``.
SlantedRows = tuple[FloatArray, FloatArray]


def slanted_rows(A: ArrayLike, b: ArrayLike) -> SlantedRows:
    """The facets ``a . y <= b`` of a workspace that are not axis-aligned (``A``, ``b``: its rows).

    A box inside the workspace's bounding box keeps every axis-aligned facet; the others bound
    its faces through :func:`workspace_bound`.
    """
    A_a = np.asarray(A, dtype=np.float64)
    b_a = np.asarray(b, dtype=np.float64).reshape(-1)
    keep = np.count_nonzero(A_a != 0.0, axis=1) > 1
    return plain(A_a[keep]), plain(b_a[keep])


@jit
def workspace_bound(WA: FloatArray, Wb: FloatArray, lo: FloatArray, hi: FloatArray, k: int,
                    side: int, bound: float) -> float:
    """How far the face ``(k, side)`` of ``[lo, hi]`` may move before a vertex leaves a row.

    The rows are :func:`slanted_rows`. The box's largest ``a . y`` takes ``hi_j`` where ``a_j >
    0`` and ``lo_j`` where ``a_j < 0``, so a row with ``side a_k > 0`` bounds the face at ``(b -
    sum_{j != k} ...) / a_k``; ``bound`` (the workspace's bounding box) when none is nearer.
    """
    for r in range(WA.shape[0]):
        ak = WA[r, k]
        if not ak * side > 0.0:
            continue
        rest = Wb[r]
        for j in range(WA.shape[1]):
            aj = WA[r, j]
            if j != k and aj != 0.0:
                rest -= aj * (hi[j] if aj > 0.0 else lo[j])
        t = rest / ak
        if (t - bound) * side < 0.0:
            bound = t
    return bound


def cube_in_workspace(rows: SlantedRows, y: list[float], h0: float) -> float:
    """``h0``, or less, so that the cube of half-side ``h0`` around ``y`` keeps every row.

    ``a . y + h ||a||_1 <= b`` (with 0.1 % to spare); a ``y`` outside a row is an error.
    """
    for a, b in zip(rows[0].tolist(), rows[1].tolist(), strict=True):
        room = b - sum(x * v for x, v in zip(a, y, strict=True))
        if not room > 0.0:
            raise PlanningError(f"center {y} is not inside the workspace (facet {a} . y <= {b} "
                                f"misses it by {-room:.3g}); move it inside")
        h0 = min(h0, 0.999 * room / sum(abs(x) for x in a))
    return h0


def grow_box_general(obs: ConvexObstacles, lo: ArrayLike, hi: ArrayLike, ws_lo: ArrayLike,
                     ws_hi: ArrayLike, deltas: ArrayLike, ws_rows: SlantedRows | None = None
                     ) -> tuple[FloatArray, FloatArray]:
    """Push the faces of ``[lo, hi]`` round robin (bounded by ``deltas[r]``, then unbounded).

    The same schedule as the closed-form growth of box obstacles, with
    :func:`face_limit_general` as the limit of each face. ``lo`` and ``hi`` are updated in place
    when they are float64 arrays (C-ordered, writable), else grown in copies; both are returned.
    ``ws_rows``: the workspace's slanted facets (:func:`slanted_rows`; none for a box workspace,
    whose bounds ``ws_lo``, ``ws_hi`` bound the faces alone). A face at its workspace bound stays
    there: the other faces only grow, which only lowers that bound.
    """
    lo_a, hi_a = plain(lo), plain(hi)
    n = lo_a.size
    WA, Wb = ws_rows if ws_rows is not None else (np.zeros((0, n)), np.zeros(0))
    _grow(obs.data, obs.d, obs.d2, obs.dq, lo_a, hi_a, plain(ws_lo), plain(ws_hi),
          plain(deltas).reshape(-1, n), plain(WA), plain(Wb))
    return lo_a, hi_a


@jit
def _grow(x: SlabData, d: float, d2: float, dq: float, lo: FloatArray, hi: FloatArray,
          ws_lo: FloatArray, ws_hi: FloatArray, deltas: FloatArray, WA: FloatArray,
          Wb: FloatArray) -> None:
    """The round robin of :func:`grow_box_general`, compiled (``lo``, ``hi`` grown in place)."""
    n = lo.shape[0]
    m = x.lo.shape[0]
    rounds = deltas.shape[0]
    slanted = WA.shape[0] > 0
    # a face stopped by an obstacle never moves again: the other faces only grow, so its swept
    # box only gets larger (and closer to that obstacle); nor does one at the workspace (its
    # limit is its position)
    blocked = np.zeros((n, 2), dtype=np.bool_)  # per axis: the upper, the lower face
    # per axis the extremes of the obstacles over its slab, valid where stamp is the epoch
    ext = np.empty((n, m, 5))
    stamp = np.full((n, m), -1, dtype=np.intp)
    epoch = np.zeros(n, dtype=np.intp)
    lo_e, hi_e = np.empty(n), np.empty(n)
    for rnd in range(rounds + 1):
        grew = False
        for k in range(n):
            dk = deltas[rnd, k] if rnd < rounds else math.inf
            for side in (1, -1):
                f = 0 if side > 0 else 1
                if blocked[k, f]:
                    continue
                if side > 0:
                    w = workspace_bound(WA, Wb, lo, hi, k, 1, ws_hi[k]) if slanted else ws_hi[k]
                    if not hi[k] < w:
                        blocked[k, 0] = True
                        continue
                    u = hi[k] + dk
                    t_max = u if u < w else w  # min(w, u)
                else:
                    w = workspace_bound(WA, Wb, lo, hi, k, -1, ws_lo[k]) if slanted else ws_lo[k]
                    if not lo[k] > w:
                        blocked[k, 1] = True
                        continue
                    u = lo[k] - dk
                    t_max = u if u > w else w  # max(w, u)
                new, limited = _face_limit(x, d, d2, dq, lo, hi, k, side, t_max, ext[k], stamp[k],
                                           epoch[k], lo_e, hi_e)
                if limited:
                    blocked[k, f] = True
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
                            epoch[j] += 1
        if not grew and rnd >= rounds:
            break
