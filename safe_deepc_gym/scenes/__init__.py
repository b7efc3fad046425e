"""Workspaces with polytopic obstacles: the paper's scenes and a seeded random-scene generator.

A :class:`Scene` holds the workspace ``Y``, the obstacles ``O^(i)``, the start, the target set
and the safe distance ``d_min`` (m) of one motion-planning task. :func:`get_scene` returns the
paper's four scenes by name (:data:`SCENE_NAMES`, reconstructed layouts), :func:`random_scene`
draws connected random ones, and :func:`roomiest_point` finds where a scene leaves a robot the
most room.
"""

from .free_space import roomiest_point
from .named import (
    SCENE_NAMES,
    get_scene,
    mecanum_lab,
    quadcopter_walls,
    resolve_scene,
    six_obstacles,
    two_obstacles,
)
from .random_scenes import random_scene
from .scene import Scene, SceneError, clip_target

__all__ = [
    "SCENE_NAMES",
    "Scene",
    "SceneError",
    "clip_target",
    "get_scene",
    "mecanum_lab",
    "quadcopter_walls",
    "random_scene",
    "resolve_scene",
    "roomiest_point",
    "six_obstacles",
    "two_obstacles",
]
