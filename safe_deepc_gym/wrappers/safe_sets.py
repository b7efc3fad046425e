"""Online convex safe sets around the current output for the DeePC safety filter.

The filter needs, at every step where it has to move, a convex set ``S`` that contains the current
position (and the rest of the previously certified predicted trajectory) and keeps ``d_min``
(plus a robustness margin) from every obstacle and ``margin`` from the workspace boundary.

:class:`BoxSetGrower` (box workspace and box obstacles, the scenes of the paper): the seed box (the
bounding box of the points that must stay inside) is grown *face by face*, each face pushed as far
as it can go in closed form: for a face of axis ``k`` the Euclidean box-box distance
``sqrt(sum_j gap_j^2)`` to an obstacle stays ``>= d`` iff the gap on axis ``k`` is at least
``sqrt(d^2 - sum_{j != k} gap_j^2)``, which gives the face's limit per obstacle directly (no
bisection, no solver). The faces are visited in the direction of the agent's proposal first, so the
set grows where the agent wants to go.

:class:`HomothetySetGrower` (any polytopic scene): the maximal homothety
``Ybar(y_t, alpha) = alpha Y + (1 - alpha) y_t`` of the workspace around the current point with
the exact ``alpha`` of :func:`safe_deepc_gym.planning.safe_set.alpha_exact` (Sec. 4.1), shrunk by
``margin``.

Every set is returned as the right-hand side ``h`` of a *fixed* matrix ``F`` (``[I; -I]`` for
boxes, the workspace's ``A`` for homotheties), so that a set switch only changes vectors of the QP.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene

FloatArray = NDArray[np.float64]

__all__ = ["BoxSetGrower", "HomothetySetGrower", "make_set_grower"]


class BoxSetGrower:
    """Grow obstacle-free boxes face by face (closed form) in a box scene.

    Parameters
    ----------
    scene : Scene
        Box workspace and box obstacles (``Polytope.is_box``).
    margin : float
        Robustness margin (m): the boxes keep ``d_min + margin`` from every obstacle and
        ``margin`` from the workspace boundary.
    """

    def __init__(self, scene: Scene, margin: float = 0.0) -> None:
        if not scene.workspace.is_box or not all(o.is_box for o in scene.obstacles):
            raise ValueError(
                f"BoxSetGrower needs a box workspace and box obstacles; scene {scene.name!r} has "
                "general polytopes: use safe_set='homothety'"
            )
        if not np.isfinite(margin) or margin < 0:
            raise ValueError(f"margin must be finite and >= 0, got {margin}")
        self.dim = scene.dim
        lo, hi = scene.workspace.bounds
        self.ws_lo = np.asarray(lo, dtype=np.float64) + margin
        self.ws_hi = np.asarray(hi, dtype=np.float64) - margin
        if np.any(self.ws_lo >= self.ws_hi):
            raise ValueError(f"margin {margin} m is larger than half the workspace size")
        obs = scene.obstacles
        self.olo = np.array([o.bounds[0] for o in obs], dtype=np.float64).reshape(-1, self.dim)
        self.ohi = np.array([o.bounds[1] for o in obs], dtype=np.float64).reshape(-1, self.dim)
        self.d = float(scene.d_min) + float(margin)
        self.F = np.vstack([np.eye(self.dim), -np.eye(self.dim)])
        self._wl, self._wh = self.ws_lo.tolist(), self.ws_hi.tolist()
        self._obs = [(a.tolist(), b.tolist()) for a, b in zip(self.olo, self.ohi, strict=True)]

    def is_safe(self, lo: Sequence[float], hi: Sequence[float]) -> bool:
        """Whether the box ``[lo, hi]`` is in the (shrunk) workspace and ``d`` from obstacles."""
        n = self.dim
        wl, wh = self._wl, self._wh
        for k in range(n):
            if lo[k] < wl[k] - 1e-12 or hi[k] > wh[k] + 1e-12:
                return False
        d2 = self.d * self.d - 1e-12
        for ol, oh in self._obs:
            g2 = 0.0
            for k in range(n):
                gk = ol[k] - hi[k]
                gk2 = lo[k] - oh[k]
                if gk2 > gk:
                    gk = gk2
                if gk > 0.0:
                    g2 += gk * gk
            if g2 < d2:
                return False
        return True

    def face_order(self, direction: Sequence[float] | None) -> list[tuple[int, int]]:
        """Faces ``(axis, side)``: those facing ``direction`` first (largest component first)."""
        n = self.dim
        v = [0.0] * n if direction is None else [float(x) for x in direction]
        axes = sorted(range(n), key=lambda k: -abs(v[k]))
        fwd = [(k, 1 if v[k] >= 0 else -1) for k in axes]
        return fwd + [(k, -s) for k, s in fwd]

    def grow(self, points: ArrayLike, direction: ArrayLike | None = None) -> FloatArray | None:
        """Maximal box (greedy per face) containing ``points``.

        Parameters
        ----------
        points : array_like, shape (k, dim) or (dim,)
            Points the box must contain (the seed is their bounding box).
        direction : array_like, optional
            Preferred growth direction (e.g. the proposed velocity).

        Returns
        -------
        ndarray or None
            ``h = [hi; -lo]`` of the box ``{y : [I; -I] y <= h}``, or ``None`` if the seed itself
            is not safe (then keep the current set).
        """
        P = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        lo = P.min(axis=0).tolist()
        hi = P.max(axis=0).tolist()
        if not self.is_safe(lo, hi):
            return None
        n = self.dim
        d2 = self.d * self.d
        dirs = None if direction is None else np.asarray(direction, dtype=np.float64).tolist()
        for k, side in self.face_order(dirs):
            lim = self._wh[k] if side > 0 else self._wl[k]
            for ol, oh in self._obs:
                r2 = 0.0
                for j in range(n):
                    if j == k:
                        continue
                    gj = ol[j] - hi[j]
                    gj2 = lo[j] - oh[j]
                    if gj2 > gj:
                        gj = gj2
                    if gj > 0.0:
                        r2 += gj * gj
                if r2 >= d2:
                    continue
                s = math.sqrt(d2 - r2)
                if side > 0:
                    if ol[k] >= hi[k] - 1e-12 and ol[k] - s < lim:
                        lim = ol[k] - s
                elif oh[k] <= lo[k] + 1e-12 and oh[k] + s > lim:
                    lim = oh[k] + s
            if side > 0:
                hi[k] = max(hi[k], lim)
            else:
                lo[k] = min(lo[k], lim)
        return np.array(hi + [-x for x in lo])


class HomothetySetGrower:
    """Maximal homothety of the workspace around a point (exact alpha), shrunk by ``margin``.

    Parameters
    ----------
    scene : Scene
        Any polytopic scene.
    margin : float
        Robustness margin (m) added to ``d_min`` and removed from every facet.
    """

    def __init__(self, scene: Scene, margin: float = 0.0) -> None:
        try:
            from safe_deepc_gym.planning.safe_set import SceneGeometry, alpha_exact
        except ImportError as e:  # pragma: no cover - planning is part of the package
            raise ValueError(
                "safe_set='homothety' needs safe_deepc_gym.planning.safe_set.alpha_exact"
            ) from e
        self._alpha_exact = alpha_exact
        self._geom = SceneGeometry(scene, margin=float(margin))
        ws = scene.workspace
        self.F = np.asarray(ws.A, dtype=np.float64)
        self._b = np.asarray(ws.b, dtype=np.float64)
        self._shrink = float(margin) * np.linalg.norm(self.F, axis=1)
        self.dim = scene.dim

    def grow(self, points: ArrayLike, direction: ArrayLike | None = None) -> FloatArray | None:
        """Homothety around the first point; ``None`` if it misses one of ``points``."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        y = P[0]
        alpha, _ = self._alpha_exact(self._geom, y)
        if not alpha > 0:
            return None
        h = alpha * self._b + (1.0 - alpha) * (self.F @ y) - self._shrink
        if np.any(P @ self.F.T > h + 1e-12):
            return None
        return h


def make_set_grower(scene: Scene, kind: str, margin: float) -> Any:
    """Set grower for ``kind`` in ``{"auto", "box", "homothety"}`` ("auto": box if possible)."""
    if kind not in ("auto", "box", "homothety"):
        raise ValueError(f"safe_set must be 'auto', 'box' or 'homothety', got {kind!r}")
    boxes = scene.workspace.is_box and all(o.is_box for o in scene.obstacles)
    if kind == "box" or (kind == "auto" and boxes):
        return BoxSetGrower(scene, margin)
    return HomothetySetGrower(scene, margin)


def set_polytope(F: FloatArray, h: FloatArray) -> Polytope:
    """The set ``{y : F y <= h}`` as a :class:`Polytope` (diagnostics, rendering)."""
    return Polytope(F, h)
