"""The paper's scenes by name.

The paper's figures are not available, so the obstacle layouts are *reconstructions* that match
every number the text gives (workspace size, obstacle count and size, start, target, safe
distance) and the qualitative description (walls with small holes, blocks of 0.3 m). All four
are boxes ``[0, size]`` with box obstacles; coordinates in metres.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..geometry import Polytope
from .scene import Scene, SceneError

__all__ = ["SCENE_NAMES", "get_scene", "mecanum_lab", "quadcopter_walls", "resolve_scene",
           "six_obstacles", "two_obstacles"]

Point = tuple[float, ...]


def _box_scene(name: str, size: Point, obstacles: Sequence[tuple[Point, Point]], start: Point,
               target: tuple[Point, float | Point], d_min: float) -> Scene:
    """The scene in ``[0, size]`` with box obstacles ``(lo, hi)`` and a box target ``(c, size)``."""
    return Scene(
        workspace=Polytope.from_bounds((0.0,) * len(size), size),
        obstacles=tuple(Polytope.from_bounds(lo, hi) for lo, hi in obstacles),
        start=np.array(start),
        target=Polytope.from_center_size(target[0], target[1]),
        d_min=d_min,
        name=name,
    )


def six_obstacles() -> Scene:
    """Example 2.3: a planar robot among six obstacles (reconstructed layout).

    Workspace 3 m x 2.5 m; start (0.25, 0.25); target a 0.02 m square centred (2.5, 2);
    ``d_min`` = 0.02 m. The six rectangular obstacles form two staggered walls and islands so that
    the A* path winds through the workspace, as in Fig. 2.
    """
    return _box_scene(
        "six_obstacles", (3.0, 2.5),
        [((0.7, 0.0), (1.0, 1.0)), ((0.7, 1.4), (1.0, 2.5)), ((1.4, 0.5), (1.8, 1.6)),
         ((1.4, 2.0), (1.8, 2.5)), ((2.1, 0.8), (2.6, 1.5)), ((0.1, 1.2), (0.4, 1.8))],
        start=(0.25, 0.25), target=((2.5, 2.0), 0.02), d_min=0.02,
    )


def two_obstacles() -> Scene:
    """Sec. 6.2: the planar comparison scene with two obstacles (reconstructed layout).

    Workspace 1.5 m x 1 m; start (0.05, 0.15); target point (1.4, 0.8), represented as a 0.02 m
    square around it; ``d_min`` = 0.1 m. One obstacle rises from the floor, one hangs from the
    ceiling, so the path goes over the first and under the second.
    """
    return _box_scene(
        "two_obstacles", (1.5, 1.0),
        [((0.35, 0.0), (0.6, 0.55)), ((0.95, 0.45), (1.2, 1.0))],
        start=(0.05, 0.15), target=((1.4, 0.8), 0.02), d_min=0.1,
    )


def quadcopter_walls() -> Scene:
    """Sec. 6.1: a 10 m x 3 m x 3 m hall with two walls made of five obstacles (reconstructed).

    Start (1, 0.5, 0.5); target a 0.1 m cube centred (9, 1.5, 1.5); ``d_min`` = 0.02 m.
    Wall 1 (x in [3, 3.3] m, two blocks) leaves a 0.8 m x 0.8 m hole at the lower left corner
    (y, z in [0, 0.8]); wall 2 (x in [6, 6.3] m, three blocks) leaves a 0.8 m wide, 1.4 m high
    doorway in its middle (y in [1.1, 1.9], z in [0, 1.4]).
    """
    return _box_scene(
        "quadcopter_walls", (10.0, 3.0, 3.0),
        [((3.0, 0.0, 0.8), (3.3, 3.0, 3.0)), ((3.0, 0.8, 0.0), (3.3, 3.0, 0.8)),
         ((6.0, 0.0, 1.4), (6.3, 3.0, 3.0)), ((6.0, 0.0, 0.0), (6.3, 1.1, 1.4)),
         ((6.0, 1.9, 0.0), (6.3, 3.0, 1.4))],
        start=(1.0, 0.5, 0.5), target=((9.0, 1.5, 1.5), 0.1), d_min=0.02,
    )


def mecanum_lab() -> Scene:
    """Sec. 7: the 3.6 m x 1.5 m lab with five obstacles of one or two 0.3 m blocks (reconstructed).

    Start (0.1, 0.1); target a 0.036 m x 0.015 m rectangle centred (3.3, 1.2); ``d_min`` = 0.25 m
    (half the robot's length). Three two-block obstacles and two single blocks force an S-shaped
    path.
    """
    return _box_scene(
        "mecanum_lab", (3.6, 1.5),
        [((0.6, 0.0), (0.9, 0.6)), ((1.1, 1.2), (1.4, 1.5)), ((1.5, 0.9), (1.8, 1.5)),
         ((2.4, 0.0), (2.7, 0.6)), ((3.0, 0.6), (3.3, 0.9))],
        start=(0.1, 0.1), target=((3.3, 1.2), (0.036, 0.015)), d_min=0.25,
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
