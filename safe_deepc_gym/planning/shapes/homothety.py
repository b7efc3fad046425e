"""The paper's safe sets: the largest homothety of the workspace around a center (eq. (5)).

``Ybar(y_s, alpha) = alpha Y + (1 - alpha) y_s = {y : F y <= alpha f + (1 - alpha) F y_s}`` for
the workspace ``Y = {F y <= f}``, with ``alpha*`` of problem (6): the largest ``alpha`` in
``[0, 1]`` keeping ``d_min`` from every obstacle (exact, :func:`~..alpha.alpha_exact`, or by
Algorithm 1, :func:`~..bisection.alpha_bisection`).

The same set serves both phases:

* offline, :class:`HomothetyBuilder` builds the sets of Algorithm 2 around the samples;
* online, :class:`HomothetySetGrower` gives the safety filter the homothety around the current
  output (any polytopic scene), every facet moved in by a robustness margin (m). It is returned
  as the offsets ``h`` of the fixed matrix ``F``, so a set switch only changes vectors of the QP.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._typing import FloatArray
from ...geometry import Polytope
from ...geometry.normal_form import earliest_inside
from ...geometry.sets import BoxSet, homothety_offsets
from ...scenes import Scene
from .._errors import PlanningError
from ..alpha import alpha_exact, alpha_exact_batch
from ..bisection import alpha_bisection
from ..scene_geometry import SceneGeometry

__all__ = ["HomothetyBuilder", "HomothetySetGrower"]


class HomothetyBuilder:
    """The sets ``Ybar(y_s, alpha*)`` of Algorithm 2; alphas of known samples come in one batch.

    Parameters
    ----------
    geom : SceneGeometry
        The scene's arrays.
    method : {"exact", "bisection"}
        ``alpha*`` without bisection or by Algorithm 1.
    eps : float
        Tolerance of Algorithm 1.
    """

    shape = "homothety"

    def __init__(
        self,
        geom: SceneGeometry,
        method: Literal["exact", "bisection"] = "exact",
        eps: float = 1e-3,
    ) -> None:
        if method not in ("exact", "bisection"):
            raise PlanningError(f"method must be 'exact' or 'bisection', got {method!r}")
        self.geom = geom
        self.method = method
        self.eps = eps
        self._cache: dict[bytes, float] = {}
        self._prepared: tuple[FloatArray, FloatArray] | None = None
        self._rows: dict[bytes, int] = {}  # a prepared sample's row, by its ``tobytes()`` key
        self._boxes: FloatArray | None = None  # (N, 2, n) their sets' bounds (first_inside)

    def prepare(self, samples: FloatArray) -> None:
        """Compute the alphas of all samples at once (exact method only)."""
        if self.method == "exact" and samples.shape[0]:
            a, _ = alpha_exact_batch(self.geom, samples)
            raw = np.ascontiguousarray(samples, dtype=np.float64).tobytes()
            rb = len(raw) // samples.shape[0]  # the bytes of one row: its ``tobytes()`` key
            keys = [raw[i : i + rb] for i in range(0, len(raw), rb)]
            self._cache.update(zip(keys, a.tolist(), strict=True))
            self._rows = {k: i for i, k in enumerate(keys)}
            self._prepared = (samples.copy(), a)
            self._boxes = None

    def first_inside(self, samples: FloatArray, tol: float, block: int = 256
                     ) -> NDArray[np.int64] | None:
        """Per sample as a center: the earliest sample in its set with slack ``tol`` (-1: none).

        Algorithm 2's search for the next center, for every set it can build around a sample
        at once (box workspace and the samples given to :meth:`prepare`; else ``None``). The
        boxes and the membership tests are those of :meth:`__call__` and ``BoxSet.contains``.
        """
        if self._prepared is None or not self.geom.ws_box:
            return None
        Y, a = self._prepared
        if Y.shape != samples.shape or not np.array_equal(Y, samples):
            return None
        W = self.geom.ws_lohi
        boxes = np.empty((Y.shape[0], 2, Y.shape[1]))
        for s in range(0, Y.shape[0], block):
            y = Y[s : s + block, None, :]
            boxes[s : s + block] = y + a[s : s + block, None, None] * (W - y)  # homothety_box
        self._boxes = boxes  # the sets of __call__ around these samples, built here once
        return earliest_inside(Y, boxes[:, 0], boxes[:, 1], tol)

    def alpha(self, y_s: FloatArray, checked: bool = False) -> float:
        """``alpha*`` at ``y_s`` (cached); ``checked``: ``y_s`` is a validated center."""
        key = y_s.tobytes()
        if key not in self._cache:
            if self.method == "exact":
                self._cache[key] = alpha_exact(self.geom, y_s, checked=checked)[0]
            else:
                self._cache[key] = alpha_bisection(self.geom, y_s, self.eps)
        return self._cache[key]

    def __call__(self, y_s: FloatArray, checked: bool = False) -> tuple[Polytope | BoxSet, float]:
        """``(Ybar(y_s, alpha*), alpha*)``; a light :class:`BoxSet` for a box workspace.

        ``checked``: ``y_s`` is known to be a valid center (finite, in the workspace, clearance
        ``> d_safe``), e.g. a sample Algorithm 2 interpolated inside one of these sets.
        """
        boxes = self._boxes
        if boxes is not None:  # a prepared sample: its alpha and first_inside's box
            key = y_s.tobytes()
            i = self._rows.get(key)
            if i is not None:
                a = self._cache[key]
                if not a > 0:
                    raise PlanningError(f"alpha = {a} at y_s = {y_s.tolist()}: the set is a point")
                return BoxSet(boxes[i, 0], boxes[i, 1]), a
        a = self.alpha(y_s, checked)
        if not a > 0:
            raise PlanningError(f"alpha = {a} at y_s = {y_s.tolist()}: the set is a point")
        g = self.geom
        if g.ws_box:
            return BoxSet(*g.homothety_box(y_s, a)), a
        return g.homothety(y_s, a), a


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
        self._geom = SceneGeometry(scene, margin=float(margin))
        ws = scene.workspace
        self.F = np.asarray(ws.A, dtype=np.float64)
        self._b = np.asarray(ws.b, dtype=np.float64)
        self._shrink = float(margin) * np.linalg.norm(self.F, axis=1)
        self._cap = self._b - self._shrink  # every facet moved in by the margin
        self.dim = scene.dim

    def grow(self, points: ArrayLike, direction: ArrayLike | None = None) -> FloatArray | None:
        """Homothety around the first point; ``None`` if it misses one of ``points``.

        Parameters
        ----------
        points : array_like, shape (k, dim) or (dim,)
            The current output first, then the points the set must also contain.
        direction : array_like, optional
            Unused (the homothety has no preferred direction); accepted for the grower protocol.

        Returns
        -------
        ndarray or None
            ``h`` of the set ``{y : F y <= h}``, or ``None`` (keep the current set).
        """
        P = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        y = P[0]
        alpha, _ = alpha_exact(self._geom, y, quick=True)  # in the band: PlanningError
        if not alpha > 0:
            return None
        # the margin from the workspace boundary: a facet of the homothety lies
        # (1 - alpha) (b_i - F_i y) inside the wall already, so only what is missing of the
        # margin is removed (shrinking every facet by the margin can exclude y itself)
        h = np.minimum(homothety_offsets(self.F, self._b, y, alpha), self._cap)
        if np.any(P @ self.F.T > h + 1e-12):
            return None
        return h
