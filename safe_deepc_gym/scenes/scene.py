"""A scene: the workspace ``Y``, polytopic obstacles, a start, a target set and ``d_min``.

The safety requirement of the method is ``y_t in Y`` (eq. (3)) and ``dist(y_t, O^(i)) >= d_min``
for every obstacle ``O^(i)`` (the set distance of eq. (4)); the motion-planning task is to steer
the output from ``y_start`` into ``Ybar_target``. Coordinates are in metres. A :class:`Scene`
checks these data once and answers the clearance queries exactly (in closed form when all
obstacles are boxes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry import Polytope
from ..geometry.distance import PolyArrays, point_dist, poly_arrays

__all__ = ["Scene", "SceneError", "clip_target"]

_T = TypeVar("_T")


class SceneError(ValueError):
    """Raised for an invalid scene or an unknown scene name."""


@dataclass(frozen=True, eq=False)
class Scene:
    """A workspace ``Y``, polytopic obstacles ``O^(i)``, a start point, a target set and ``d_min``.

    Parameters
    ----------
    workspace : Polytope
        The output constraint set ``Y`` of eq. (3).
    obstacles : tuple of Polytope
        The obstacles ``O^(1), ..., O^(m)`` (may be empty).
    start : array_like
        ``y_start``; must lie in the workspace at distance ``>= d_min`` from every obstacle.
    target : Polytope
        ``Ybar_target``; must lie in the workspace and be disjoint from every obstacle.
    d_min : float
        Required safe distance (m), strictly positive.
    name : str
        Optional label.

    Raises
    ------
    SceneError
        (a ``ValueError``) naming the condition that fails and the offending values.
    """

    workspace: Polytope
    obstacles: tuple[Polytope, ...]
    start: FloatArray
    target: Polytope
    d_min: float
    name: str = ""
    _obstacle_boxes: tuple[FloatArray, FloatArray] | None = field(
        default=None, init=False, repr=False, compare=False
    )
    _obstacle_arrays: PolyArrays | None = field(
        default=None, init=False, repr=False, compare=False
    )
    _derived: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.workspace, Polytope) or not isinstance(self.target, Polytope):
            raise SceneError("workspace and target must be Polytope objects")
        obstacles = tuple(self.obstacles)
        for i, o in enumerate(obstacles):
            if not isinstance(o, Polytope):
                raise SceneError(f"obstacle {i} is a {type(o).__name__}, not a Polytope")
            if o.dim != self.workspace.dim:
                raise SceneError(
                    f"obstacle {i} is {o.dim}-D but the workspace is {self.workspace.dim}-D"
                )
        object.__setattr__(self, "obstacles", obstacles)
        start = np.array(self.start, dtype=np.float64).reshape(-1)
        start.setflags(write=False)
        object.__setattr__(self, "start", start)
        n = self.workspace.dim
        if start.shape != (n,) or not np.all(np.isfinite(start)):
            raise SceneError(f"start must be a finite point of dimension {n}, got {start.tolist()}")
        if self.target.dim != n:
            raise SceneError(f"target is {self.target.dim}-D but the workspace is {n}-D")
        d_min = float(self.d_min)
        if not np.isfinite(d_min) or d_min <= 0:
            raise SceneError(f"d_min must be finite and > 0, got {self.d_min}")
        object.__setattr__(self, "d_min", d_min)
        if not self.workspace.contains(start):
            raise SceneError(f"start {start.tolist()} is outside the workspace {self.workspace}")
        t_lo, t_hi = self.target.bounds
        if not (self.workspace.contains(t_lo) and self.workspace.contains(t_hi)):
            raise SceneError(f"target {self.target} is not inside the workspace {self.workspace}")
        for i, o in enumerate(obstacles):
            if self.target.intersects(o):
                raise SceneError(
                    f"target {self.target} intersects obstacle {i} {o}; move the target"
                )
        if all(o.is_box for o in obstacles) and obstacles:
            lo = np.array([o.bounds[0] for o in obstacles])
            hi = np.array([o.bounds[1] for o in obstacles])
            lo.setflags(write=False)
            hi.setflags(write=False)
            object.__setattr__(self, "_obstacle_boxes", (lo, hi))
        elif obstacles:  # batched exact distances (vertex enumeration once)
            object.__setattr__(self, "_obstacle_arrays", poly_arrays(list(obstacles), self.dim))
        c = self.clearance(start)
        if c < d_min:
            raise SceneError(
                f"start {start.tolist()} is {c:.4g} m from the nearest obstacle, below d_min = "
                f"{d_min} m; move the start or lower d_min"
            )

    # ------------------------------------------------------------------ queries
    @property
    def dim(self) -> int:
        """Dimension of the output space (2 or 3 for the paper's scenes)."""
        return self.workspace.dim

    def clearance(self, y: ArrayLike) -> Any:
        """Exact Euclidean distance from ``y`` (``(n,)`` or ``(k, n)``) to the nearest obstacle.

        ``inf`` when the scene has no obstacles; 0 inside an obstacle.
        """
        p = np.asarray(y, dtype=np.float64)
        if not self.obstacles:
            return float("inf") if p.ndim == 1 else np.full(p.shape[0], np.inf)
        if self._obstacle_boxes is not None:
            lo, hi = self._obstacle_boxes
            q = p[..., None, :]
            gap = np.maximum(np.maximum(lo - q, q - hi), 0.0)
            d = np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))
            return float(d) if p.ndim == 1 else d
        if self._obstacle_arrays is not None:
            d = point_dist(np.atleast_2d(p), self._obstacle_arrays).min(axis=1)
            return float(d[0]) if p.ndim == 1 else d
        d = np.min([o.distance_to_point(p) for o in self.obstacles], axis=0)
        return float(d) if p.ndim == 1 else d

    def clearance_lower_bound(self, y: ArrayLike) -> Any:
        """Vectorised lower bound of :meth:`clearance` (exact for boxes near a facet)."""
        p = np.asarray(y, dtype=np.float64)
        if not self.obstacles:
            return float("inf") if p.ndim == 1 else np.full(p.shape[0], np.inf)
        if self._obstacle_boxes is not None:
            return self.clearance(p)
        d = np.min([o.signed_distance_lower_bound(p) for o in self.obstacles], axis=0)
        d = np.maximum(d, 0.0)
        return float(d) if p.ndim == 1 else d

    def in_workspace(self, y: ArrayLike, tol: float = 1e-9) -> Any:
        """Membership in the workspace."""
        return self.workspace.contains(y, tol)

    def in_target(self, y: ArrayLike, tol: float = 1e-9) -> Any:
        """Membership in the target set."""
        return self.target.contains(y, tol)

    def is_safe(self, y: ArrayLike) -> Any:
        """In the workspace and at least ``d_min`` from every obstacle."""
        p = np.asarray(y, dtype=np.float64)
        return self.in_workspace(p) & (self.clearance(p) >= self.d_min - 1e-12)

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe representation."""
        return {
            "name": self.name,
            "workspace": self.workspace.to_dict(),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "start": self.start.tolist(),
            "target": self.target.to_dict(),
            "d_min": self.d_min,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """Inverse of :meth:`to_dict`."""
        missing = {"workspace", "obstacles", "start", "target", "d_min"} - set(d)
        if missing:
            raise SceneError(f"scene dict lacks keys {sorted(missing)}")
        return cls(
            workspace=Polytope.from_dict(d["workspace"]),
            obstacles=tuple(Polytope.from_dict(o) for o in d["obstacles"]),
            start=np.asarray(d["start"], dtype=np.float64),
            target=Polytope.from_dict(d["target"]),
            d_min=float(d["d_min"]),
            name=str(d.get("name", "")),
        )

    def with_start(self, start: ArrayLike) -> Scene:
        """A copy with another start point (validated)."""
        return Scene(
            self.workspace, self.obstacles, np.asarray(start), self.target, self.d_min, self.name
        )

    def derived(self, key: str, build: Callable[[Scene], _T]) -> _T:
        """A value computed from this scene once: ``build(self)`` the first time, then the same.

        The scene is immutable (frozen fields, read-only arrays), so what other layers compute
        from it alone (e.g. the planner's per-scene arrays, under the key ``key``) can be kept
        with it; it is not pickled. A ``build`` that raises keeps nothing (it runs again).
        """
        if key not in self._derived:
            self._derived[key] = build(self)
        return self._derived[key]  # type: ignore[no-any-return]

    def __getstate__(self) -> dict[str, Any]:
        return self.to_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        other = Scene.from_dict(state)
        for f in ("workspace", "obstacles", "start", "target", "d_min", "name", "_obstacle_boxes",
                  "_obstacle_arrays", "_derived"):
            object.__setattr__(self, f, getattr(other, f))


def clip_target(target: Polytope, workspace: Polytope) -> Polytope | None:
    """``target`` cut to ``workspace``: itself when it lies inside, None when they do not meet.

    A body's target clipped to the centres that keep ``d_min`` from the walls
    (:func:`~safe_deepc_gym.envs.footprint.footprint_scene`), and a planning target clipped to
    the workspace moved in by the planning margin.
    """
    lo, hi = target.bounds
    if workspace.contains(lo) and workspace.contains(hi):
        return target
    try:
        return target.intersection(workspace)
    except ValueError:  # GeometryError: they do not intersect
        return None
