"""Homothety shape: the planner's builder (exact / bisection) and the filter's grower."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, alpha_exact, plan_safe_sets
from safe_deepc_gym.planning.shapes import HomothetyBuilder, HomothetySetGrower, set_polytope
from safe_deepc_gym.scenes import random_scene


def test_bisection_plan_verifies() -> None:
    assert plan_safe_sets("two_obstacles", method="bisection").verify().ok


def test_builder_is_the_exact_homothety() -> None:
    sc = random_scene(5, dim=2, rotated=True)
    g = SceneGeometry(sc)
    y = np.asarray(sc.start, dtype=float)
    S, a = HomothetyBuilder(g)(y)
    assert a == alpha_exact(g, y)[0]
    H = sc.workspace.homothety(y, a)
    np.testing.assert_allclose(np.c_[S.bounds], np.c_[H.bounds], atol=1e-12)
    with pytest.raises(PlanningError, match="method"):
        HomothetyBuilder(g, method="newton")  # type: ignore[arg-type]


@pytest.mark.parametrize("margin", [0.0, 0.01])
def test_grower_keeps_margin(margin: float) -> None:
    sc = random_scene(5, dim=2, rotated=True)
    grower = HomothetySetGrower(sc, margin)
    y = np.asarray(sc.start, dtype=float)
    h = grower.grow(y)
    assert h is not None
    P = set_polytope(grower.F, h)
    assert P.contains(y)
    assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min + margin - 1e-7
    far = y + 100.0
    assert grower.grow(np.stack([y, far])) is None  # misses a point that must stay inside
