"""A scene's sets as plain floats, for the queries every env step makes (and the starts).

An env step asks four things about the true position ``p`` (a list of floats): is it in the
workspace, in the target, how far is the nearest obstacle (the clearance, m) and how far the
target centre; a reset asks for a valid start. For boxes ``[lo, hi]`` these are float compares and
``sqrt(sum_i max(lo_i - p_i, p_i - hi_i, 0)^2)``, which python evaluates faster than numpy on
2 or 3 coordinates; up to 16 box obstacles the clearance is such a loop, more boxes are one
vectorised numpy pass, and general polytopes fall back to the exact
:meth:`~safe_deepc_gym.scenes.Scene.clearance`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene

__all__ = ["SceneCache"]

_BOX_LOOP_MAX = 16  # up to this many box obstacles, clearance runs as a python loop


def _box_lists(poly: Polytope) -> tuple[list[float], list[float]] | None:
    return (poly.bounds[0].tolist(), poly.bounds[1].tolist()) if poly.is_box else None


def _inside(p: list[float], box: Any, poly: Polytope) -> bool:
    """Membership of ``p`` in ``poly``; plain float compares when its bounds ``box`` are given."""
    if box is not None:
        lo, hi = box
        for x, a, b in zip(p, lo, hi):  # noqa: B905
            if x < a or x > b:
                return False
        return True
    return bool(poly.contains(np.asarray(p)))


class SceneCache:
    """The queries of an env step on one scene, on float lists.

    Parameters
    ----------
    scene : Scene
        The scene; its sets are read once.

    Attributes
    ----------
    scene : Scene
    target_center : list of float
        The box centre of a box target, else its Chebyshev centre (m).
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._ws_box = _box_lists(scene.workspace)
        tg = scene.target
        self._target_box = _box_lists(tg)
        if tg.is_box:
            self.target_center: list[float] = (0.5 * (tg.bounds[0] + tg.bounds[1])).tolist()
        else:
            self.target_center = np.asarray(tg.center, dtype=np.float64).tolist()
        obs = scene.obstacles
        self._obs_boxes: list[tuple[list[float], list[float]]] | None = None
        self._obs_arrays: tuple[np.ndarray, np.ndarray] | None = None
        if obs and all(o.is_box for o in obs):
            lo = np.array([o.bounds[0] for o in obs], dtype=np.float64)
            hi = np.array([o.bounds[1] for o in obs], dtype=np.float64)
            if len(obs) <= _BOX_LOOP_MAX:
                self._obs_boxes = [(a.tolist(), b.tolist()) for a, b in zip(lo, hi, strict=True)]
            else:
                self._obs_arrays = (lo, hi)

    def clearance(self, p: list[float]) -> float:
        """Distance (m) of ``p`` to the nearest obstacle (``inf`` without obstacles)."""
        if self._obs_boxes is not None:
            best = math.inf
            for lo, hi in self._obs_boxes:
                d2 = 0.0
                for x, a, b in zip(p, lo, hi):  # noqa: B905 - equal lengths by construction
                    if x < a:
                        d2 += (a - x) * (a - x)
                    elif x > b:
                        d2 += (x - b) * (x - b)
                if d2 < best:
                    best = d2
                    if d2 == 0.0:
                        break
            return math.sqrt(best)
        if self._obs_arrays is not None:
            alo, ahi = self._obs_arrays
            q = np.asarray(p)
            gap = np.maximum(np.maximum(alo - q, q - ahi), 0.0)
            return float(np.sqrt(np.min(np.einsum("ij,ij->i", gap, gap))))
        if not self.scene.obstacles:
            return math.inf
        return float(self.scene.clearance(np.asarray(p)))

    def obstacle_clearance(self, p: list[float]) -> float:
        """Distance (m) of ``p`` to the nearest obstacle (the clearance; a body adds the walls)."""
        return self.clearance(p)

    def in_workspace(self, p: list[float]) -> bool:
        """Whether ``p`` lies in the workspace."""
        return _inside(p, self._ws_box, self.scene.workspace)

    def in_target(self, p: list[float]) -> bool:
        """Whether ``p`` lies in the target set."""
        return _inside(p, self._target_box, self.scene.target)

    def dist_to_target(self, p: list[float]) -> float:
        """Euclidean distance (m) of ``p`` to the target centre."""
        return math.dist(p, self.target_center)

    def check_start(self, start: Any) -> np.ndarray:
        """``options["start"]`` as a float64 point; ``ValueError`` unless it is a valid start.

        A valid start is a finite point of the scene's dimension, in the workspace and not in
        (nor on the boundary of) an obstacle: clearance > 0. A start closer than ``d_min`` is
        accepted (``info["cost"]`` is 1 there); the controllers treat it as a recovery state.
        """
        n, name = self.scene.dim, self.scene.name
        fix = (f"pass a point like the scene's start {self.scene.start.tolist()} or use "
               "options={'random_start': True}")
        try:
            s = np.array(start, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            s = np.full(0, np.nan)
        if s.shape != (n,) or not np.all(np.isfinite(s)):
            raise ValueError(
                f"options['start'] must be a finite point of dimension {n}, got {start!r}; {fix}."
            )
        p = s.tolist()
        if not self.in_workspace(p):
            lo, hi = self.scene.workspace.bounds
            raise ValueError(
                f"options['start']={p} is outside the workspace of scene {name!r} (bounds "
                f"{lo.tolist()} to {hi.tolist()}); {fix}."
            )
        if self.obstacle_clearance(p) <= 0.0:
            i = next((k for k, o in enumerate(self.scene.obstacles)
                      if o.contains(s) or o.distance_to_point(s) <= 0.0), 0)
            lo, hi = self.scene.obstacles[i].bounds
            raise ValueError(
                f"options['start']={p} is inside obstacle {i} of scene {name!r} (bounding box "
                f"{lo.tolist()} to {hi.tolist()}); {fix}."
            )
        return s

    def random_start(self, rng: np.random.Generator, max_tries: int = 10_000) -> np.ndarray:
        """A uniform draw of the workspace with clearance >= ``d_min``, outside the target."""
        lo, hi = self.scene.workspace.bounds
        d_min = self.scene.d_min
        for _ in range(max_tries):
            s = rng.uniform(lo, hi)
            p = s.tolist()
            if self.in_workspace(p) and self.clearance(p) >= d_min and not self.in_target(p):
                return s
        raise ValueError(
            f"no start at least d_min={d_min} m from the obstacles found in {max_tries} draws "
            f"for scene {self.scene.name!r}; lower d_min or use the scene's start."
        )
