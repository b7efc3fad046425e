"""Exact Euclidean distances between small polytopes, segments, points and boxes, batched.

The planner sizes every safe set by ``dist(Ybar(y_s, alpha), O_i) >= d_min`` (problem (6)) and
checks every sample and path segment against the obstacles; all of these are distances between
small 2-D/3-D polytopes. Everything here works on padded feature arrays (:class:`PolyArrays`) so
that one numpy expression handles all obstacles at once:

* ``seg_seg``: closest points of segment pairs (Ericson's clamped closed form);
* ``poly_dist``: exact Euclidean distance of *disjoint* convex polytopes from their features
  (2-D: edge-edge; 3-D: edge-edge plus vertex-facet projections), with the closest pair;
* ``segment_dist``: exact distance of segments to polytopes (0 when a segment enters one);
* ``point_dist``: exact distance of points to polytopes.

Feature distances are exact for disjoint sets because two disjoint convex polytopes always have a
closest pair in which one point is a vertex or both points lie on edges (slide a pair of closest
points along a common direction of their faces until one reaches a lower-dimensional face).
Distances are in the units of the coordinates (m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._jit import plain
from .._typing import FloatArray, IntArray
from .errors import GeometryError
from .polytope import Polytope
from .segment_box import pair_distances, table_distances

__all__ = ["PolyArrays", "box_dist", "pad_stack", "point_dist", "poly_arrays", "poly_dist",
           "polytope_edges", "seg_seg", "segment_box_dist", "segment_box_dist_pairs",
           "segment_dist"]


def polytope_edges(P: Polytope, V: FloatArray) -> NDArray[np.int64]:
    """Vertex index pairs of the edges of ``P`` (``V``: its vertices, ccw in 2-D)."""
    k = V.shape[0]
    if P.dim == 2:
        i = np.arange(k)
        return np.stack([i, (i + 1) % k], axis=1)
    scale = max(1.0, float(np.max(np.abs(V))))
    act = np.abs(V @ P.A.T - P.b) < 1e-8 * scale
    shared = act.astype(np.int64) @ act.T.astype(np.int64)
    iu, ju = np.triu_indices(k, 1)
    keep = shared[iu, ju] >= P.dim - 1
    # Of several collinear vertices keep only segments that hold no third vertex strictly inside.
    return np.stack([iu[keep], ju[keep]], axis=1)


@dataclass(frozen=True)
class PolyArrays:
    """Padded feature arrays of ``m`` polytopes: vertices, facets and edge end points.

    Attributes
    ----------
    V : (m, kv, n) vertices (padding repeats vertex 0).
    A, b : (m, kf, n), (m, kf) unit facet normals and offsets (padding repeats facet 0).
    E0, E1 : (m, ke, n) edge end points (padding repeats edge 0).
    lo, hi : (m, n) bounding boxes.
    """

    V: FloatArray
    A: FloatArray
    b: FloatArray
    E0: FloatArray
    E1: FloatArray
    lo: FloatArray
    hi: FloatArray

    @property
    def m(self) -> int:
        """Number of polytopes."""
        return int(self.V.shape[0])

    def take(self, idx: IntArray | slice) -> PolyArrays:
        """The arrays of the polytopes ``idx`` (an index array or a slice, repeats allowed)."""
        return PolyArrays(self.V[idx], self.A[idx], self.b[idx], self.E0[idx], self.E1[idx],
                          self.lo[idx], self.hi[idx])


def pad_stack(arrays: Sequence[FloatArray]) -> FloatArray:
    """Stack arrays of different lengths along a new axis 0, padding each by its first row."""
    k = max(x.shape[0] for x in arrays)
    out = []
    for x in arrays:
        if x.shape[0] < k:
            x = np.concatenate([x, np.repeat(x[:1], k - x.shape[0], axis=0)], axis=0)
        out.append(x)
    return np.stack(out)


def poly_arrays(polys: Sequence[Polytope], dim: int,
                error: type[Exception] = GeometryError) -> PolyArrays:
    """Build :class:`PolyArrays` (vertex enumeration once per polytope).

    Parameters
    ----------
    polys : sequence of Polytope
        The polytopes, all of dimension ``dim``.
    dim : int
        Their dimension (used for the empty arrays of an empty sequence).
    error : exception type
        Raised (by the caller's room) for a polytope without interior.
    """
    if not polys:
        z = np.zeros((0, 1, dim))
        return PolyArrays(z, z, np.zeros((0, 1)), z, z, np.zeros((0, dim)), np.zeros((0, dim)))
    Vs, As, bs, E0s, E1s = [], [], [], [], []
    for i, P in enumerate(polys):
        try:
            V = P.vertices()
        except Exception as e:  # flat polytopes have no vertices
            raise error(
                f"polytope {i} is degenerate (no interior: {e}); give it a positive volume"
            ) from e
        E = polytope_edges(P, V)
        if E.shape[0] == 0:
            raise error(f"polytope {i} has no edges; it is degenerate")
        Vs.append(V)
        As.append(P.A)
        bs.append(P.b)
        E0s.append(V[E[:, 0]])
        E1s.append(V[E[:, 1]])
    V = pad_stack(Vs)
    return PolyArrays(V=V, A=pad_stack(As), b=pad_stack(bs), E0=pad_stack(E0s),
                      E1=pad_stack(E1s), lo=V.min(axis=1), hi=V.max(axis=1))


def _seg_params(
    a: FloatArray, b: FloatArray, c: FloatArray, e: FloatArray, f: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Clamped parameters ``(s, t)`` of the closest points of two segments (Ericson).

    ``a = d1.d1``, ``b = d1.d2``, ``c = d1.r``, ``e = d2.d2``, ``f = d2.r`` with ``r = p1 - p2``
    (all broadcast to one shape).
    """
    tiny = 1e-300
    a_ok = a > tiny
    e_ok = e > tiny
    a_s = np.where(a_ok, a, 1.0)
    e_s = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    gen = denom > 1e-12 * a * e
    s = np.where(gen, np.clip((b * f - c * e) / np.where(gen, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_s
    s = np.where(
        t < 0.0, np.clip(-c / a_s, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a_s, 0.0, 1.0), s)
    )
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    s = np.where(a_ok, s, 0.0)
    t = np.where(e_ok, np.where(a_ok, t, np.clip(f / e_s, 0.0, 1.0)), 0.0)
    s = np.where(a_ok & ~e_ok, np.clip(-c / a_s, 0.0, 1.0), s)
    return s, t


def seg_seg(
    p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest points ``(c1, c2)`` and squared distance of segments ``[p1,q1]``, ``[p2,q2]``.

    All inputs broadcast against each other with the coordinate on the last axis.
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    a, e, f, c, b = np.broadcast_arrays(a, e, f, c, b)
    s, t = _seg_params(a, b, c, e, f)
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    diff = c1 - c2
    return c1, c2, np.einsum("...i,...i->...", diff, diff)


def _sq(x: FloatArray) -> FloatArray:
    """Squared norms along the last axis."""
    return np.sum(x * x, axis=-1)


def _mT(x: FloatArray) -> FloatArray:
    """Batched transpose of ``(m, k, n)`` arrays."""
    return x.transpose(0, 2, 1)


def _vertex_facet_d2(
    XA: FloatArray, b: FloatArray, G: FloatArray, tol: float
) -> tuple[FloatArray, FloatArray]:
    """Squared distances of points to the facets they project into (``inf`` elsewhere).

    ``XA = X A^T`` ``(m, kx, kf)`` for unit facet normals ``A``, ``G = A A^T``; the projection of
    ``x`` on facet ``f`` is ``x - s_f a_f`` with ``s_f = a_f.x - b_f``, and it lies in the polytope
    iff ``XA_g - s_f G_fg <= b_g + tol`` for every ``g``. Returns ``(d2, s)``, both ``(m, kx, kf)``.
    """
    s = XA - b[:, None, :]
    pa = XA[:, :, None, :] - s[..., None] * G[:, None, :, :]
    inside = np.all(pa <= b[:, None, None, :] + tol, axis=-1)
    return np.where((s > 0) & inside, s * s, np.inf), s


def _facet_projection(
    X: FloatArray, A: FloatArray, b: FloatArray, tol: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Project points ``X (m, kx, n)`` on the facets ``(A (m, kf, n), b (m, kf))``.

    Returns the points, their projections ``(m, kx, kf, n)`` and squared distances ``(m, kx, kf)``
    (``inf`` where the projection leaves the polytope or the point is not outside the facet).
    """
    s = np.einsum("mkn,mfn->mkf", X, A) - b[:, None, :]
    proj = X[:, :, None, :] - s[..., None] * A[:, None, :, :]
    inside = np.all(np.einsum("mkfn,mgn->mkfg", proj, A) <= b[:, None, None, :] + tol, axis=-1)
    d2 = np.where((s > 0) & inside, s * s, np.inf)
    return X, proj, d2


def poly_dist(
    PV: FloatArray,
    PE0: FloatArray,
    PE1: FloatArray,
    PA: FloatArray,
    Pb: FloatArray,
    ob: PolyArrays,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact distance of *disjoint* polytopes ``P_j`` and ``O_j`` (one pair per obstacle ``j``).

    Parameters
    ----------
    PV, PE0, PE1 : (m, kv, n), (m, ke, n), (m, ke, n)
        Vertices and edge end points of the ``P_j``.
    PA, Pb : (m, kf, n), (m, kf)
        Facets of the ``P_j`` (unit normals).
    ob : PolyArrays
        The ``m`` obstacles ``O_j``.

    Returns
    -------
    dist : (m,)
    p, q : (m, n) closest points on ``P_j`` and ``O_j``.

    Notes
    -----
    All feature pairs are scored from inner products (batched matrix products, coordinates
    relative to a vertex of ``O_j`` to keep the expansions well conditioned); the closest points
    of the best pair are then formed explicitly and the distance is their exact norm.

    The result is only meaningful when the sets are disjoint (a positive value is returned for
    intersecting sets too); callers must certify disjointness first, e.g. by a separating direction.
    """
    m, _, n = PV.shape
    tol = 1e-9 * max(1.0, float(np.max(np.abs(PV))) if PV.size else 1.0)
    rows = np.arange(m)
    ref = ob.V[:, :1, :]
    P0 = PE0 - ref
    Q0 = ob.E0 - ref
    D1 = PE1 - PE0
    D2 = ob.E1 - ob.E0
    a = _sq(D1)[:, :, None]
    e = _sq(D2)[:, None, :]
    b = D1 @ _mT(D2)
    P0Q0 = P0 @ _mT(Q0)
    c = np.sum(D1 * P0, axis=-1)[:, :, None] - D1 @ _mT(Q0)
    f = P0 @ _mT(D2) - np.sum(D2 * Q0, axis=-1)[:, None, :]
    rr = _sq(P0)[:, :, None] + _sq(Q0)[:, None, :] - 2.0 * P0Q0
    s, t = _seg_params(a, b, c, e, f)
    d2 = rr + s * s * a + t * t * e + 2.0 * s * c - 2.0 * t * f - 2.0 * s * t * b
    k1, k2 = d2.shape[1], d2.shape[2]
    cands = [d2.reshape(m, -1)]
    if n >= 3:
        VP = PV - ref
        VO = ob.V - ref
        bO = ob.b - np.sum(ob.A * ref, axis=-1)
        bP = Pb - np.sum(PA * ref, axis=-1)
        dv, sv = _vertex_facet_d2(VP @ _mT(ob.A), bO, ob.A @ _mT(ob.A), tol)  # P's vertices
        dw, sw = _vertex_facet_d2(VO @ _mT(PA), bP, PA @ _mT(PA), tol)  # O's vertices
        cands += [dv.reshape(m, -1), dw.reshape(m, -1)]
    D = np.concatenate(cands, axis=1)
    idx = np.argmin(D, axis=1)
    p = np.empty((m, n))
    q = np.empty((m, n))
    ee = idx < k1 * k2
    if np.any(ee):
        r_ = rows[ee]
        i, j = np.divmod(idx[ee], k2)
        p[ee] = PE0[r_, i] + s[r_, i, j][:, None] * D1[r_, i]
        q[ee] = ob.E0[r_, j] + t[r_, i, j][:, None] * D2[r_, j]
    if n >= 3:
        kv, kf = dv.shape[1], dv.shape[2]
        vf = (idx >= k1 * k2) & (idx < k1 * k2 + kv * kf)
        if np.any(vf):
            r_ = rows[vf]
            i, j = np.divmod(idx[vf] - k1 * k2, kf)
            p[vf] = PV[r_, i]
            q[vf] = PV[r_, i] - sv[r_, i, j][:, None] * ob.A[r_, j]
        fv = idx >= k1 * k2 + kv * kf
        if np.any(fv):
            r_ = rows[fv]
            kf2 = dw.shape[2]
            i, j = np.divmod(idx[fv] - k1 * k2 - kv * kf, kf2)
            q[fv] = ob.V[r_, i]
            p[fv] = ob.V[r_, i] - sw[r_, i, j][:, None] * PA[r_, j]
    return np.linalg.norm(p - q, axis=1), p, q


def segment_dist(P0: FloatArray, P1: FloatArray, ob: PolyArrays) -> FloatArray:
    """Exact distance of each segment ``[P0_k, P1_k]`` (``(k, n)``) to each obstacle: ``(k, m)``."""
    k, n = P0.shape
    if ob.m == 0:
        return np.full((k, 0), np.inf)
    # edge-edge
    _, _, d2 = seg_seg(
        P0[:, None, None, :], P1[:, None, None, :], ob.E0[None, :, :, :], ob.E1[None, :, :, :]
    )
    best = d2.min(axis=-1)  # (k, m)
    if n >= 3:
        tol = 1e-9 * max(1.0, float(np.max(np.abs(ob.V))))
        for X in (P0, P1):
            Xb = np.broadcast_to(X[None, :, :], (ob.m, k, n))
            _, _, dd = _facet_projection(Xb, ob.A, ob.b, tol)  # (m, k, kf)
            best = np.minimum(best, dd.min(axis=-1).T)
    dist = np.sqrt(best)
    # intersection test by clipping the segment against each polytope
    d = P1 - P0
    num = ob.b[None, :, :] - np.einsum("kn,mfn->kmf", P0, ob.A)  # b - a.p
    den = np.einsum("kn,mfn->kmf", d, ob.A)  # a.d
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
    t_lo = np.max(np.where(den < 0, ratio, -np.inf), axis=-1)
    t_hi = np.min(np.where(den > 0, ratio, np.inf), axis=-1)
    par_out = np.any((np.abs(den) <= 1e-300) & (num < 0), axis=-1)
    t_lo = np.maximum(t_lo, 0.0)
    t_hi = np.minimum(t_hi, 1.0)
    hit = (t_lo <= t_hi) & ~par_out
    return np.where(hit, 0.0, dist)


def point_dist(X: FloatArray, ob: PolyArrays) -> FloatArray:
    """Exact distance of points ``X (k, n)`` to each obstacle: ``(k, m)`` (0 inside)."""
    return segment_dist(X, X, ob)


def box_dist(lo1: FloatArray, hi1: FloatArray, lo2: FloatArray, hi2: FloatArray) -> FloatArray:
    """Euclidean distance of axis-aligned boxes (broadcasting, coordinates on the last axis)."""
    gap = np.maximum(np.maximum(lo2 - hi1, lo1 - hi2), 0.0)
    return np.sqrt(np.einsum("...i,...i->...", gap, gap))


def segment_box_dist(P0: FloatArray, P1: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Exact distance of segments ``[P0_k, P1_k]`` (``(k, n)``) to boxes ``[lo_j, hi_j]``.

    Returns a ``(k, m)`` array (:mod:`~safe_deepc_gym.geometry.segment_box`, compiled).
    """
    out = np.empty((P0.shape[0], lo.shape[0]))
    table_distances(plain(P0), plain(P1), plain(lo), plain(hi), out)
    return out


def segment_box_dist_pairs(P0: FloatArray, P1: FloatArray, lo: FloatArray, hi: FloatArray
                           ) -> FloatArray:
    """:func:`segment_box_dist` of pairs: ``[P0_k, P1_k]`` to the box ``[lo_k, hi_k]``, ``(k,)``."""
    out = np.empty(P0.shape[0])
    pair_distances(plain(P0), plain(P1), plain(lo), plain(hi), out)
    return out
