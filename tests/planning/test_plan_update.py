"""SafeSetPlan.update: the chain repaired after an obstacle is added or moved."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import PlanningError, SafeSetPlan, plan_safe_sets
from safe_deepc_gym.planning.repair import obstacle_beside_path, repair_plan
from safe_deepc_gym.scenes import Scene


def _with(plan: SafeSetPlan, *extra: Polytope, drop: int | None = None) -> Scene:
    sc = plan.scene
    obs = [o for k, o in enumerate(sc.obstacles) if k != drop]
    return Scene(sc.workspace, (*obs, *extra), sc.start, sc.target, sc.d_min, sc.name)


@pytest.fixture(scope="module")
def box_plan() -> SafeSetPlan:
    return plan_safe_sets("six_obstacles", set_shape="box")


@pytest.fixture(scope="module")
def hom_plan() -> SafeSetPlan:
    return plan_safe_sets("six_obstacles", set_shape="homothety")


def test_only_violated_sets_are_cut(box_plan: SafeSetPlan) -> None:
    ob = obstacle_beside_path(box_plan)
    new, rep = repair_plan(box_plan, _with(box_plan, ob), plan_safe_sets)
    assert rep.verify.ok and new.verify().ok and not rep.replanned
    assert rep.changed_obstacles == (len(box_plan.scene.obstacles),)
    assert rep.violated and set(rep.cut) == set(rep.violated) and not rep.researched
    d = box_plan.scene.d_min
    before = [S.distance_to(ob) for S in box_plan.sets]
    for i, (S_old, S_new) in enumerate(zip(box_plan.sets, new.sets, strict=True)):
        assert S_new.distance_to(ob) >= d
        if i in rep.violated:
            assert before[i] < d and S_new.is_box and S_old.contains_polytope(S_new)
        else:
            assert S_new is S_old  # untouched
    assert new.info["repair"]["cut"] == list(rep.cut)
    assert new.scene.obstacles[-1] is ob


def test_far_obstacle_changes_nothing(box_plan: SafeSetPlan) -> None:
    far = Polytope.from_bounds([2.8, 0.05], [2.9, 0.15])  # a corner the path never visits
    assert min(S.distance_to(far) for S in box_plan.sets) >= box_plan.scene.d_min
    new = box_plan.update(_with(box_plan, far))
    assert all(a is b for a, b in zip(new.sets, box_plan.sets, strict=True))
    np.testing.assert_array_equal(new.references, box_plan.references)
    assert new.info["repair"]["violated"] == [] and new.verify().ok


def test_moved_obstacle_is_repaired(box_plan: SafeSetPlan) -> None:
    ob = obstacle_beside_path(box_plan)
    first = box_plan.update(_with(box_plan, ob))
    moved = ob.translate([0.0, 0.04])
    second = first.update(_with(first, moved, drop=len(first.scene.obstacles) - 1))
    assert second.info["repair"]["changed_obstacles"] == [len(box_plan.scene.obstacles)]
    assert second.verify().ok


def test_obstacle_on_the_path_is_researched(hom_plan: SafeSetPlan) -> None:
    sc = hom_plan.scene
    ob = obstacle_beside_path(hom_plan, side=0.1, gap=-0.05 - sc.d_min)
    new, rep = repair_plan(hom_plan, _with(hom_plan, ob), plan_safe_sets)
    assert rep.verify.ok and new.verify().ok
    assert rep.researched or rep.replanned
    assert min(S.distance_to(ob) for S in new.sets) >= sc.d_min


def test_start_keeps_the_chain_from_the_robots_set(box_plan: SafeSetPlan) -> None:
    y = box_plan.references[2]  # the robot is in sets 2 and 3
    new = box_plan.update(_with(box_plan), start=y)
    assert new.n_sets == box_plan.n_sets - 3 and new.sets[0].contains(y)
    assert new.verify().ok and np.allclose(new.scene.start, y)


def test_bad_updates_are_named(box_plan: SafeSetPlan) -> None:
    sc = box_plan.scene
    near_target = Polytope.from_center_size(sc.target.center + [0.0, 0.04], 0.04)
    with pytest.raises(PlanningError, match="within d_min .* of the target"):
        box_plan.update(_with(box_plan, near_target))
    other = Scene(Polytope.from_bounds([0, 0], [3.1, 2.5]), sc.obstacles, sc.start, sc.target,
                  sc.d_min)
    with pytest.raises(PlanningError, match="workspace or the target changed"):
        box_plan.update(other)
    with pytest.raises(PlanningError, match="in no set"):
        box_plan.update(_with(box_plan), start=[2.9, 0.1])
