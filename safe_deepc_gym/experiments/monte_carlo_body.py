"""The scenes of the Monte Carlo cells of the mecanum with its real body (``mecanum-body``).

The body is the mecanum's 0.5 m x 0.4 m box (``footprint="body"``, exact at its fixed heading,
:mod:`~safe_deepc_gym.envs.footprint`); ``d_min`` is then the body's clearance, 0.02 m (the
paper's 0.25 m stands in for the body of a point robot). The lab's start (0.1, 0.1) puts the
body through the wall, so the named scene is the lab with the start (0.3, 0.25)
(:func:`body_lab`, as in ``docs/beyond_the_paper.md``). The mecanum's random scenes put starts
and targets near the walls; :func:`body_scene` draws lab-sized scenes until one fits the body:
start and target moved into the room the body leaves, and the configuration-space scene valid.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..control.from_env import plan_env_sets
from ..envs.footprint import Footprint, footprint_scene
from ..envs.profiles import DEMO_SETTINGS
from ..planning import PlanningError
from ..scenes import Scene, SceneError, get_scene, random_scene

__all__ = ["BODY", "BODY_D_MIN", "body_lab", "body_scene"]

#: The mecanum's body (m) and the body's clearance (m) in these cells.
BODY = Footprint.box((0.5, 0.4))
BODY_D_MIN = 0.02
_ROOM = 0.03  # beyond the body's half extents, from the walls (m)
_TRIES = 50


def body_lab() -> Scene:
    """The mecanum lab with the start (0.3, 0.25) and ``d_min`` = 0.02 m of the body."""
    return dataclasses.replace(get_scene("mecanum_lab").with_start((0.3, 0.25)),
                               d_min=BODY_D_MIN)


def body_scene(i: int, rotated: bool | None = None) -> Scene:
    """Random lab scene ``i`` (3.6 m x 1.5 m, 3 obstacles) that fits the body (module doc).

    Seeds ``1000 i + k`` are drawn for ``k = 0, 1, ...`` until the body fits at the start and in
    the target and the policy's safe sets (``d_min`` + the profile's ``plan_margin``) connect
    them; even ``i`` have rotated obstacles unless ``rotated`` says otherwise.

    Raises
    ------
    ValueError
        When none of the first 50 draws fits.
    """
    rot = i % 2 == 0 if rotated is None else rotated
    half = 0.5 * np.array([0.5, 0.4])
    for k in range(_TRIES):
        sc = random_scene(1000 * i + k, rotated=rot, dim=2, size=(3.6, 1.5), d_min=0.25,
                          n_obstacles=3)
        lo, hi = sc.workspace.bounds
        box_lo, box_hi = lo + half + _ROOM, hi - half - _ROOM
        start = np.clip(sc.start, box_lo, box_hi)
        c = np.asarray(sc.target.center, dtype=np.float64)
        target = sc.target.translate(np.clip(c, box_lo, box_hi) - c)
        try:
            out = Scene(sc.workspace, sc.obstacles, start, target, BODY_D_MIN,
                        f"body_random_{i}")
            # the body must fit and get through: the policy's sets at d_min + plan_margin
            plan_env_sets(footprint_scene(out, BODY), DEMO_SETTINGS["SafeDeePC-Mecanum-v0"])
        except (SceneError, ValueError, PlanningError):
            continue
        return out
    raise ValueError(f"no random lab scene fits the mecanum body for i={i} in {_TRIES} draws")
