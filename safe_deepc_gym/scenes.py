"""Workspaces with polytopic obstacles: the paper's scenes and a seeded random-scene generator.

The paper's figures are not available, so the obstacle layouts of the named scenes are
*reconstructions* that match every number the text gives (workspace size, obstacle count and size,
start, target, safe distance) and the qualitative description (walls with small holes, blocks of
0.3 m). Coordinates are in metres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Polytope

FloatArray = NDArray[np.float64]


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

    def __getstate__(self) -> dict[str, Any]:
        return self.to_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        other = Scene.from_dict(state)
        for f in ("workspace", "obstacles", "start", "target", "d_min", "name", "_obstacle_boxes"):
            object.__setattr__(self, f, getattr(other, f))


def _box(lo: tuple[float, ...], hi: tuple[float, ...]) -> Polytope:
    return Polytope.from_bounds(lo, hi)


def six_obstacles() -> Scene:
    """Example 2.3: a planar robot among six obstacles (reconstructed layout).

    Workspace 3 m x 2.5 m; start (0.25, 0.25); target a 0.02 m square centred (2.5, 2);
    ``d_min`` = 0.02 m. The six rectangular obstacles form two staggered walls and islands so that
    the A* path winds through the workspace, as in Fig. 2.
    """
    return Scene(
        workspace=_box((0.0, 0.0), (3.0, 2.5)),
        obstacles=(
            _box((0.7, 0.0), (1.0, 1.0)),
            _box((0.7, 1.4), (1.0, 2.5)),
            _box((1.4, 0.5), (1.8, 1.6)),
            _box((1.4, 2.0), (1.8, 2.5)),
            _box((2.1, 0.8), (2.6, 1.5)),
            _box((0.1, 1.2), (0.4, 1.8)),
        ),
        start=np.array([0.25, 0.25]),
        target=Polytope.from_center_size([2.5, 2.0], 0.02),
        d_min=0.02,
        name="six_obstacles",
    )


def two_obstacles() -> Scene:
    """Sec. 6.2: the planar comparison scene with two obstacles (reconstructed layout).

    Workspace 1.5 m x 1 m; start (0.05, 0.15); target point (1.4, 0.8), represented as a 0.02 m
    square around it; ``d_min`` = 0.1 m. One obstacle rises from the floor, one hangs from the
    ceiling, so the path goes over the first and under the second.
    """
    return Scene(
        workspace=_box((0.0, 0.0), (1.5, 1.0)),
        obstacles=(
            _box((0.35, 0.0), (0.6, 0.55)),
            _box((0.95, 0.45), (1.2, 1.0)),
        ),
        start=np.array([0.05, 0.15]),
        target=Polytope.from_center_size([1.4, 0.8], 0.02),
        d_min=0.1,
        name="two_obstacles",
    )


def quadcopter_walls() -> Scene:
    """Sec. 6.1: a 10 m x 3 m x 3 m hall with two walls made of five obstacles (reconstructed).

    Start (1, 0.5, 0.5); target a 0.1 m cube centred (9, 1.5, 1.5); ``d_min`` = 0.02 m.
    Wall 1 (x in [3, 3.3] m, two blocks) leaves a 0.8 m x 0.8 m hole at the lower left corner
    (y, z in [0, 0.8]); wall 2 (x in [6, 6.3] m, three blocks) leaves a 0.8 m wide, 1.4 m high
    doorway in its middle (y in [1.1, 1.9], z in [0, 1.4]).
    """
    return Scene(
        workspace=_box((0.0, 0.0, 0.0), (10.0, 3.0, 3.0)),
        obstacles=(
            _box((3.0, 0.0, 0.8), (3.3, 3.0, 3.0)),
            _box((3.0, 0.8, 0.0), (3.3, 3.0, 0.8)),
            _box((6.0, 0.0, 1.4), (6.3, 3.0, 3.0)),
            _box((6.0, 0.0, 0.0), (6.3, 1.1, 1.4)),
            _box((6.0, 1.9, 0.0), (6.3, 3.0, 1.4)),
        ),
        start=np.array([1.0, 0.5, 0.5]),
        target=Polytope.from_center_size([9.0, 1.5, 1.5], 0.1),
        d_min=0.02,
        name="quadcopter_walls",
    )


def mecanum_lab() -> Scene:
    """Sec. 7: the 3.6 m x 1.5 m lab with five obstacles of one or two 0.3 m blocks (reconstructed).

    Start (0.1, 0.1); target a 0.036 m x 0.015 m rectangle centred (3.3, 1.2); ``d_min`` = 0.25 m
    (half the robot's length). Three two-block obstacles and two single blocks force an S-shaped
    path.
    """
    return Scene(
        workspace=_box((0.0, 0.0), (3.6, 1.5)),
        obstacles=(
            _box((0.6, 0.0), (0.9, 0.6)),
            _box((1.1, 1.2), (1.4, 1.5)),
            _box((1.5, 0.9), (1.8, 1.5)),
            _box((2.4, 0.0), (2.7, 0.6)),
            _box((3.0, 0.6), (3.3, 0.9)),
        ),
        start=np.array([0.1, 0.1]),
        target=Polytope.from_center_size([3.3, 1.2], [0.036, 0.015]),
        d_min=0.25,
        name="mecanum_lab",
    )


_NAMED: dict[str, Callable[[], Scene]] = {
    "six_obstacles": six_obstacles,
    "two_obstacles": two_obstacles,
    "quadcopter_walls": quadcopter_walls,
    "mecanum_lab": mecanum_lab,
}

#: Names accepted by :func:`get_scene`.
SCENE_NAMES: tuple[str, ...] = tuple(_NAMED)


def get_scene(name: str) -> Scene:
    """Return a named scene of the paper.

    Raises
    ------
    SceneError
        For an unknown name (the message lists the known ones).
    """
    try:
        return _NAMED[name]()
    except KeyError:
        raise SceneError(f"unknown scene {name!r}; choose one of {list(SCENE_NAMES)}") from None


def resolve_scene(scene: str | Scene) -> Scene:
    """Accept a scene name or a :class:`Scene` and return the Scene."""
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, str):
        return get_scene(scene)
    raise SceneError(f"scene must be a name or a Scene, got {type(scene).__name__}")


# ---------------------------------------------------------------------- random scenes
def _free_grid(scene: Scene, resolution: float) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    lo, hi = scene.workspace.bounds
    shape = np.maximum(np.ceil((hi - lo) / resolution).astype(int), 1)
    axes = [
        lo[i] + (np.arange(shape[i]) + 0.5) * (hi[i] - lo[i]) / shape[i] for i in range(len(lo))
    ]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    free = scene.workspace.contains(pts) & (scene.clearance_lower_bound(pts) > scene.d_min)
    return free.reshape(tuple(shape)), lo, (hi - lo) / shape


def _connected(scene: Scene, resolution: float) -> bool:
    """Grid check (face-connected cells with clearance > d_min) that start and target connect."""
    from scipy.ndimage import label

    free, lo, step = _free_grid(scene, resolution)
    shape = np.array(free.shape)

    def cell(p: FloatArray) -> tuple[int, ...]:
        return tuple(np.clip(((p - lo) / step).astype(int), 0, shape - 1).tolist())

    s, goal = cell(scene.start), cell(scene.target.center)
    if not free[goal]:
        return False
    free = free.copy()
    free[s] = True
    labels, _ = label(free)
    return bool(labels[s] == labels[goal] != 0)


def random_scene(
    seed: int | None,
    *,
    dim: int = 2,
    n_obstacles: int = 6,
    rotated: bool = False,
    size: ArrayLike | None = None,
    d_min: float | None = None,
    max_tries: int = 200,
) -> Scene:
    """A seeded random scene whose start and target are connected in the free space.

    Parameters
    ----------
    seed : int or None
        Seed of the generator; equal seeds give equal scenes.
    dim : {2, 3}
        Dimension of the workspace.
    n_obstacles : int
        Number of obstacles (>= 0).
    rotated : bool
        If True, obstacles are randomly rotated boxes (general polytopes); else axis-aligned boxes.
    size : array_like, optional
        Workspace side lengths (m); default 3 m x 2 m (x 2 m in 3-D).
    d_min : float, optional
        Safe distance (m); default 0.05 m.
    max_tries : int
        Layouts drawn before giving up.

    Raises
    ------
    SceneError
        For bad arguments, or when no connected layout was found in ``max_tries`` draws.
    """
    if dim not in (2, 3):
        raise SceneError(f"dim must be 2 or 3, got {dim}")
    if n_obstacles < 0:
        raise SceneError(f"n_obstacles must be >= 0, got {n_obstacles}")
    rng = np.random.default_rng(seed)
    ws_size = np.asarray(size if size is not None else ([3.0, 2.0] + [2.0] * (dim - 2)), float)
    if ws_size.shape != (dim,) or np.any(ws_size <= 0):
        raise SceneError(f"size must be {dim} positive lengths, got {ws_size.tolist()}")
    dm = 0.05 if d_min is None else float(d_min)
    workspace = Polytope.from_bounds(np.zeros(dim), ws_size)
    margin = 0.05 * ws_size
    resolution = float(min(ws_size.min() / 40, dm))
    resolution = max(resolution, float(ws_size.min()) / 80)
    for _ in range(max_tries):
        start = margin + rng.random(dim) * 0.15 * ws_size
        goal = ws_size - margin - rng.random(dim) * 0.15 * ws_size
        obstacles: list[Polytope] = []
        while len(obstacles) < n_obstacles:
            c = 0.2 * ws_size + rng.random(dim) * 0.6 * ws_size
            half = (0.04 + 0.12 * rng.random(dim)) * ws_size.min()
            if rotated:
                corners = np.array(np.meshgrid(*[[-1, 1]] * dim, indexing="ij")).reshape(dim, -1).T
                R = _random_rotation(rng, dim)
                obs = Polytope.from_vertices(c + (corners * half) @ R.T)
            else:
                obs = Polytope.from_bounds(c - half, c + half)
            obstacles.append(obs)
        target = Polytope.from_center_size(goal, 0.04 * ws_size.min())
        try:
            scene = Scene(workspace, tuple(obstacles), start, target, dm, name=f"random_{seed}")
        except SceneError:
            continue
        if min((o.distance_to(target) for o in obstacles), default=np.inf) < dm:
            continue
        if _connected(scene, resolution):
            return scene
    raise SceneError(
        f"no connected random scene in {max_tries} tries (dim={dim}, n_obstacles={n_obstacles}); "
        "use fewer obstacles or a larger workspace"
    )


def _random_rotation(rng: np.random.Generator, dim: int) -> FloatArray:
    if dim == 2:
        th = rng.uniform(0, np.pi)
        return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def roomiest_point(scene: Scene, n_grid: int = 60) -> FloatArray:
    """The grid point farthest from every obstacle and from the workspace boundary.

    Data are collected there, so that an excited robot has the most room around it.
    """
    lo, hi = scene.workspace.bounds
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(scene.dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
    wall = np.min(np.minimum(pts - lo, hi - pts), axis=1)
    room = np.minimum(scene.clearance(pts) - scene.d_min, wall)
    return np.asarray(pts[int(np.argmax(room))], dtype=np.float64)
