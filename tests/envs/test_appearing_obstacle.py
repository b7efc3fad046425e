"""An obstacle that appears mid-episode; the tracker continues on the repaired chain."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.control import DeePCTracker, TrackerConfigError
from safe_deepc_gym.envs import planning_scene
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning.repair import obstacle_beside_path

OB = Polytope.from_bounds([1.1, 0.1], [1.3, 0.2])


def test_obstacle_appears_after_its_step_and_goes_at_reset() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", appearing_obstacle=(OB, 3))
    base = env.unwrapped
    env.reset(seed=0, options={"start": [1.2, 0.3]})
    n0 = len(base.scene.obstacles)
    clear = []
    for _ in range(4):
        info = env.step(np.zeros(2))[4]
        clear.append(info["clearance"])
    assert len(base.scene.obstacles) == n0 + 1 and base.scene.obstacles[-1] is OB
    assert clear[1] == pytest.approx(0.2) and clear[2] == pytest.approx(0.1)  # 0.1 m to the new box
    assert planning_scene(env).obstacles[-1] is OB
    env.reset(seed=0)
    assert len(base.scene.obstacles) == n0


@pytest.mark.parametrize("spec, match", [((OB, 0), "invalid entry"), ("box", "invalid entry"),
                                         ((Polytope.from_center_size([0.25, 0.25], 0.1), 2),
                                          "does not fit")])
def test_bad_appearing_obstacles_are_named(spec: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("SafeDeePC-Workspace2D-v0", appearing_obstacle=spec).reset(seed=0)


def test_tracker_continues_on_the_repaired_chain() -> None:
    tracker = DeePCTracker.from_env(gym.make("SafeDeePC-Workspace2D-v0"), seed=0,
                                    autoconf=False)
    plan0 = tracker.plan
    ob = obstacle_beside_path(plan0, side=0.15, gap=0.03)
    env = gym.make("SafeDeePC-Workspace2D-v0", appearing_obstacle=(ob, 5))
    obs, info = env.reset(seed=0)
    tracker.reset()
    scene, repaired, cost = env.unwrapped.scene, None, 0.0
    for _ in range(400):
        a, _ = tracker.predict(obs, output=info["output"])
        obs, _, term, trunc, info = env.step(a)
        tracker.observe(info["applied_action"], info["output"])
        cost += info["cost"]
        if env.unwrapped.scene is not scene:
            scene = env.unwrapped.scene
            repaired = tracker.plan.update(planning_scene(env), start=info["output"])
            tracker.set_plan(repaired)
        if term or trunc:
            break
    assert repaired is not None and repaired.verify().ok and tracker.plan is repaired
    assert repaired.info["repair"]["violated"]  # the obstacle cut into the chain
    assert info["is_success"] and cost == 0.0
    assert min(S.distance_to(ob) for S in repaired.sets) >= repaired.scene.d_min
    with pytest.raises(TrackerConfigError):
        tracker.set_plan(type("Bad", (), {"sets": [], "references": []})())
    assert tracker.plan is repaired  # kept after a bad plan
