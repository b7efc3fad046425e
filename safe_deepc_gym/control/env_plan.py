"""The policy's safe-set plan of an env: Algorithms 1-3 for ``d_min + plan_margin``.

The planning margin keeps the sets clear of the obstacles (``d_min`` raised) and of the walls
(:func:`_inside_walls`), so that the tracker's measured output can keep its validated margin
inside every set (:mod:`~safe_deepc_gym.control.from_env` builds the tracker on this plan).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import SET_SHAPES, SafeSetPlan, is_set_shape, plan_safe_sets
from safe_deepc_gym.planning.shapes.box import is_box_scene
from safe_deepc_gym.scenes import clip_target

__all__ = ["plan_env_sets"]


def plan_env_sets(scene: Any, profile: dict[str, Any], *, seed: int = 0,
                  set_shape: str | None = None) -> SafeSetPlan:
    """Algorithms 1-3 for ``d_min + plan_margin`` with the profile's (or the given) set shape.

    A profile's box shape falls back to IRIS regions on a scene with rotated obstacles or a
    non-box workspace (an explicit ``set_shape`` is kept as given). The paper's homothetic sets
    shrink with the clearance of their centre: along a path that follows an inflated obstacle
    they were centimetres wide (135 sets on the mecanum's ``random_28``), and 1 cm noise
    stalled the tracker; an IRIS region extends along the obstacle's face.
    """
    shape = set_shape or profile.get("set_shape", "homothety")
    if set_shape is None and shape == "box" and not is_box_scene(scene):
        # the profile's boxes were tuned and measured on axis-aligned scenes; axis-aligned
        # boxes cannot follow a rotated face or a slanted wall, an IRIS region does
        shape = "iris"
    if not is_set_shape(shape):
        raise ValueError(f"set_shape must be one of {SET_SHAPES}, got {shape!r}")
    margin = float(profile.get("plan_margin", 0.0))
    if not (np.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"plan_margin must be a finite number >= 0 (m), got {margin}")
    planning_scene = scene
    if margin > 0.0:
        try:
            planning_scene = dataclasses.replace(scene, d_min=scene.d_min + margin)
        except ValueError as e:
            raise ValueError(
                f"plan_margin {margin} m is too large for scene {scene.name!r}: with d_min + "
                f"plan_margin = {scene.d_min + margin} m the scene is invalid ({e}); use a "
                "smaller plan_margin"
            ) from e
        planning_scene = _inside_walls(planning_scene, margin)
    return plan_safe_sets(planning_scene, seed=seed, set_shape=shape)


def _inside_walls(scene: Any, margin: float) -> Any:
    """``scene`` with its workspace moved in by ``margin`` (less where the start/target need it).

    The planning margin keeps the sets clear of the walls as well as of the obstacles: without
    it, Algorithms 1-3 may route the path along a wall through a corridor only millimetres wide
    (the obstacles' enlarged ``d_min`` on one side, the wall on the other), which measurement
    noise cannot track. The shift is at most the room the start and the target's corners leave;
    a target that touches a wall (a body's, clipped to its workspace) is cut to the shifted
    workspace instead, so the walls keep the margin.
    """
    ws = scene.workspace
    norms = np.linalg.norm(ws.A, axis=1)
    lo, hi = scene.target.bounds
    rooms = (ws.b[None, :] - np.vstack([scene.start, lo, hi]) @ ws.A.T) / norms[None, :]
    room = float(np.min(rooms))
    target: Polytope | None = scene.target
    if not room > 1e-9:  # a target on the wall (a body's target clipped to its workspace):
        room = float(np.min(rooms[0]))  # the start's: the walls keep the margin,
        target = clip_target(scene.target, Polytope(ws.A, ws.b - min(margin, 0.5 * room) * norms))
        if target is None or not target.chebyshev_center()[1] > 1e-6:  # the part inside
            return scene
    shift = min(margin, 0.5 * room)
    if not shift > 1e-9:
        return scene
    try:
        return dataclasses.replace(scene, workspace=Polytope(ws.A, ws.b - shift * norms),
                                   target=target)
    except ValueError:  # a degenerate workspace: the obstacles' margin alone
        return scene
