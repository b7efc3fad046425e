"""The per-scene arrays every planner uses: clearance, separating axes and set distances (Sec. 4).

A :class:`SceneGeometry` enumerates the vertices, edges and facets of the workspace ``Y`` and of
the obstacles ``O_i`` once and answers, in metres, vectorised over many points:

* the clearance ``min_i dist(y, O_i)`` of points (condition (iii) for samples) and of segments
  (the samplers' line-of-sight test), exact for boxes and general polytopes;
* the distances ``dist(Ybar(y_s, alpha), O_i)`` of a homothety of eq. (5) to every obstacle;
* the separating axes of ``Ybar(y_s, alpha)`` and each obstacle, used by the exact alpha.

Sets are sized for ``d_safe = d_min + SAFETY_MARGIN``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._jit import plain
from .._typing import BoolArray, FloatArray
from ..geometry import Polytope
from ..geometry.distance import (
    box_dist,
    pad_stack,
    poly_arrays,
    segment_box_dist,
    segment_dist,
)
from ..geometry.segment_box import segments_clear_boxes
from ..geometry.sets import homothety_offsets
from ..scenes import Scene
from ._errors import PlanningError
from .lemma41 import distance_qp

__all__ = ["SAFETY_MARGIN", "SceneGeometry", "check_samples", "scene_geometry"]

#: Absolute margin (m) added to ``d_min`` when sets are built, so that independent re-checks with
#: tolerance-limited solvers still see ``dist >= d_min``.
SAFETY_MARGIN = 1e-8
#: Relative guard (x the scene extent) of the bounding-box culling of
#: :meth:`SceneGeometry.segments_clear`: an obstacle is skipped only when the box-to-box lower
#: bound clears the threshold by this much (so rounding cannot change an answer).
_CULL_GUARD = 1e-9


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
        self.ws_lohi = np.stack([self.ws_lo, self.ws_hi])  # (2, n)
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
        #: the samplers' per-scene grids (free cells, graph), by their own key (see ``astar``)
        self.grids: dict[Any, Any] = {}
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
            if P.shape[0] <= 20000:  # one chunk (e.g. Algorithm 2's candidates): no loop
                return self._box_clearance(P)
            out = np.empty(P.shape[0])
            for s in range(0, P.shape[0], 20000):
                out[s : s + 20000] = self._box_clearance(P[s : s + 20000])
            return out
        return segment_dist(P, P, self.obs).min(axis=1)

    def _box_clearance(self, P: FloatArray) -> FloatArray:
        """:meth:`clearance` of the points ``P`` to box obstacles (the per-axis gaps)."""
        q = P[:, None, :]
        gap = np.maximum(np.maximum(self.olo - q, q - self.ohi), 0.0)
        return np.sqrt((gap * gap).sum(axis=-1).min(axis=-1))  # type: ignore[no-any-return]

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

    def grid_clearance_lower_bound(self, axes: list[FloatArray]) -> FloatArray:
        """:meth:`clearance_lower_bound` of the grid ``meshgrid(*axes, indexing="ij")``, flat.

        For box obstacles the per-axis gaps depend on one coordinate only, so they are computed
        per axis value and summed by broadcasting (the same sums, in the same order, as for the
        points one by one); otherwise the points are built and passed on.
        """
        if self.n_obs == 0 or not self.obs_box:
            P = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.dim)
            return self.clearance_lower_bound(P)
        n = self.dim
        g2 = []
        for k, x in enumerate(axes):
            q = x[:, None]
            g = np.maximum(np.maximum(self.olo[:, k] - q, q - self.ohi[:, k]), 0.0)
            g2.append((g * g).reshape((1,) * k + (x.size,) + (1,) * (n - 1 - k) + (self.n_obs,)))
        tot = g2[0]
        for t in g2[1:]:
            tot = tot + t
        return np.sqrt(np.min(tot, axis=-1)).reshape(-1)

    def segments_clear(self, P0: FloatArray, P1: FloatArray, thr: FloatArray) -> BoolArray:
        """Whether each segment ``[P0_k, P1_k]`` keeps more than ``thr_k`` from every obstacle.

        The same answers as ``segment_clearance(P0, P1) > thr``, exact: an obstacle whose
        bounding box keeps more than ``thr_k`` (plus a rounding guard) from the segment's bounding
        box is skipped; the exact distance runs on the remaining segment-obstacle pairs (box
        obstacles) or segments (general obstacles) only.
        """
        out = np.ones(P0.shape[0], dtype=bool)
        if self.n_obs == 0 or P0.shape[0] == 0:
            return out
        guard = _CULL_GUARD * max(1.0, self.extent)
        if self.obs_box:  # one compiled pass: the cull, the exact distance, the first hit
            segments_clear_boxes(plain(P0), plain(P1), plain(self.olo), plain(self.ohi), plain(thr),
                                 guard, out)
            return out
        lb = box_dist(np.minimum(P0, P1)[:, None, :], np.maximum(P0, P1)[:, None, :],
                      self.olo[None], self.ohi[None])  # (k, m)
        near = ~(lb > thr[:, None] + guard)
        rows = np.flatnonzero(near.any(axis=1))
        if rows.size:
            out[rows] = self.segment_clearance(P0[rows], P1[rows]) > thr[rows]
        return out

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

    def homothety_box(self, y_s: FloatArray, alpha: float) -> tuple[FloatArray, FloatArray]:
        """Bounds ``(lo, hi)`` of ``Ybar(y_s, alpha)`` for a box workspace."""
        lohi = y_s + alpha * (self.ws_lohi - y_s)
        return lohi[0], lohi[1]

    def set_distances(self, y_s: FloatArray, alpha: float) -> FloatArray:
        """Exact ``dist(Ybar(y_s, alpha), O_i)`` for every obstacle (QP for non-boxes)."""
        if self.n_obs == 0:
            return np.zeros(0)
        if self.box_mode:
            lo, hi = self.homothety_box(y_s, alpha)
            return box_dist(lo, hi, self.olo, self.ohi)
        F, h = self.ws.A, homothety_offsets(self.ws.A, self.ws.b, y_s, alpha)
        return np.array([distance_qp(F, h, o.A, o.b)[0] for o in self.scene.obstacles], dtype=float)


def check_samples(geom: SceneGeometry, Y: FloatArray) -> None:
    """Raise :class:`PlanningError` unless every row of ``Y`` is a valid homothety center.

    A center must be a finite point of the workspace with clearance ``> d_safe`` (else problem
    (6) has no ``alpha > 0``).
    """
    if Y.ndim != 2 or Y.shape[1] != geom.dim or not np.isfinite(Y).all():
        raise PlanningError(
            f"samples must be finite points of dimension {geom.dim}, got shape {Y.shape}"
        )
    inside = geom.ws.contains(Y)
    if not inside.all():
        bad = Y[np.flatnonzero(~inside)[0]]
        raise PlanningError(f"sample {bad.tolist()} is outside the workspace; move it inside")
    c = geom.clearance_lower_bound(Y)
    ok = c > geom.d_safe
    if ok.all():
        return
    if not geom.obs_box:  # the bound is exact for boxes; re-check the rest exactly
        low = np.flatnonzero(~ok)
        c[low] = geom.clearance(Y[low])
    if not (c > geom.d_safe).all():
        i = int(np.argmin(c))
        raise clearance_error(geom, Y[i], float(c[i]))


def clearance_error(geom: SceneGeometry, y: FloatArray, c: float) -> PlanningError:
    """The error of :func:`check_samples` for the sample ``y`` with clearance ``c <= d_safe``."""
    return PlanningError(
        f"sample {y.tolist()} is {c:.6g} m from the nearest obstacle, not more than "
        f"d_min = {geom.d_min} m: problem (8) has no alpha > 0; use samples with clearance "
        "> d_min"
    )


def scene_geometry(scene: Scene) -> SceneGeometry:
    """The :class:`SceneGeometry` of ``scene`` at ``SAFETY_MARGIN``, built once per scene.

    A :class:`~safe_deepc_gym.scenes.Scene` is frozen (its polytopes and start are read-only),
    so its arrays, separating axes and sampler grids are the same for every plan of it; they
    are kept with the scene (:meth:`~safe_deepc_gym.scenes.Scene.derived`).
    """
    return scene.derived("planning.SceneGeometry", SceneGeometry)
