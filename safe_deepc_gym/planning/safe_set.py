"""A single safe set (Sec. 4.1): the largest homothety ``Ybar(y_s, alpha)`` of the workspace.

Problem (6) asks for ``alpha* = max {alpha in [0, 1] : dist(Ybar(y_s, alpha), O_i) >= d_min}``
(for all obstacles ``i``).

Two solvers are provided:

* :func:`alpha_bisection` - Algorithm 1 of the paper: bisection on ``alpha`` over the convex
  feasibility problem ``Pi(alpha)`` of Lemma 4.1. ``Pi(alpha)`` is checked either through the
  distance QP (``feasibility="distance"``, default) or by solving the Lemma 4.1 SOCP itself with
  Clarabel (``feasibility="socp"``). The two are equivalent: for each obstacle the Lemma 4.1 system
  is the Lagrange dual of ``min ||y - x|| s.t. y in Ybar(y_s, alpha), x in O_i`` (strong duality
  holds for polytopes), so ``Pi(alpha)`` is non-empty iff every distance is ``>= d_min``;
  :func:`lemma41_certificate` turns the QP multipliers into an explicit point of ``Pi(alpha)``.
* :func:`alpha_exact` - no bisection. ``dist(alpha) = dist(Ybar(y_s, alpha), O_i)`` is convex and
  non-increasing in ``alpha`` (partial minimisation of a jointly convex problem), so ``alpha_i`` is
  the unique crossing ``dist(alpha) = d_min``. Boxes (box workspace and box obstacles): the per-axis
  gaps are linear in ``alpha``, ``dist^2`` is piecewise quadratic, and the crossing is solved in
  closed form for all obstacles at once. General polytopes: lower bounds from the separating
  axes (support values precomputed per scene) and upper bounds from points within ``d_min`` of
  each obstacle cull the obstacles that cannot bind; the rest run Newton from the left on the
  convex function, with the derivative given by the separating direction (Danskin); every
  iterate is certified feasible by a separating hyperplane, so the result is safe even if
  stopped early, and the upper bounds certify it exact (to 1e-12 in alpha).

Reading of Lemma 4.1 used here: the multipliers ``lambda`` and the vector ``z`` are *per obstacle*
(``lambda_i``, ``z_i``); one shared pair would demand a single direction separating the set from
all obstacles at once, which is stronger than (6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Polytope
from ..geometry.distance import (
    box_dist,
    pad_stack,
    poly_arrays,
    poly_dist,
    segment_box_dist,
    segment_dist,
)
from ..scenes import Scene
from ._errors import PlanningError

FloatArray = NDArray[np.float64]

#: Absolute margin (m) added to ``d_min`` when sets are built, so that independent re-checks with
#: tolerance-limited solvers still see ``dist >= d_min``.
SAFETY_MARGIN = 1e-8


def _unique_dirs(E: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Unit directions of the rows of ``E``, one per line (sign and duplicates removed)."""
    nrm = np.linalg.norm(E, axis=1)
    D = E[nrm > 0] / nrm[nrm > 0, None]
    out: list[FloatArray] = []
    for v in D:
        if not any(abs(abs(float(v @ w)) - 1.0) < tol for w in out):
            out.append(v)
    return np.array(out).reshape(-1, E.shape[1])


class SceneGeometry:
    """Per-scene cache of the arrays the planners use (vertex enumeration happens once).

    Parameters
    ----------
    scene : Scene
    margin : float
        Added to ``d_min`` when sets are sized (``d_safe = d_min + margin``).
    """

    def __init__(self, scene: Scene, margin: float = SAFETY_MARGIN) -> None:
        self.scene = scene
        self.dim = scene.dim
        self.d_min = float(scene.d_min)
        self.d_safe = self.d_min + float(margin)
        ws = scene.workspace
        self.ws = ws
        self.ws_box = ws.is_box
        self.ws_lo, self.ws_hi = (np.asarray(x, dtype=float) for x in ws.bounds)
        self.ws_arr = poly_arrays([ws], self.dim, error=PlanningError)
        self.extent = float(np.max(self.ws_hi - self.ws_lo))
        obs = scene.obstacles
        self.n_obs = len(obs)
        self.obs_box = all(o.is_box for o in obs)
        self.box_mode = self.ws_box and self.obs_box
        if self.obs_box and obs:
            self.olo = np.array([o.bounds[0] for o in obs])
            self.ohi = np.array([o.bounds[1] for o in obs])
        else:
            self.olo = np.zeros((0, self.dim))
            self.ohi = np.zeros((0, self.dim))
        self.obs = poly_arrays(obs, self.dim, error=PlanningError)
        self._sep_dirs: FloatArray | None = None
        if not self.obs_box:
            self.olo, self.ohi = self.obs.lo, self.obs.hi

    # ------------------------------------------------------------------ separating axes
    @property
    def sep_dirs(self) -> FloatArray:
        """Candidate separating directions per obstacle ``(m, nd, n)`` (unit, set -> obstacle).

        The obstacle's inward facet normals, the workspace's outward facet normals and (3-D) both
        signs of the cross products of their edge directions: the axes of the separating axis
        theorem, i.e. the exact direction of every face-vertex, vertex-face and edge-edge contact
        of ``Ybar(y_s, a)`` (whose facets and edges are parallel to the workspace's) with the
        obstacle. Padded by repetition; computed once per scene.
        """
        if self._sep_dirs is None:
            W = self.ws_arr
            ob = self.obs
            wdirs = _unique_dirs(W.E1[0] - W.E0[0])
            out = []
            for j in range(ob.m):
                D = [-ob.A[j], W.A[0]]
                if self.dim == 3:
                    odirs = _unique_dirs(ob.E1[j] - ob.E0[j])
                    X = np.cross(odirs[:, None, :], wdirs[None, :, :]).reshape(-1, 3)
                    nx = np.linalg.norm(X, axis=1)
                    X = X[nx > 1e-9] / nx[nx > 1e-9, None]
                    D += [X, -X]
                out.append(np.concatenate(D, axis=0))
            self._sep_dirs = pad_stack(out) if out else np.zeros((0, 1, self.dim))
        return self._sep_dirs

    # ------------------------------------------------------------------ clearance
    def clearance(self, X: ArrayLike) -> FloatArray:
        """Exact distance of points ``(k, n)`` to the nearest obstacle (``inf`` without any)."""
        P = np.atleast_2d(np.asarray(X, dtype=float))
        if self.n_obs == 0:
            return np.full(P.shape[0], np.inf)
        if self.obs_box:
            out = np.empty(P.shape[0])
            for s in range(0, P.shape[0], 20000):
                q = P[s : s + 20000, None, :]
                gap = np.maximum(np.maximum(self.olo - q, q - self.ohi), 0.0)
                out[s : s + 20000] = np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))
            return out
        return segment_dist(P, P, self.obs).min(axis=1)

    def clearance_lower_bound(self, X: ArrayLike) -> FloatArray:
        """Vectorised lower bound of :meth:`clearance` (exact for boxes)."""
        P = np.atleast_2d(np.asarray(X, dtype=float))
        if self.n_obs == 0:
            return np.full(P.shape[0], np.inf)
        if self.obs_box:
            return self.clearance(P)
        m, kf, n = self.obs.A.shape
        # (m, kf, k) layout: the reductions run over outer axes (vectorised over the points)
        s = (self.obs.A.reshape(m * kf, n) @ P.T).reshape(m, kf, -1) - self.obs.b[..., None]
        return np.maximum(s.max(axis=1).min(axis=0), 0.0)

    def segment_clearance(self, P0: ArrayLike, P1: ArrayLike) -> FloatArray:
        """Exact minimum clearance along each segment ``[P0_k, P1_k]``: ``(k,)``."""
        A = np.atleast_2d(np.asarray(P0, dtype=float))
        B = np.atleast_2d(np.asarray(P1, dtype=float))
        if self.n_obs == 0:
            return np.full(A.shape[0], np.inf)
        out = np.empty(A.shape[0])
        if self.obs_box:
            step = max(1, 20000 // max(1, self.n_obs))
            for s in range(0, A.shape[0], step):
                out[s : s + step] = segment_box_dist(
                    A[s : s + step], B[s : s + step], self.olo, self.ohi
                ).min(axis=1)
            return out
        step = max(1, 4000 // max(1, self.n_obs))
        for s in range(0, A.shape[0], step):
            out[s : s + step] = segment_dist(A[s : s + step], B[s : s + step], self.obs).min(axis=1)
        return out

    # ------------------------------------------------------------------ homothety helpers
    def homothety(self, y_s: FloatArray, alpha: float) -> Polytope:
        """``Ybar(y_s, alpha)`` (eq. (5))."""
        return self.ws.homothety(y_s, alpha)

    def set_distances(self, y_s: FloatArray, alpha: float) -> FloatArray:
        """Exact ``dist(Ybar(y_s, alpha), O_i)`` for every obstacle (QP for non-boxes)."""
        if self.n_obs == 0:
            return np.zeros(0)
        if self.box_mode:
            lo = y_s + alpha * (self.ws_lo - y_s)
            hi = y_s + alpha * (self.ws_hi - y_s)
            return box_dist(lo, hi, self.olo, self.ohi)
        F, h = self.ws.A, alpha * self.ws.b + (1 - alpha) * (self.ws.A @ y_s)
        return np.array([distance_qp(F, h, o.A, o.b)[0] for o in self.scene.obstacles], dtype=float)


def _check_samples(geom: SceneGeometry, Y: FloatArray) -> None:
    if Y.ndim != 2 or Y.shape[1] != geom.dim or not np.all(np.isfinite(Y)):
        raise PlanningError(
            f"samples must be finite points of dimension {geom.dim}, got shape {Y.shape}"
        )
    inside = geom.ws.contains(Y)
    if not np.all(inside):
        bad = Y[np.flatnonzero(~inside)[0]]
        raise PlanningError(f"sample {bad.tolist()} is outside the workspace; move it inside")
    c = geom.clearance_lower_bound(Y)
    low = np.flatnonzero(~(c > geom.d_safe))
    if low.size:  # the bound is exact for boxes; re-check the rest exactly
        c[low] = geom.clearance(Y[low])
    if not np.all(c > geom.d_safe):
        i = int(np.argmin(c))
        raise PlanningError(
            f"sample {Y[i].tolist()} is {c[i]:.6g} m from the nearest obstacle, not more than "
            f"d_min = {geom.d_min} m: problem (8) has no alpha > 0; use samples with clearance "
            "> d_min"
        )


def _check_sample(geom: SceneGeometry, y_s: FloatArray) -> None:
    _check_samples(geom, np.atleast_2d(y_s))


# ---------------------------------------------------------------------- exact alpha
def _alpha_boxes(geom: SceneGeometry, Y: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
    """Closed-form crossing of the piecewise-quadratic ``dist^2(alpha) = d^2`` (all boxes).

    Per axis the gap of ``Ybar(y, a)`` to an obstacle box is ``max(0, c_k - a e_k)`` with
    ``c_k`` the gap of ``y`` and ``e_k >= 0`` the distance of ``y`` to the workspace face in that
    direction. ``dist^2(a)`` is convex, decreasing and quadratic between the breakpoints
    ``c_k / e_k``; walking the pieces left to right (at most ``n + 1``, vectorised over all
    sample-obstacle pairs) and taking the smaller root of the active quadratic gives the crossing
    exactly. Pairs for which the whole workspace keeps ``d_min`` are culled first.
    """
    k, n = Y.shape
    m = geom.n_obs
    d2 = geom.d_safe**2
    yy = Y[:, None, :]
    c1 = geom.olo[None] - yy  # gap beyond the upper face of the set: c1 - a (U - y)
    c2 = yy - geom.ohi[None]  # gap beyond the lower face: c2 - a (y - L)
    up = c1 >= c2
    c = np.maximum(np.where(up, c1, c2), 0.0).reshape(-1, n)
    e = np.where(up, geom.ws_hi - yy, yy - geom.ws_lo).reshape(-1, n)
    e = np.where(c > 0, e, 0.0)
    g1 = np.maximum(c - e, 0.0)
    alpha_pairs = np.ones(k * m)
    bind = np.einsum("ij,ij->i", g1, g1) < d2
    if np.any(bind):
        c, e = c[bind], e[bind]
        with np.errstate(divide="ignore", invalid="ignore"):
            bp = np.where(c > 0, np.where(e > 0, c / e, np.inf), -1.0)
        a = np.zeros(c.shape[0])
        r = np.full(c.shape[0], np.nan)
        todo = np.ones(c.shape[0], dtype=bool)
        for _ in range(n + 1):
            act = bp > a[:, None]
            ea = np.where(act, e, 0.0)
            ca = np.where(act, c, 0.0)
            S = np.einsum("ij,ij->i", ea, ea)
            B = np.einsum("ij,ij->i", ca, ea)
            C = np.einsum("ij,ij->i", ca, ca)
            disc = np.maximum(B * B - S * (C - d2), 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                # smaller root in the cancellation-free form (C - d^2) / (B + sqrt(disc))
                root = np.where(S > 0, (C - d2) / (B + np.sqrt(disc)), np.inf)
            nxt = np.min(np.where(act, bp, np.inf), axis=1)
            hit = todo & (root <= nxt)
            r = np.where(hit, root, r)
            todo &= ~hit
            if not np.any(todo):
                break
            a = np.where(todo, nxt, a)
        r = np.clip(np.where(np.isnan(r), 0.0, r), 0.0, 1.0)
        g = np.maximum(c - r[:, None] * e, 0.0)
        if np.any(np.einsum("ij,ij->i", g, g) < d2 * (1 - 1e-9)):  # pragma: no cover
            raise PlanningError("closed-form alpha failed its own distance check; please report")
        alpha_pairs[bind] = r
    alpha_pairs = alpha_pairs.reshape(k, m)
    idx = np.argmin(alpha_pairs, axis=1)
    return alpha_pairs[np.arange(k), idx], idx


def _roots(s_o: FloatArray, h_w: FloatArray, uy: FloatArray, d: float) -> FloatArray:
    """Largest ``a`` with ``s_o - uy - a (h_w - uy) >= d`` (``-inf`` if not even at ``a = 0``)."""
    num = s_o - uy - d
    den = h_w - uy
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(den > 1e-15, num / den, np.inf)
    return np.where(num >= 0, r, -np.inf)


def _sep_roots(
    OV: FloatArray, VW: FloatArray, y: FloatArray, d: float, U: FloatArray
) -> FloatArray:
    """Largest ``a`` certified by each direction ``U (p, q, n)``: ``sep_u(a) >= d``.

    ``sep_u(a) = min_{x in O} u.x - max_{z in Ybar(y, a)} u.z`` is affine in ``a``; returns
    ``-inf`` where the direction does not even separate ``y`` by ``d``.
    """
    s_o = np.min(np.matmul(U, OV.transpose(0, 2, 1)), axis=-1)
    h_w = np.max(U @ VW.T, axis=-1)
    uy = np.matmul(U, y[:, :, None])[..., 0]
    return _roots(s_o, h_w, uy, d)


def _gauge(F: FloatArray, h: FloatArray, X: FloatArray, y: FloatArray) -> FloatArray:
    """Smallest ``a`` with ``X in Ybar(y, a)``: ``max_j F_j (X - y) / h_j`` (``h = f - F y > 0``).

    ``X`` is ``(p, v, n)``, ``y`` ``(p, n)``, ``h`` ``(p, mF)``; returns ``(p, v)``.
    """
    return np.max(((X - y[:, None, :]) @ F.T) / h[:, None, :], axis=-1)


def _alpha_general(
    geom: SceneGeometry, Y: FloatArray, max_iter: int = 60
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Newton from the left on the convex ``dist(alpha)``, certified by separating directions.

    For a unit ``u`` the separation ``sep_u(a)`` is an affine lower bound of ``dist(a)``; with
    ``u`` the direction between the closest points at the current ``a`` it is the tangent of the
    convex function (Danskin), so its root is the Newton step, and it never overshoots the
    crossing. All sample-obstacle pairs iterate together, started from the best of the
    separating axes :attr:`SceneGeometry.sep_dirs` (whose support values are computed once per
    scene, so the start costs one matrix product per pair).

    Only the binding obstacle of each center is needed exactly. Every pair carries an upper
    bound ``UB_i >= alpha_i``: the gauge of a point within ``d`` of the obstacle (its vertices
    moved by ``d`` towards the center or against the best axis, the closest point of the
    current iterate moved by ``d``), or the root of the best axis itself when a vertex ``z`` of
    ``Ybar`` at that root has ``z + d u`` in the obstacle (then the axis is the contact
    direction and the root is exact). A pair whose certified lower bound reaches its upper
    bound is done; a pair whose lower bound exceeds the smallest upper bound of its center
    cannot be binding (``alpha_i >= a_i > min_j UB_j >= alpha*``) and stops. Its certified
    value stays above the returned minimum, so the result is unchanged and exact.
    """
    ob = geom.obs
    W = geom.ws_arr
    VW = W.V[0]
    F, f = geom.ws.A, geom.ws.b
    d = geom.d_safe
    k, n = Y.shape
    m = ob.m
    p = k * m
    D = geom.sep_dirs  # (m, nd, n)
    s_o = np.min(np.matmul(D, ob.V.transpose(0, 2, 1)), axis=-1)  # (m, nd)
    h_w = np.max(D @ VW.T, axis=-1)  # (m, nd)
    uy = np.einsum("mqn,kn->kmq", D, Y).reshape(p, -1)
    roots = _roots(np.tile(s_o, (k, 1)), np.tile(h_w, (k, 1)), uy, d)
    best = np.argmax(roots, axis=1)
    pair_y = np.repeat(Y, m, axis=0)
    pair_o = np.tile(np.arange(m), k)
    a = np.clip(roots[np.arange(p), best], 0.0, 1.0)
    hp = f[None, :] - pair_y @ F.T  # (p, mF) > 0
    # upper bounds: obstacle vertices moved by d towards the center
    X = ob.V[pair_o]
    toy = pair_y[:, None, :] - X
    X = X + d * toy / np.linalg.norm(toy, axis=-1, keepdims=True)
    ub = np.minimum(_gauge(F, hp, X, pair_y).min(axis=1), 1.0)

    def center_ub() -> FloatArray:
        return np.repeat(ub.reshape(k, m).min(axis=1), m)

    scale = max(1.0, geom.extent)
    tol = 1e-11 * scale
    active = (a < 1.0) & (a <= center_ub())
    idx = np.flatnonzero(active)
    if idx.size:
        oi = pair_o[idx]
        ui = D[oi, best[idx]]
        ai = a[idx]
        yi = pair_y[idx]
        Xv = ob.V[oi] - d * ui[:, None, :]
        ub_i = np.minimum(ub[idx], _gauge(F, hp[idx], Xv, yi).min(axis=1))
        Z = yi[:, None, :] + ai[:, None, None] * (VW[None] - yi[:, None, :]) + d * ui[:, None, :]
        viol = np.matmul(Z, ob.A[oi].transpose(0, 2, 1)) - ob.b[oi][:, None, :]
        hit = np.any(np.all(viol <= 1e-12 * scale, axis=-1), axis=1)
        ub_i = np.where(hit, np.minimum(ub_i, ai), ub_i)
        ub[idx] = ub_i
        active[idx] = (ub_i - ai > 1e-12) & (ai <= center_ub()[idx])
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        ai = a[idx]
        yi = pair_y[idx]
        Oi = ob.take(pair_o[idx])
        s3 = ai[:, None, None]
        y3 = yi[:, None, :]
        PVi = y3 + s3 * (VW - y3)
        PE0 = y3 + s3 * (W.E0[0] - y3)
        PE1 = y3 + s3 * (W.E1[0] - y3)
        PA = np.broadcast_to(W.A[0], (idx.size,) + W.A[0].shape)
        Pb = ai[:, None] * W.b[0] + (1 - ai[:, None]) * (yi @ W.A[0].T)
        dist, pp, qq = poly_dist(PVi, PE0, PE1, PA, Pb, Oi)
        conv = dist - d <= tol
        u = (qq - pp) / dist[:, None]
        r = _sep_roots(Oi.V, VW, yi, d, u[:, None, :])[:, 0]
        new = np.maximum(ai, np.minimum(r, 1.0))
        a[idx] = new
        # upper bound: follow the closest point p along the homothety, p(s) = y + s (p - y)
        # lies in Ybar(y, s a); the smallest s with |p(s) - q| = d gives a point within d of O.
        # p is the support point of Ybar in direction u, so this bound has the Newton slope and
        # closes the gap to second order (stable root of the quadratic in s).
        w = pp - yi
        rv = yi - qq
        ww = np.sum(w * w, axis=1)
        rw = np.sum(rv * w, axis=1)
        c0 = np.sum(rv * rv, axis=1) - d * d
        disc = rw * rw - ww * c0
        with np.errstate(divide="ignore", invalid="ignore"):
            sr = c0 / (-rw + np.sqrt(np.maximum(disc, 0.0)))
        ok = (ww > 0) & (disc >= 0) & (rw < 0) & (sr >= 1.0)
        ub[idx[ok]] = np.minimum(ub[idx[ok]], sr[ok] * ai[ok])
        cub = center_ub()[idx]
        active[idx] = (
            ~conv & (new - ai > 1e-14) & (new < 1.0) & (new <= cub) & (ub[idx] - new > 1e-12)
        )
    a = a.reshape(k, m)
    idx = np.argmin(a, axis=1)
    return a[np.arange(k), idx], idx


def alpha_exact_batch(geom: SceneGeometry, Y: ArrayLike) -> tuple[FloatArray, NDArray[np.int64]]:
    """:func:`alpha_exact` for many centers at once (one vectorised pass over all pairs).

    Returns
    -------
    alphas : (k,) array
    binding : (k,) int array, the limiting obstacle (``-1`` where ``alpha = 1``).
    """
    Yv = np.atleast_2d(np.asarray(Y, dtype=float))
    _check_samples(geom, Yv)
    if geom.n_obs == 0:
        return np.ones(Yv.shape[0]), np.full(Yv.shape[0], -1)
    if geom.box_mode:
        a, k = _alpha_boxes(geom, Yv)
    else:
        a, k = _alpha_general(geom, Yv)
    a = np.minimum(a, 1.0)
    return a, np.where(a < 1.0, k, -1)


def alpha_exact(geom: SceneGeometry, y_s: ArrayLike) -> tuple[float, int]:
    """Maximal ``alpha`` of problem (6) without bisection.

    Parameters
    ----------
    geom : SceneGeometry
    y_s : array_like, shape (n,)
        Center of the homothety; must have clearance ``> d_min``.

    Returns
    -------
    alpha : float
        ``min(1, min_i alpha_i)``: exact up to rounding for boxes, to ~1e-11 m in distance for
        general polytopes (always on the safe side: certified by a separating hyperplane).
    binding : int
        Index of the obstacle that limits ``alpha`` (``-1`` when ``alpha = 1`` or no obstacle).
    """
    y = np.asarray(y_s, dtype=float)
    if y.shape != (geom.dim,):
        raise PlanningError(f"y_s must have shape ({geom.dim},), got {y.shape}")
    a, k = alpha_exact_batch(geom, y[None])
    return float(a[0]), int(k[0])


# ---------------------------------------------------------------------- Algorithm 1
def distance_qp(
    F: FloatArray, h: FloatArray, Oa: FloatArray, ob: FloatArray
) -> tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``min 1/2 ||y - x||^2  s.t.  F y <= h, Oa x <= ob`` (proxsuite).

    Returns
    -------
    dist, y, x, nu, eta : the distance, the closest points and the multipliers of both blocks.
    """
    import proxsuite

    n = F.shape[1]
    eye = np.eye(n)
    P = np.block([[eye, -eye], [-eye, eye]]) + 1e-12 * np.eye(2 * n)
    G = np.zeros((F.shape[0] + Oa.shape[0], 2 * n))
    G[: F.shape[0], :n] = F
    G[F.shape[0] :, n:] = Oa
    u = np.concatenate([h, ob])
    qp = proxsuite.proxqp.dense.QP(2 * n, 0, G.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.init(P, np.zeros(2 * n), None, None, G, np.full(G.shape[0], -1e20), u)
    qp.solve()
    if qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        z = np.array(qp.results.x)
        mult = np.array(qp.results.z)
    else:
        # proxsuite occasionally reports false infeasibility on these tiny QPs: retry with Clarabel
        import qpsolvers
        from scipy import sparse

        prob = qpsolvers.Problem(sparse.csc_matrix(P), np.zeros(2 * n), sparse.csc_matrix(G), u)
        sol = qpsolvers.solve_problem(prob, solver="clarabel")
        if not sol.found:
            raise PlanningError(
                f"distance QP not solved (proxsuite status {qp.results.info.status}, clarabel "
                "failed too)"
            )
        z = np.asarray(sol.x, dtype=float)
        mult = np.asarray(sol.z, dtype=float)
    yv, xv = z[:n], z[n:]
    return float(np.linalg.norm(yv - xv)), yv, xv, mult[: F.shape[0]], mult[F.shape[0] :]


@dataclass(frozen=True)
class Lemma41Certificate:
    """A point ``(lambda, mu, z)`` of the Lemma 4.1 system (7) for one obstacle."""

    lam: FloatArray
    mu: FloatArray
    z: FloatArray
    value: float  # -o^T mu - h^T lambda (= the distance at the optimum)

    def residuals(self, F: FloatArray, h: FloatArray, Oa: FloatArray, ob: FloatArray) -> dict:
        """Violations of each line of (7) (all ~0 for a valid certificate)."""
        return {
            "O^T mu - z": float(np.max(np.abs(Oa.T @ self.mu - self.z))),
            "F^T lambda + z": float(np.max(np.abs(F.T @ self.lam + self.z))),
            "||z|| - 1": float(max(0.0, np.linalg.norm(self.z) - 1.0)),
            "-min(lambda, mu)": float(max(0.0, -min(self.lam.min(), self.mu.min()))),
            "value": float(-ob @ self.mu - h @ self.lam),
        }


def lemma41_certificate(
    workspace: Polytope, y_s: ArrayLike, alpha: float, obstacle: Polytope
) -> Lemma41Certificate:
    """Explicit Lemma 4.1 multipliers from the distance QP (``lambda = nu/D``, ``mu = eta/D``).

    The KKT conditions of the QP give ``F^T nu = x - y`` and ``O^T eta = y - x``; dividing by the
    distance ``D`` yields ``z = (y - x)/D`` with ``||z|| = 1`` and value
    ``-o^T mu - h^T lambda = D``.
    """
    y = np.asarray(y_s, dtype=float)
    F = workspace.A
    h = alpha * workspace.b + (1 - alpha) * (F @ y)
    D, yv, xv, nu, eta = distance_qp(F, h, obstacle.A, obstacle.b)
    if D <= 0:
        raise PlanningError("the set meets the obstacle: no Lemma 4.1 certificate exists")
    lam = np.maximum(nu, 0.0) / D
    mu = np.maximum(eta, 0.0) / D
    z = (yv - xv) / D
    return Lemma41Certificate(lam, mu, z, float(-obstacle.b @ mu - h @ lam))


def pi_nonempty(
    geom: SceneGeometry,
    y_s: FloatArray,
    alpha: float,
    feasibility: Literal["distance", "socp"] = "distance",
) -> bool:
    """Return whether ``Pi(alpha)`` (the Lemma 4.1 system, all obstacles) is non-empty."""
    if geom.n_obs == 0:
        return True
    if feasibility == "distance":
        return bool(np.all(geom.set_distances(y_s, alpha) >= geom.d_safe))
    if feasibility == "socp":
        return bool(np.all(lemma41_values_socp(geom, y_s, alpha) >= geom.d_safe))
    raise PlanningError(f"feasibility must be 'distance' or 'socp', got {feasibility!r}")


def lemma41_values_socp(geom: SceneGeometry, y_s: FloatArray, alpha: float) -> FloatArray:
    """Solve ``max -o_i^T mu_i - h^T lambda_i`` over the Lemma 4.1 constraints with Clarabel.

    One block per obstacle in a single SOCP; the optimal values are the distances.
    """
    import clarabel
    from scipy import sparse

    F = geom.ws.A
    mF, n = F.shape
    h = alpha * geom.ws.b + (1 - alpha) * (F @ y_s)
    blocks_A = []
    q_parts = []
    sizes = []
    for o in geom.scene.obstacles:
        mO = o.n_constraints
        nv = mF + mO + n
        sizes.append(nv)
        q_parts.append(np.concatenate([h, o.b, np.zeros(n)]))
        I_n = np.eye(n)
        eq = np.block([[np.zeros((n, mF)), o.A.T, -I_n], [F.T, np.zeros((n, mO)), I_n]])  # = 0
        nn = -np.eye(mF + mO, nv)  # -lambda, -mu <= 0
        soc = np.zeros((n + 1, nv))
        soc[1:, mF + mO :] = -I_n
        blocks_A.append((eq, nn, soc))
    total = sum(sizes)
    rows_eq, rows_nn, rows_soc = [], [], []
    off = 0
    for (eq, nn, soc), nv in zip(blocks_A, sizes, strict=True):
        pad = (off, total - off - nv)
        rows_eq.append(np.pad(eq, ((0, 0), pad)))
        rows_nn.append(np.pad(nn, ((0, 0), pad)))
        rows_soc.append(np.pad(soc, ((0, 0), pad)))
        off += nv
    A = np.vstack(rows_eq + rows_nn + rows_soc)
    b = np.concatenate(
        [np.zeros(sum(r.shape[0] for r in rows_eq)), np.zeros(sum(r.shape[0] for r in rows_nn))]
        + [np.r_[1.0, np.zeros(n)] for _ in rows_soc]
    )
    cones = [
        clarabel.ZeroConeT(sum(r.shape[0] for r in rows_eq)),
        clarabel.NonnegativeConeT(sum(r.shape[0] for r in rows_nn)),
    ] + [clarabel.SecondOrderConeT(n + 1) for _ in rows_soc]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = 1e-10
    settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((total, total)),
        np.concatenate(q_parts),
        sparse.csc_matrix(A),
        b,
        cones,
        settings,
    )
    sol = solver.solve()
    x = np.array(sol.x)
    vals = []
    off = 0
    for qv, nv in zip(q_parts, sizes, strict=True):
        vals.append(-float(qv @ x[off : off + nv]))
        off += nv
    return np.array(vals)


def alpha_bisection(
    geom: SceneGeometry,
    y_s: ArrayLike,
    eps: float = 1e-3,
    feasibility: Literal["distance", "socp"] = "distance",
) -> float:
    """Algorithm 1: bisection on ``alpha`` with the ``Pi(alpha)`` feasibility check.

    Returns the paper's ``alpha_hat* = alpha_lower`` after ``ceil(log2(1/eps))`` steps
    (``alpha* - alpha_hat* <= eps``; like the paper, ``alpha = 1`` itself is never tested).
    """
    y = np.asarray(y_s, dtype=float)
    _check_sample(geom, y)
    if not 0 < eps < 1:
        raise PlanningError(f"eps must be in (0, 1), got {eps}")
    lo, hi, mid = 0.0, 1.0, 0.5
    while hi - lo > eps:
        if pi_nonempty(geom, y, mid, feasibility):
            lo = mid
        else:
            hi = mid
        mid = 0.5 * (lo + hi)
    return lo
