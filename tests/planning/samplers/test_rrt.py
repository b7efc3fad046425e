"""RRT*: seeded, and its samples meet Algorithm 2's input conditions."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, rrt_star_path
from safe_deepc_gym.scenes import get_scene, random_scene


@pytest.mark.parametrize(
    "scene", [get_scene("two_obstacles"), random_scene(2, dim=3, rotated=True)]
)
def test_rrtstar_seeded(scene, check_samples) -> None:
    g = SceneGeometry(scene)
    # 100 rewiring iterations after the target is reached (default 500): the same claims
    p1 = rrt_star_path(g, seed=3, extra_iter=100)
    p2 = rrt_star_path(g, seed=3, extra_iter=100)
    assert np.array_equal(p1.samples, p2.samples)
    check_samples(g, p1.samples)


def test_rrtstar_budget_and_step_errors() -> None:
    g = SceneGeometry(get_scene("two_obstacles"))
    with pytest.raises(PlanningError, match="step"):
        rrt_star_path(g, step=0.0)
    with pytest.raises(PlanningError, match="unreachable"):
        rrt_star_path(g, max_iter=3)
