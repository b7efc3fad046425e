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


def test_grower_keeps_a_point_with_room_whatever_alpha() -> None:
    # a point with clearance d_min + 2 margin and far from the walls: the homothety is small
    # (alpha ~ 2 margin / distance), but the set keeps the margin from the walls without
    # removing y itself (shrinking every facet by the margin would)
    sc = random_scene(2, dim=2, rotated=True)
    margin = 0.03
    ob = sc.obstacles[0]
    c = ob.vertices().mean(axis=0)
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(200):
        d = rng.normal(size=2)
        d /= np.linalg.norm(d)
        y = c + d * 2.0
        for t in np.linspace(0.0, 2.0, 400):
            q = c + d * t
            if ob.distance_to_point(q) >= sc.d_min + 2 * margin:
                y = q
                break
        ws = sc.workspace
        wall = float(np.min((ws.b - ws.A @ y) / np.linalg.norm(ws.A, axis=1)))
        if sc.clearance(y) < sc.d_min + 2 * margin - 1e-9 or wall < 3 * margin:
            continue
        h = HomothetySetGrower(sc, margin).grow(y)
        assert h is not None, y
        P = set_polytope(HomothetySetGrower(sc, margin).F, h)
        assert P.contains(y)
        assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min + margin - 1e-7
        assert float(np.min((ws.b[:, None] - ws.A @ P.vertices().T).min(axis=1)
                            / np.linalg.norm(ws.A, axis=1))) >= margin - 1e-9
        found += 1
        if found >= 10:
            break
    assert found >= 10
