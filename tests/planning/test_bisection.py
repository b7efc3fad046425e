"""Algorithm 1: the two Pi(alpha) tests agree; bad options raise."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, alpha_bisection, pi_nonempty
from safe_deepc_gym.scenes import get_scene, random_scene


def test_socp_feasibility_agrees_with_distance(free_points) -> None:
    g = SceneGeometry(random_scene(5, dim=2, rotated=True))
    for y in free_points(g, 3, 1, draws=20):
        assert alpha_bisection(g, y, feasibility="socp") == alpha_bisection(g, y)


def test_bisection_steps_and_options() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    y = np.asarray(g.scene.start, dtype=float)
    a = alpha_bisection(g, y, eps=0.25)
    assert a in (0.0, 0.25, 0.5, 0.75)  # ceil(log2(4)) = 2 halvings
    assert pi_nonempty(g, y, a)
    with pytest.raises(PlanningError, match="eps"):
        alpha_bisection(g, y, eps=1.5)
    with pytest.raises(PlanningError, match="feasibility"):
        pi_nonempty(g, y, 0.1, feasibility="lp")  # type: ignore[arg-type]
