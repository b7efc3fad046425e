"""Axis-aligned safe boxes grown face by face in closed form.

Box obstacles here, general convex ones in :mod:`.box_general`. The Euclidean distance of two
boxes is ``sqrt(sum_j gap_j^2)`` with ``gap_j`` the per-axis gap. Pushing one face of axis ``k``
keeps ``d`` (``d_min`` plus margins, m) from an obstacle iff the gap on axis ``k`` stays at least
``sqrt(d^2 - sum_{j != k} gap_j^2)``; this gives the face's limit per obstacle directly (no
bisection, no solver). A box is ``{y : [I; -I] y <= [hi; -lo]}``.

The same growth serves both phases:

* offline, :class:`BoxBuilder` builds the sets of Algorithm 2: from the cube inscribed in the
  clearance ball of the center, faces are pushed round robin with a bounded step per round and
  then without bound (one compiled call per set, :func:`_grow_round_robin`);
* online, :class:`BoxSetGrower` gives the safety filter the box around the points that must stay
  inside (the seed is their bounding box), each face pushed once as far as it can go, the faces
  facing the agent's proposal first, so that the set grows where the agent wants to go; one
  compiled call per step (:mod:`.box_kernels`), from the seed's points to the box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..._jit import jit, plain
from ..._typing import FloatArray
from ...geometry.sets import BoxSet, box_rows
from ...scenes import Scene
from .._errors import PlanningError
from ..scene_geometry import SceneGeometry
from .box_general import ConvexObstacles, cube_in_workspace, grow_box_general, slanted_rows
from .box_kernels import NOT_FINITE, face_order, first_unsafe, grow_rows, grow_seed

__all__ = ["BoxBuilder", "BoxSetGrower", "is_box_scene"]


def is_box_scene(scene: Scene) -> bool:
    """True if the workspace and every obstacle are axis-aligned boxes."""
    return scene.workspace.is_box and all(o.is_box for o in scene.obstacles)


@jit
def _face_limit(olo: FloatArray, ohi: FloatArray, lo: FloatArray, hi: FloatArray, k: int,
                side: int, d2: float) -> float:
    """How far the face ``(k, side)`` of ``[lo, hi]`` may move before an obstacle is within ``d``.

    ``olo``, ``ohi`` (m, n) are the obstacle boxes; returns ``+-inf`` when no obstacle ahead
    limits the face. Compiled: a handful of obstacles per call, where numpy's per-call overhead
    dominated (the roundings are those of the vectorised form ``sum_j gap_j^2 - gap_k^2``).
    """
    n = lo.shape[0]
    lim = math.inf if side > 0 else -math.inf
    for i in range(olo.shape[0]):
        tot = 0.0
        gk2 = 0.0
        for j in range(n):
            a = olo[i, j] - hi[j]
            b = lo[j] - ohi[i, j]
            gj = a if a >= b else b
            if gj < 0.0:
                gj = 0.0
            g2 = gj * gj
            tot = g2 if j == 0 else tot + g2
            if j == k:
                gk2 = g2
        G = tot - gk2
        if not G < d2:
            continue
        r = d2 - G
        need = math.sqrt(r if r > 0.0 else 0.0)
        if side > 0:
            if olo[i, k] >= hi[k]:
                v = olo[i, k] - need
                if v < lim:
                    lim = v
        elif ohi[i, k] <= lo[k]:
            v = ohi[i, k] + need
            if v > lim:
                lim = v
    return lim


@jit
def _grow_round_robin(olo: FloatArray, ohi: FloatArray, lo: FloatArray, hi: FloatArray,
                      ws_lo: FloatArray, ws_hi: FloatArray, deltas: FloatArray,
                      d2: float) -> None:
    """Push the faces of ``[lo, hi]`` (in place) round robin: bounded by ``deltas[r]``, then not.

    A face that reaches the workspace, or that an obstacle stops without it moving, never moves
    again: with the face itself fixed, the other faces only grow, which can only lower its limit
    (the floating-point gaps, sums and roots are monotone), so it is not evaluated again and the
    result is that of evaluating every face. (A face that did move to an obstacle's limit is
    evaluated once more: its own gap enters the rounding of the limit.) ``min``/``max`` are
    written out as Python's (the first argument unless the second is smaller/larger).
    """
    n = lo.shape[0]
    rounds = deltas.shape[0]
    m = olo.shape[0]
    done = np.zeros((n, 2), dtype=np.bool_)  # per axis: upper, lower face stopped for good
    for rnd in range(rounds + 1):
        for k in range(n):
            step = deltas[rnd, k] if rnd < rounds else math.inf
            for side in (1, -1):
                if done[k, 0 if side > 0 else 1]:
                    continue
                lim_o = _face_limit(olo, ohi, lo, hi, k, side, d2) if m else math.inf * side
                if side > 0:
                    x = hi[k] + step
                    bound = x if x < ws_hi[k] else ws_hi[k]
                    new = lim_o if lim_o < bound else bound
                    moved = new > hi[k] + 1e-12
                    if moved:
                        hi[k] = new
                    done[k, 0] = (lim_o < bound and not moved) or hi[k] >= ws_hi[k]
                else:
                    x = lo[k] - step
                    bound = x if x > ws_lo[k] else ws_lo[k]
                    new = lim_o if lim_o > bound else bound
                    moved = new < lo[k] - 1e-12
                    if moved:
                        lo[k] = new
                    done[k, 1] = (lim_o > bound and not moved) or lo[k] <= ws_lo[k]


class BoxBuilder:
    """Axis-aligned boxes inflated face by face (round robin, bounded growth per round).

    Parameters
    ----------
    geom : SceneGeometry
        A scene. Box obstacles in a box workspace get the closed-form face limits; general
        convex obstacles (rotated boxes, any polytopes) the exact closed-form limits of
        :mod:`.box_general` (the same schedule), which also keep the boxes inside a general
        convex workspace (its slanted facets bound the faces).
    rounds : int
        Rounds of bounded growth (each face moves at most ``extent / rounds`` more per round)
        before the final unbounded round.
    """

    shape = "box"

    def __init__(self, geom: SceneGeometry, rounds: int = 12) -> None:
        self.geom = geom
        self.rounds = rounds
        self._conv = ConvexObstacles(geom.obs, geom.d_safe) if not geom.box_mode else None
        # the obstacle boxes of the growth near boxes (near general obstacles: self._conv)
        self._olo, self._ohi = plain(geom.olo), plain(geom.ohi)
        # the workspace's facets that its bounding box does not give (none for a box)
        n = geom.dim
        self._ws_rows = slanted_rows(geom.ws.A, geom.ws.b)
        ext = geom.ws_hi - geom.ws_lo
        # per round, once
        self._deltas = np.array([ext / rounds * (rnd + 1) for rnd in range(rounds)]
                                ).reshape(rounds, n)
        self._ws = (geom.ws_lo.tolist(), geom.ws_hi.tolist())
        self._ws_a = (plain(geom.ws_lo), plain(geom.ws_hi))
        z = np.zeros(n)  # the compiled growth loaded now (the first of a process)
        if self._conv is not None:
            grow_box_general(self._conv, z.copy(), z.copy(), z, z, self._deltas[:0],
                             self._ws_rows)
        else:
            _grow_round_robin(self._olo, self._ohi, z.copy(), z.copy(), z, z, self._deltas[:0],
                              0.0)

    def prepare(self, samples: FloatArray) -> None:
        """Nothing to precompute (the builder protocol of :func:`~.factory.make_builder`)."""
        return None

    def first_inside(self, samples: FloatArray, tol: float) -> None:
        """Not available (each set is grown on demand): Algorithm 2 tests the samples."""
        return None

    def __call__(self, y_s: FloatArray, checked: bool = False) -> tuple[BoxSet, float]:
        """The box grown from ``y_s`` and ``alpha = NaN`` (not a homothety).

        ``checked`` (the builder protocol) changes nothing: the growth needs the clearance.
        """
        g = self.geom
        d2 = g.d_safe**2
        y = np.asarray(y_s, dtype=float).tolist()
        c_box = (float(g.clearance(y_s)[0]) if self._conv is None
                 else self._conv.clearance(y_s))
        if not c_box > g.d_safe:
            raise PlanningError(
                f"center {y} is {c_box:.6g} m from the nearest obstacle, within "
                f"d_min = {g.d_min} m; a box around it cannot keep d_min"
            )
        # start from the cube inscribed in the ball of radius clearance - d (y_s stays interior;
        # Python floats: the same IEEE operations as numpy's, elementwise)
        h0 = min(0.999 * (c_box - g.d_safe) / math.sqrt(g.dim), 0.05 * g.extent)
        h0 = cube_in_workspace(self._ws_rows, y, h0)  # and inside a general workspace
        ws_lo, ws_hi = self._ws
        lo_l = [max(v - h0, w) for v, w in zip(y, ws_lo, strict=True)]
        hi_l = [min(v + h0, w) for v, w in zip(y, ws_hi, strict=True)]
        if self._conv is not None:
            lo, hi = grow_box_general(self._conv, np.array(lo_l), np.array(hi_l), g.ws_lo,
                                      g.ws_hi, self._deltas, self._ws_rows)
        else:
            lo, hi = np.array(lo_l), np.array(hi_l)
            _grow_round_robin(self._olo, self._ohi, lo, hi, *self._ws_a, self._deltas, d2)
        if np.any(hi - lo <= 1e-12):
            raise PlanningError(f"the box grown at {y} is flat (sides {hi - lo})")
        return BoxSet(lo, hi), float("nan")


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
        if not is_box_scene(scene):
            raise PlanningError(
                f"BoxSetGrower needs a box workspace and box obstacles; scene {scene.name!r} has "
                "general polytopes: use safe_set='homothety'")
        if not np.isfinite(margin) or margin < 0:
            raise PlanningError(f"margin must be finite and >= 0, got {margin}")
        self.dim = scene.dim
        lo, hi = scene.workspace.bounds
        self.ws_lo = np.asarray(lo, dtype=np.float64) + margin
        self.ws_hi = np.asarray(hi, dtype=np.float64) - margin
        if np.any(self.ws_lo >= self.ws_hi):
            raise PlanningError(f"margin {margin} m is larger than half the workspace size")
        obs = scene.obstacles
        self.olo = np.array([o.bounds[0] for o in obs], dtype=np.float64).reshape(-1, self.dim)
        self.ohi = np.array([o.bounds[1] for o in obs], dtype=np.float64).reshape(-1, self.dim)
        self.d = float(scene.d_min) + float(margin)
        self.F = box_rows(self.dim)
        self._d2 = self.d * self.d
        self._last_unsafe = -1  # is_safe: the obstacle of the last unsafe box (-1: none)
        #: per face ``f`` (``2 k`` the upper face of axis ``k``, ``2 k + 1`` the lower) the
        #: obstacles nearest first (stable sorts) and their ``c``: the upper face's ``ol[k]``
        #: ascending, the lower face's ``-oh[k]`` ascending (the kernels' arrays)
        n_obs = self.olo.shape[0]
        self._near_c = np.zeros((2 * self.dim, n_obs))
        self._near_i = np.zeros((2 * self.dim, n_obs), dtype=np.intp)
        olo, ohi = self.olo.tolist(), self.ohi.tolist()
        for k in range(self.dim):
            for f, cs in ((2 * k, [a[k] for a in olo]), (2 * k + 1, [-b[k] for b in ohi])):
                order = sorted(range(n_obs), key=cs.__getitem__)
                self._near_i[f] = order
                self._near_c[f] = [cs[i] for i in order]
        self._no_rows = np.zeros((0, self.dim))
        self._no_direction = np.zeros(self.dim)
        #: the growth kernels' scene arguments (after the seed and the direction)
        self._scene_args = (self._near_c, self._near_i, self.olo, self.ohi, self.ws_lo,
                            self.ws_hi, self._d2)
        # the compiled loops loaded now (the first grower of a process: a fraction of a second),
        # not at a step; on a copy of the workspace's corner, which changes no state
        lo = self.ws_lo.copy()
        first_unsafe(self.olo, self.ohi, lo, lo, self.ws_lo, self.ws_hi, 0.0, -1, True)
        grow_seed(lo, lo.copy(), self._no_direction, *self._scene_args, -1)
        grow_rows(self._no_rows, 0, lo, self._no_direction, *self._scene_args, -1,
                  np.empty(2 * self.dim))

    def is_safe(self, lo: ArrayLike, hi: ArrayLike, quick: bool = False) -> bool:
        """Whether the box ``[lo, hi]`` is in the (shrunk) workspace and ``d`` from obstacles.

        ``quick``: only the workspace and the obstacle of the last unsafe box are tested (True
        then means "not shown unsafe").
        """
        i = first_unsafe(self.olo, self.ohi, plain(lo), plain(hi), self.ws_lo, self.ws_hi,
                         self._d2 - 1e-12, self._last_unsafe, quick)
        if i >= 0:
            self._last_unsafe = i
        return i == -1

    def face_order(self, direction: Sequence[float] | None) -> list[tuple[int, int]]:
        """Faces ``(axis, side)``: those facing ``direction`` first (largest component first)."""
        return [(f // 2, 1 if f % 2 == 0 else -1)
                for f in face_order(self._direction(direction), self.dim).tolist()]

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
        P = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)  # noqa: N806
        code, h = self.grow_rows(P, 1, P[0], direction)
        if code == NOT_FINITE:  # NaN/inf: numpy's propagation, as before
            lo, hi = P.min(axis=0), P.max(axis=0)
            code = grow_seed(lo, hi, self._direction(direction), *self._scene_args,
                             self._last_unsafe)
            h = np.concatenate([hi, -lo]) if code == -1 else None
            self._seen(code)
        return h

    def grow_list(self, points: ArrayLike, direction: ArrayLike | None = None
                  ) -> list[float] | None:
        """:meth:`grow` as a list of Python floats."""
        h = self.grow(points, direction)
        return None if h is None else h.tolist()

    def grow_rows(self, y: FloatArray | None, start: int, p: FloatArray,
                  direction: ArrayLike | None = None) -> tuple[int, FloatArray | None]:
        """``(code, h)``: ``h = [hi; -lo]`` of the box grown around ``p`` and ``y[start:]``.

        ``y`` (k, dim), or None: ``p`` alone. ``code`` is ``-1`` (grown), ``NOT_FINITE`` (a
        point is not finite), ``WORKSPACE`` or the obstacle that makes the seed unsafe; ``h`` is
        None unless grown. The shield's step: one compiled call
        (:func:`~.box_kernels.grow_rows`).
        """
        out = np.empty(2 * self.dim)
        code = grow_rows(self._no_rows if y is None else plain(y), start, plain(p),
                         self._direction(direction), *self._scene_args, self._last_unsafe, out)
        self._seen(code)
        return code, (out if code == -1 else None)

    def _direction(self, direction: ArrayLike | None) -> FloatArray:
        if direction is None:
            return self._no_direction
        v = plain(direction)
        return v if v.ndim == 1 else v.ravel()

    def _seen(self, code: int) -> None:
        """Keep the obstacle of an unsafe seed (tested first next time, and by ``quick``)."""
        if code >= 0:
            self._last_unsafe = code
