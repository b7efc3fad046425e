"""End-to-end plans, verification, save/load and errors."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import PlanningError, SafeSetPlan, plan_safe_sets
from safe_deepc_gym.scenes import SCENE_NAMES, Scene, get_scene, random_scene


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_named_plans_verify(named_plans, name: str) -> None:
    plan = named_plans[name]
    rep = plan.verify()
    assert rep.ok, rep.failures
    assert rep.min_clearance >= plan.scene.d_min
    assert plan.sets[-1] == plan.scene.target
    assert plan.references.shape == (plan.n_sets - 1, plan.scene.dim)
    assert plan.n_sets <= plan.n_sets_before_simplification
    assert set(plan.timings) == {"path", "sets", "simplification", "total"}
    assert plan.active_index(plan.scene.start) >= 0


@pytest.mark.parametrize("seed,dim,rot", [(0, 2, False), (1, 2, True), (2, 3, False), (3, 3, True)])
def test_random_plans_verify(seed: int, dim: int, rot: bool) -> None:
    plan = plan_safe_sets(random_scene(seed, dim=dim, rotated=rot))
    rep = plan.verify()
    assert rep.ok, rep.failures


@pytest.mark.parametrize("shape", ["box", "iris"])
def test_other_shapes(shape: str) -> None:
    plan = plan_safe_sets("six_obstacles", set_shape=shape)
    rep = plan.verify()
    assert rep.ok, rep.failures


def test_bisection_and_rrt_plans() -> None:
    assert plan_safe_sets("two_obstacles", method="bisection").verify().ok
    assert plan_safe_sets("two_obstacles", sampler="rrtstar", seed=1).verify().ok


def test_save_load_roundtrip(tmp_path, named_plans) -> None:
    plan = named_plans["quadcopter_walls"]
    f = tmp_path / "plan.json"
    plan.save(f)
    back = SafeSetPlan.load(f)
    assert len(back.sets) == len(plan.sets)
    assert all(a == b for a, b in zip(back.sets, plan.sets, strict=True))
    assert np.array_equal(back.references, plan.references)
    assert np.array_equal(back.alphas, plan.alphas)
    assert back.verify().ok
    assert "pickle" not in f.read_text()[:50]


def test_error_start_too_close() -> None:
    sc = get_scene("six_obstacles")
    # exactly d_min from obstacle 0 (x >= 0.7): a valid Scene, but no safe set can contain it
    start = np.array([0.68, 0.5])
    close = Scene(sc.workspace, sc.obstacles, start, sc.target, sc.clearance(start))
    with pytest.raises(PlanningError, match="start .* within d_min"):
        plan_safe_sets(close)


def test_error_unreachable_names_resolution() -> None:
    ws = Polytope.from_bounds([0, 0], [3, 2])
    wall = Polytope.from_bounds([1.4, 0], [1.6, 2])
    sc = Scene(ws, (wall,), np.array([0.2, 0.2]), Polytope.from_center_size([2.8, 1.8], 0.05), 0.05)
    with pytest.raises(PlanningError, match=r"unreachable.*resolution"):
        plan_safe_sets(sc)


def test_error_degenerate_and_bad_options() -> None:
    with pytest.raises(PlanningError, match="sampler"):
        plan_safe_sets("six_obstacles", sampler="dijkstra")  # type: ignore[arg-type]
    with pytest.raises(PlanningError, match="set_shape"):
        plan_safe_sets("six_obstacles", set_shape="ball")  # type: ignore[arg-type]
    with pytest.raises(PlanningError, match="connectivity"):
        plan_safe_sets("six_obstacles", connectivity=6)
    ws = Polytope.from_bounds([0, 0], [3, 2])
    flat = Polytope.from_bounds([1.0, 0.5], [1.0, 1.5])
    sc = Scene(ws, (flat,), np.array([0.2, 0.2]), Polytope.from_center_size([2.8, 1.8], 0.05), 0.05)
    with pytest.raises(PlanningError, match="degenerate"):
        plan_safe_sets(sc)


def test_error_no_free_space() -> None:
    ws = Polytope.from_bounds([0, 0], [1, 1])
    # obstacles everywhere except tiny pockets around start and target
    obs = (
        Polytope.from_bounds([0.2, 0.0], [1.0, 0.75]),
        Polytope.from_bounds([0.0, 0.25], [0.8, 1.0]),
    )
    sc = Scene(ws, obs, np.array([0.05, 0.05]), Polytope.from_center_size([0.95, 0.95], 0.02), 0.03)
    with pytest.raises(PlanningError):
        plan_safe_sets(sc)


def test_plan_on_non_box_workspace_verifies(hexagon_scene) -> None:
    assert plan_safe_sets(hexagon_scene).verify().ok


def test_given_samples_and_no_simplification(named_plans) -> None:
    ref = named_plans["six_obstacles"]
    plan = plan_safe_sets("six_obstacles", samples=ref.samples, simplify=False)
    assert plan.info["sampler"] == "given" and plan.verify().ok
    assert plan.n_sets == plan.n_sets_before_simplification
    with pytest.raises(PlanningError, match="start"):
        plan_safe_sets("six_obstacles", samples=ref.samples[1:])
