"""The policy's plan of an env: the planning margin keeps the sets off the walls too."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.control.env_plan import plan_env_sets
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene


def _scene(target_top: float) -> Scene:
    """A 3 m x 1.5 m room, one box obstacle, the target's top face at ``target_top``."""
    block = Polytope.from_bounds([1.2, 0], [1.6, 0.9])
    target = Polytope.from_bounds([2.6, target_top - 0.1], [2.8, target_top])
    return Scene(Polytope.from_bounds([0, 0], [3, 1.5]), (block,), np.array([0.3, 0.3]), target,
                 0.1)


@pytest.mark.parametrize("top", [1.5, 1.3])
def test_the_walls_keep_the_planning_margin(top: float) -> None:
    """A target on the wall (a body's, clipped to its workspace) is cut to the shifted workspace
    instead of taking the walls' margin away; a target inside keeps the old rule."""
    plan = plan_env_sets(_scene(top), {"plan_margin": 0.04, "set_shape": "box"})
    lo, hi = plan.scene.workspace.bounds
    np.testing.assert_allclose(lo, [0.04, 0.04])
    np.testing.assert_allclose(hi, [2.96, 1.46])
    assert plan.scene.target.bounds[1][1] == pytest.approx(min(top, 1.46))
    for S in plan.sets:
        s_lo, s_hi = S.bounds
        assert np.all(s_lo >= lo - 1e-9) and np.all(s_hi <= hi + 1e-9)
