"""verify(): conditions (i)-(iv) of Problem 3.2 are each caught."""

from __future__ import annotations

import dataclasses

from safe_deepc_gym.geometry import Polytope


def test_verify_catches_set_in_obstacle(named_plans) -> None:
    plan = named_plans["six_obstacles"]
    bad = list(plan.sets)
    bad[1] = Polytope.from_bounds([0.75, 0.2], [0.95, 0.4])  # inside obstacle 0
    rep = dataclasses.replace(plan, sets=bad).verify()
    assert not rep.ok
    assert rep.clearances[1] < plan.scene.d_min
    assert any("(iii)" in f for f in rep.failures)


def test_verify_catches_gap(named_plans) -> None:
    plan = named_plans["six_obstacles"]
    bad = list(plan.sets)
    lo, hi = bad[1].bounds
    bad[1] = Polytope.from_bounds(lo + 5.0, hi + 5.0)  # far away: no intersection, outside Y
    rep = dataclasses.replace(plan, sets=bad).verify()
    assert not rep.ok
    assert any("(iv)" in f for f in rep.failures)
    assert any("(ii)" in f for f in rep.failures)


def test_verify_catches_start_references_and_target(named_plans) -> None:
    plan = named_plans["six_obstacles"]
    rep = dataclasses.replace(plan, sets=plan.sets[1:], references=plan.references[1:]).verify()
    assert not rep.start_contained and any("(i)" in f for f in rep.failures)
    rep = dataclasses.replace(plan, references=plan.references + 10.0).verify()
    assert not any(rep.references_ok)
    rep = dataclasses.replace(plan, sets=plan.sets[:-1], references=plan.references[:-1]).verify()
    assert not rep.target_last
