"""The safety filter's active safe set and where its next one comes from.

Every set is ``S = {y_pos : F y_pos <= h}`` with the fixed ``F`` of the scene's grower
(:mod:`safe_deepc_gym.wrappers.safe_sets`), so a set change only changes the QP's bounds. The
sets keep ``d_min + margin`` from every obstacle and ``margin`` from the workspace boundary.

* First set of an episode: grown around the current position ``p`` (a grower's
  ``PlanningError`` means no set). If ``p`` lies in the margin band (clearance in
  ``[d_min, d_min + margin)``), no such set exists; the first set is then grown with the
  margin reduced to half of the room ``p`` leaves (``0.5 min(clearance - d_min, wall
  distance, margin)``), and its soft-margin slack shrinks accordingly; of the boxes grown
  with each axis first the roomiest is kept. Without even that set (or with one thinner than
  a quarter of the margin) the filter applies its recovery input
  (:mod:`~safe_deepc_gym.wrappers.filter_recovery`). Once the robot has the full margin again
  the band set is replaced by a full-margin set (``stats["band_exits"]``).
* Later sets: grown around ``p`` and the rest of the certified plan (their bounding box), faces
  facing the proposal first. A grown set contains the remaining certified trajectory, so the
  filter QP is feasible in it whenever it is in the active set (recursive feasibility).

Switches are counted in ``stats["set_switches"]``, band starts in ``stats["band_start_sets"]``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_qp import slack_bound
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.geometry.normal_form import box_bounds
from safe_deepc_gym.planning import PlanningError
from safe_deepc_gym.planning.shapes.box_kernels import NOT_FINITE
from safe_deepc_gym.scenes import Scene
from safe_deepc_gym.wrappers.safe_sets import BoxSetGrower, make_set_grower

__all__ = ["FilterSets", "SceneWatch", "scene_key"]

#: A band set whose inradius is below this fraction of the margin is not used (the robot would
#: be pinned in it, e.g. a homothety of a long workspace wedged against a rotated obstacle): the
#: recovery input moves the robot away instead, and the next step tries a set again.
_MIN_BAND_INRADIUS = 0.25


class FilterSets:
    """The filter's active safe set ``h``, its first set per episode, grown sets and switches.

    Parameters
    ----------
    scene : Scene
        Obstacles, workspace and ``d_min``.
    kind : {"auto", "box", "homothety"}
        Set construction (:func:`~safe_deepc_gym.wrappers.safe_sets.make_set_grower`).
    margin : float
        Robustness margin (m).
    stats : dict
        The filter's counters (``set_switches`` and ``band_start_sets`` are incremented here).
    """

    def __init__(self, scene: Any, kind: str, margin: float, stats: dict[str, int]) -> None:
        self.kind, self.margin, self.stats = kind, float(margin), stats
        self.scene = scene
        self.grower = make_set_grower(scene, kind, self.margin)
        #: Facet normals ``F`` of the sets the filter QP was built for.
        self.F: FloatArray = np.asarray(self.grower.F, dtype=np.float64)
        #: Whether the sets are axis-aligned boxes: the box grower's, or the homotheties of a
        #: box workspace (around any obstacles, rotated ones included). The soft margin applies
        #: only to boxes: widening every facet by ``s`` keeps a box inside its
        #: ``s sqrt(n_pos)``-neighbourhood (the corners move furthest), whatever the obstacles;
        #: a general polytope's vertices move much further.
        self.is_box = isinstance(self.grower, BoxSetGrower) or box_bounds(
            self.F, np.zeros(len(self.F))) is not None
        self.reset()

    def reset(self) -> None:
        """No active set (a new episode)."""
        self.h: FloatArray | None = None
        self._h_list: list[float] = []  # self.h as Python floats
        self.set_id = -1
        self._band_h: FloatArray | None = None
        self._band_slack = 0.0
        self._band_margin = 0.0
        self._memo_key: tuple[Any, ...] | None = None  # the last growth (grow)
        self._memo_grower: Any = None
        self._memo_h: FloatArray | None = None
        self._no_box = False  # the last growth found none (excludes is worth trying)

    def set_scene(self, scene: Any) -> None:
        """Grow the next sets in ``scene`` (a reset with a new scene)."""
        if scene is not self.scene:
            self.scene = scene
            self.grower = make_set_grower(scene, self.kind, self.margin)

    @property
    def polytope(self) -> Polytope | None:
        """The active set as a :class:`Polytope` (``None`` before the first one)."""
        return None if self.h is None else Polytope(self.F, self.h)

    @property
    def in_band_set(self) -> bool:
        """Whether the active set is the band set of an episode that started in the band."""
        return self.h is not None and self.h is self._band_h

    @property
    def band_inner(self) -> FloatArray | None:
        """The band set shrunk by the margin it lacks: its points have the full margin."""
        if self._band_h is None:
            return None
        norms = np.linalg.norm(self.F, axis=1)
        return self._band_h - (self.margin - self._band_margin) * norms  # type: ignore[no-any-return]

    def slack_max(self, h: FloatArray) -> float | None:
        """Soft-margin slack bound of ``h``: the band set's own, else None (the default)."""
        return self._band_slack if h is self._band_h else None

    def switch(self, h: FloatArray) -> None:
        """Make ``h`` the active set (read-only from now on: kept by the certificate's caches)."""
        h.flags.writeable = False  # fixed_or_none: the QP and certificate caches of h stay valid
        self.h, self.set_id = h, self.set_id + 1
        self._h_list = h.tolist()  # grow()'s comparison
        self.stats["set_switches"] += 1

    def start(self, p: FloatArray, u_p: FloatArray, soft: bool) -> None:
        """Switch to a first set around ``p`` (none if even a band set fails).

        ``soft``: the filter QP has a soft-margin slack (a band set gets its own bound).
        """
        h0 = _grow(self.grower, p, u_p)
        if h0 is None:
            # the output starts inside the margin band (clearance in [d_min, d_min + margin)):
            # a first set with the margin only where there is room for it
            h0 = self._first_set_in_band(p, u_p, soft)
        if h0 is not None:
            self.switch(h0)

    def grow(self, points: FloatArray, u_p: FloatArray) -> FloatArray | None:
        """A set around ``points`` (towards ``u_p``); None if none or the same as the active.

        A robot that has not moved (same points, same proposal: pinned at a wall, stopped) gets
        the set grown for them the step before without a new growth (a grower is a function
        of its arguments). A set the same as the active one makes none (:meth:`_grown`).
        """
        key = (points.shape, points.tobytes(), u_p.tobytes())
        if key == self._memo_key and self._memo_grower is self.grower:
            h_new = self._memo_h
        else:
            h_new = _grow(self.grower, points, u_p)
            self._memo_key, self._memo_grower = key, self.grower
            self._memo_h = h_new  # a new array of the grower's (_grown hands out a copy)
        return self._grown(h_new)

    def grow_tail(self, y: FloatArray | None, start: int, p: FloatArray, u_p: FloatArray
                  ) -> tuple[bool, FloatArray | None]:
        """``(finite, set)``: the box grower's set around ``p`` and ``y[start:]`` (:meth:`grow`).

        One compiled call (``BoxSetGrower.grow_rows``), without the memo (it costs about what
        the growth does). ``finite`` False: a point is not finite, and no set was grown (the
        caller grows one from the points with :meth:`grow`).
        """
        code, h_new = self.grower.grow_rows(y, start, p, u_p)
        if code == NOT_FINITE:
            return False, None
        return True, self._grown(h_new, fresh=True)

    @property
    def box_grower(self) -> bool:
        """Whether the grower is the box grower (:meth:`grow_tail` applies)."""
        return type(self.grower) is BoxSetGrower

    def _grown(self, h_new: FloatArray | None, fresh: bool = False) -> FloatArray | None:
        """A grown set as a new array, or None (no set, or the same as the active).

        ``fresh``: ``h_new`` is a float64 array of the caller's own, handed out as it is.
        """
        self._no_box = h_new is None
        if h_new is None or not (
                self.h is None or _differs(h_new, self._h_list, 1e-9)):  # equal: no difference
            return None
        return h_new if fresh else np.array(h_new, dtype=np.float64)  # (a memo hit's: a copy)

    def excludes(self, p: FloatArray) -> bool:
        """Whether no set grown around points that include ``p`` exists (:meth:`grow`: None).

        The box grower's quick test of the point ``p`` alone (the workspace and the obstacle of
        the last unsafe box): a box around more points is no further from any obstacle or
        wall, per axis and in floating point (the other points are a certified plan's, finite).
        False: not shown (other growers: always). Tried only after a growth that found no box:
        a noisy output often lies in the margin band next to the same obstacle for many steps.
        """
        if not self._no_box or not self.box_grower:
            return False
        return not self.grower.is_safe(p, p, quick=True)

    def leave_band(self, p: FloatArray, u_p: FloatArray) -> None:
        """Replace the band set by a full-margin set once ``p`` has the full margin again.

        The set is grown around ``p`` alone, else it is the band set's full-margin part
        (:attr:`band_inner`) when that contains ``p``; otherwise the band set stays. Counted in
        ``stats["band_exits"]``. Without this the band set, whose plans may run in the band,
        would let an agent drive the robot back to within a few mm of ``d_min``.
        """
        h = _grow(self.grower, p, u_p)
        inner = self.band_inner
        if h is None and inner is not None and bool(np.all(self.F @ p <= inner + 1e-12)):
            h = np.array(inner, dtype=np.float64)
        if h is not None:
            self.switch(h)
            self.stats["band_exits"] = self.stats.get("band_exits", 0) + 1

    def _first_set_in_band(self, p: FloatArray, u_p: FloatArray, soft: bool
                           ) -> FloatArray | None:
        """A first safe set when ``p`` is closer than ``d_min + margin`` to an obstacle/wall.

        Grown with the margin reduced to half of the room ``p`` leaves (its clearance beyond
        ``d_min`` and its distance to the workspace boundary); the set is kept until the robot
        has moved away and a set with the full margin can be grown. ``None`` if ``p`` itself is
        closer than ``d_min`` (then the stop input is applied, counted).
        """
        sc = self.scene
        ws = sc.workspace
        norms = np.linalg.norm(ws.A, axis=1)
        wall = float(np.min((ws.b - ws.A @ p) / norms))
        obstacle_room = float(sc.clearance(p)) - sc.d_min
        room = min(obstacle_room, wall)
        if not room > 1e-9:
            return None
        band_margin = 0.5 * min(room, self.margin)
        grower_scene, grower_margin = sc, band_margin
        if obstacle_room > self.margin:
            # only the wall is in the band: the obstacles keep the full margin (a workspace
            # moved out by ``margin - band_margin`` leaves the band margin to the wall)
            try:
                grower_scene = dataclasses.replace(sc, workspace=Polytope(
                    ws.A, ws.b + (self.margin - band_margin) * norms))
                grower_margin = self.margin
            except ValueError:
                grower_scene = sc
        h = _grow_roomiest(make_set_grower(grower_scene, self.kind, grower_margin), p, u_p)
        if h is None or _inradius(self.F, h) < _MIN_BAND_INRADIUS * self.margin:
            return None  # no set, or one too thin to regain room in: the recovery input
        self.stats["band_start_sets"] += 1
        h = np.asarray(h, dtype=np.float64)
        self._band_h, self._band_margin = h, band_margin
        self._band_slack = slack_bound(band_margin, p.size) if soft else 0.0
        return h


def _differs(a: FloatArray | list[float], b: list[float], tol: float) -> bool:
    """``np.max(np.abs(a - b)) > tol`` of two short vectors (Python floats).

    As there, a NaN difference is the maximum and fails the comparison: False.
    """
    al = a if isinstance(a, list) else a.tolist()
    if len(al) != len(b):
        raise ValueError(f"vectors of {len(al)} and {len(b)} entries")
    big = False
    for x, y in zip(al, b, strict=True):
        e = abs(x - y)
        if not e <= tol:  # beyond tol, or NaN (then the answer whatever the others)
            if e != e:
                return False
            big = True
    return big


def _grow_roomiest(grower: Any, p: FloatArray, u_p: FloatArray) -> FloatArray | None:
    """The band set that leaves ``p`` the most room (the proposal's face order first).

    A box grown greedily towards the proposal can be flat where a corner of an obstacle meets
    a wall (one face grown to the obstacle blocks the other axis), pinning the robot in the
    band; the box grower is tried with every axis first and the box with the largest
    inradius (half its smallest width; ties: the proposal's) is kept, so the band recovery has
    room to regain the margin.
    """
    h = _grow(grower, p, u_p)
    if not isinstance(grower, BoxSetGrower):
        return h
    F = np.asarray(grower.F, dtype=np.float64)  # noqa: N806
    best, best_room = h, -np.inf if h is None else _inradius(F, h)
    for k in range(p.size):
        e = np.zeros(p.size)
        e[k] = 1.0 if u_p.size != p.size or u_p[k] >= 0 else -1.0
        h_k = _grow(grower, p, e)
        if h_k is not None and _inradius(F, h_k) > best_room + 1e-9:
            best, best_room = h_k, _inradius(F, h_k)
    return best


def _inradius(F: FloatArray, h: FloatArray) -> float:  # noqa: N803
    """Half the smallest width (m) of the box ``F y <= h`` (``inf`` for a set not a box)."""
    lohi = box_bounds(F, h)
    return math.inf if lohi is None else 0.5 * float(np.min(lohi[1] - lohi[0]))


def _grow(grower: Any, points: FloatArray, u_p: FloatArray) -> FloatArray | None:
    """``grower.grow``; None where no set exists (a grower raises PlanningError in the band)."""
    try:
        h = grower.grow(points, u_p)
    except PlanningError:  # the output is within d_min + margin of an obstacle
        return None
    return None if h is None else np.asarray(h, dtype=np.float64)


def scene_key(scene: Any) -> tuple[int, ...]:
    """Identity of a scene's workspace and obstacles (a rebuilt but equal scene keeps it)."""
    obs = getattr(scene, "obstacles", None)
    if obs is None:
        return (id(scene),)
    return (id(getattr(scene, "workspace", None)), *(id(o) for o in obs))


class SceneWatch:
    """Whether an env's scene changed (:func:`scene_key`) since :meth:`reset`.

    A frozen :class:`~safe_deepc_gym.scenes.Scene` seen before is the same scene without
    its key being rebuilt (its workspace and obstacle tuple cannot change).
    """

    def __init__(self, scene: Any) -> None:
        self.reset(scene)

    def reset(self, scene: Any) -> None:
        """Compare with ``scene`` from now on."""
        self._obj, self._key = scene, scene_key(scene)

    def changed(self, scene: Any) -> bool:
        """Whether ``scene`` has another key than the one of the last :meth:`reset`."""
        if scene is self._obj and type(scene) is Scene:
            return False
        if scene_key(scene) != self._key:
            return True
        self._obj = scene  # the same key: a rebuilt but equal scene
        return False
