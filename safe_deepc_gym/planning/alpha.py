"""The largest safe homothety without bisection: problem (6) solved exactly.

Problem (6) asks for ``alpha* = max {alpha in [0, 1] : dist(Ybar(y_s, alpha), O_i) >= d_min for
all i}`` with ``Ybar(y_s, alpha) = alpha Y + (1 - alpha) y_s`` (eq. (5)). ``dist(alpha) =
dist(Ybar(y_s, alpha), O_i)`` is convex and non-increasing in ``alpha`` (partial minimisation of
a jointly convex problem), so ``alpha_i`` is the unique crossing ``dist(alpha) = d_min`` and
``alpha* = min(1, min_i alpha_i)``:

* boxes (box workspace and box obstacles): the per-axis gaps are linear in ``alpha``,
  ``dist^2`` is piecewise quadratic, and the crossing is solved in closed form
  (:mod:`.alpha_boxes`: all sample-obstacle pairs at once, or one center in Python floats);
* general polytopes: lower bounds from the separating axes (support values precomputed per
  scene) and upper bounds from points within ``d_min`` of each obstacle cull the obstacles that
  cannot bind; the rest run Newton from the left on the convex function, with the derivative
  given by the separating direction (Danskin). Every iterate is certified feasible by a
  separating hyperplane, so the result is safe even if stopped early, and the upper bounds
  certify it exact (to 1e-12 in alpha).

Algorithm 1 of the paper (bisection) is :func:`~.bisection.alpha_bisection`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._typing import FloatArray
from ..geometry.distance import poly_dist
from ._errors import PlanningError
from .alpha_boxes import alpha_box_one, alpha_boxes
from .scene_geometry import SceneGeometry, check_samples, clearance_error

__all__ = ["alpha_exact", "alpha_exact_batch"]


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


def _alpha_one(geom: SceneGeometry, y: FloatArray, checked: bool, quick: bool = False
               ) -> tuple[float, int] | None:
    """One center ``(n,)`` of a box scene in Python floats (the batch's bits); else ``None``.

    Validated by ``check_samples`` (which raises) only where the floats do not tell its verdict
    (:func:`~.alpha_boxes.alpha_box_one`); ``quick``: a center certainly within ``d_safe`` of an
    obstacle raises at once (a shorter message).
    """
    if not (geom.box_mode and geom.n_obs > 0 and y.shape == (geom.dim,)):
        return None
    a, k, bad, valid, clear = alpha_box_one(geom, y)
    if not checked and valid < 1:
        if quick and valid == -1:
            raise PlanningError(f"{y.tolist()} is within d_min + margin = {geom.d_safe} m of "
                                "an obstacle: no homothety around it")
        if valid == -2:  # check_samples' verdict and value, from the floats
            raise clearance_error(geom, y, clear)
        check_samples(geom, y[None])
    if bad:  # pragma: no cover
        raise PlanningError("closed-form alpha failed its own distance check; please report")
    return a, (k if a < 1.0 else -1)


def alpha_exact_batch(geom: SceneGeometry, Y: ArrayLike, *, checked: bool = False
                      ) -> tuple[FloatArray, NDArray[np.int64]]:
    """:func:`alpha_exact` for many centers at once (one vectorised pass over all pairs).

    ``checked=True``: the caller has already validated ``Y`` as centers (finite ``(k, n)``
    points in the workspace with clearance ``> d_safe``, see
    :func:`~.scene_geometry.check_samples`), which is then not repeated.

    Returns
    -------
    alphas : (k,) array
    binding : (k,) int array, the limiting obstacle (``-1`` where ``alpha = 1``).
    """
    Yv = np.atleast_2d(np.asarray(Y, dtype=float))
    one = _alpha_one(geom, Yv[0], checked) if Yv.shape[0] == 1 and Yv.ndim == 2 else None
    if one is not None:
        return np.array([one[0]]), np.array([one[1]])
    if not checked:
        check_samples(geom, Yv)
    if geom.n_obs == 0:
        return np.ones(Yv.shape[0]), np.full(Yv.shape[0], -1)
    if geom.box_mode:
        a, k = alpha_boxes(geom, Yv)
    else:
        a, k = _alpha_general(geom, Yv)
    a = np.minimum(a, 1.0)
    return a, np.where(a < 1.0, k, -1)


def alpha_exact(geom: SceneGeometry, y_s: ArrayLike, *, checked: bool = False,
                quick: bool = False) -> tuple[float, int]:
    """Maximal ``alpha`` of problem (6) without bisection.

    Parameters
    ----------
    geom : SceneGeometry
    y_s : array_like, shape (n,)
        Center of the homothety; must have clearance ``> d_min``.
    checked : bool
        ``y_s`` is known to be a valid center (see :func:`alpha_exact_batch`).
    quick : bool
        Box scenes: a center certainly within ``d_safe`` of an obstacle raises without the
        full validation (a shorter message; the safety filter's grower in the margin band).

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
    one = _alpha_one(geom, y, checked, quick)
    if one is not None:
        return one
    a, k = alpha_exact_batch(geom, y[None], checked=checked)
    return float(a[0]), int(k[0])
