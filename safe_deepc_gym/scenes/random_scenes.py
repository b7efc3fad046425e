"""Seeded random scenes whose start and target are connected in the free space.

A random scene has a box workspace ``[0, size]`` (default 3 m x 2 m, x 2 m in 3-D), the start
in the lower corner region and a small cubic target in the upper one, and ``n_obstacles``
boxes (optionally randomly rotated, then general polytopes) of half-width 4-16 % of the
smallest side in the middle 60 %. Layouts are drawn until one is a valid :class:`Scene`, keeps
the target ``d_min`` from every obstacle and connects start and target on the free-space grid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry import Polytope
from .free_space import connected
from .scene import Scene, SceneError

__all__ = ["random_scene"]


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
        if connected(scene, resolution):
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


