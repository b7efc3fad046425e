"""Box shape: the planner's builder and the filter's grower keep d_min from box obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import PlanningError, SceneGeometry, plan_safe_sets
from safe_deepc_gym.planning.shapes import BoxBuilder, BoxSetGrower, set_polytope
from safe_deepc_gym.scenes import Scene, get_scene, random_scene


def test_box_plan_verifies() -> None:
    rep = plan_safe_sets("six_obstacles", set_shape="box").verify()
    assert rep.ok, rep.failures


def test_box_builder_needs_box_workspace() -> None:
    sc = get_scene("six_obstacles")
    tri = Polytope.from_vertices([[0.0, 0.0], [3.0, 0.0], [0.0, 2.5]])
    bad = Scene(name="tri", workspace=tri, obstacles=(), start=np.array([0.2, 0.2]),
                target=Polytope.from_bounds([0.5, 0.5], [0.7, 0.7]), d_min=sc.d_min)
    with pytest.raises(PlanningError, match="box workspace"):
        BoxBuilder(SceneGeometry(bad))


@pytest.mark.parametrize(("seed", "dim"), [(5, 2), (8, 2), (16, 3)])
def test_box_plan_with_rotated_obstacles_verifies(seed: int, dim: int) -> None:
    """Boxes grown against general polytopes keep d_min (the independent verify: exact QPs)."""
    sc = random_scene(seed, dim=dim, rotated=True)
    plan = plan_safe_sets(sc, set_shape="box")
    assert all(S.is_box for S in plan.sets[:-1])
    rep = plan.verify()
    assert rep.ok, rep.failures
    assert rep.min_clearance >= sc.d_min


def test_box_with_rotated_obstacle_is_tight() -> None:
    """A face stops where the box touches the d_min offset of a rotated obstacle, not before."""
    diamond = Polytope.from_vertices([[2.0, 0.5], [2.5, 1.0], [2.0, 1.5], [1.5, 1.0]])
    sc = Scene(name="diamond", workspace=Polytope.from_bounds([0.0, 0.0], [4.0, 2.0]),
               obstacles=(diamond,), start=np.array([0.5, 1.0]),
               target=Polytope.from_bounds([3.5, 0.8], [3.9, 1.2]), d_min=0.1)
    S, _ = BoxBuilder(SceneGeometry(sc))(np.array([0.5, 1.0]))
    P = S.polytope()
    d = P.distance_to(diamond)
    assert sc.d_min <= d <= sc.d_min + 1e-6


def test_box_builder_contains_center_and_keeps_d_min() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    y = np.array([1.2, 0.3])
    S, alpha = BoxBuilder(g)(y)
    assert np.isnan(alpha) and S.contains(y)
    P = S.polytope()
    assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min
    assert sc.workspace.contains_polytope(P)


@pytest.mark.parametrize("margin", [0.0, 0.01])
def test_box_grower_keeps_margin(margin: float) -> None:
    sc = get_scene("six_obstacles")
    grower = BoxSetGrower(sc, margin)
    p = np.array([[1.2, 0.3], [1.22, 0.35]])
    for direction in (None, np.array([1.0, 0.0]), np.array([0.0, -1.0])):
        h = grower.grow(p, direction)
        assert h is not None
        P = set_polytope(grower.F, h)
        assert np.all(P.contains(p))
        assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min + margin - 1e-9
        lo, hi = sc.workspace.bounds
        assert sc.workspace.contains_polytope(P) and np.all(P.bounds[0] >= lo + margin - 1e-12)


def test_box_grower_prefers_the_direction_and_rejects_unsafe_seeds() -> None:
    sc = get_scene("six_obstacles")
    grower = BoxSetGrower(sc)
    assert grower.face_order([0.2, -1.0])[0] == (1, -1)
    assert grower.grow(np.array([0.69, 0.5])) is None  # within d_min of obstacle 0
    with pytest.raises(PlanningError, match="box workspace"):
        BoxSetGrower(random_scene(5, dim=2, rotated=True))
    with pytest.raises(PlanningError, match="margin"):
        BoxSetGrower(sc, margin=-1.0)
    assert isinstance(set_polytope(grower.F, grower.grow(np.array([0.3, 0.3]))), Polytope)
