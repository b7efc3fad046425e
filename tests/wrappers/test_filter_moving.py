"""The safety filter against moving obstacles: swept sets, evading recovery, causes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene
from safe_deepc_gym.wrappers import SafetyFilter
from safe_deepc_gym.wrappers.filter_moving import MovingGuard, swept_obstacles

W2D = "SafeDeePC-Workspace2D-v0"
NOISE_FREE = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}
ROOM = Scene(Polytope.from_bounds([0, 0], [3, 2]), (Polytope.from_bounds([1.4, 0.8], [1.6, 1.2]),),
             [0.3, 0.3], Polytope.from_bounds([2.6, 1.6], [2.8, 1.8]), 0.05, "room")


@pytest.fixture(scope="module")
def data() -> object:
    """The filter's data of the static Workspace2D (the robot's dynamics do not change)."""
    return SafetyFilter(gym.make(W2D, **NOISE_FREE)).data


def test_swept_windows_cover_every_predicted_position() -> None:
    env = gym.make(W2D, moving_obstacles=2, **NOISE_FREE)
    env.reset(seed=3)
    mo = env.unwrapped.moving_obstacles
    pred = mo.predict(20)
    swept = swept_obstacles(mo, pred, segment=5)
    assert len(swept) == 2 * 4
    for k in range(21):
        for j, ob in enumerate(mo.polytopes(pred[k])):
            assert any(s.contains_polytope(ob) for s in swept[4 * j: 4 * j + 4]), (k, j)


def test_the_default_env_has_no_guard(data: object) -> None:
    f = SafetyFilter(gym.make(W2D, **NOISE_FREE), data=data)
    assert f.moving_guard is None


def test_random_agent_is_kept_safe_with_moving_obstacles(data: object) -> None:
    f = SafetyFilter(gym.make(W2D, moving_obstacles=2, max_episode_steps=80, **NOISE_FREE),
                     data=data)
    assert isinstance(f.moving_guard, MovingGuard) and f.moving_guard.steps == 20
    d_min = f.unwrapped.scene.d_min
    rng = np.random.default_rng(0)
    for seed in range(2):
        _, info = f.reset(seed=seed)
        done, causes, clear = False, [], []
        while not done:
            _, _, term, trunc, info = f.step(rng.uniform(-1, 1, 2))
            clear.append(info["clearance"])
            causes.append(info["cost_cause"])
            done = term or trunc
        assert not info["collision"] and min(clear) > 0.0
        # the robot itself never moved within d_min: any cost step is an obstacle's doing
        assert "robot" not in causes, (seed, min(clear), d_min)


def test_a_stopped_robot_evades_an_obstacle_driving_at_it(data: object) -> None:
    # the robot holds at (0.3, 1.0); a 0.2 m box drives at it from 0.7 m at 0.45 m/s, on to the
    # wall's gap: the robot must step aside
    spec = [{"obstacle": Polytope.from_bounds([1.0, 0.9], [1.2, 1.1]), "velocity": [-0.45, 0.0]}]
    f = SafetyFilter(gym.make(W2D, scene=ROOM, moving_obstacles=spec, max_episode_steps=60,
                              **NOISE_FREE), data=data, margin=1e-3)  # the noise-free margin
    _, info = f.reset(seed=0, options={"start": [0.3, 1.0]})
    statuses, clear = [], []
    for _ in range(60):
        _, _, term, trunc, info = f.step(np.zeros(2))
        statuses.append(info["safety_filter"]["status"])
        clear.append(info["clearance"])
        if term or trunc:
            break
    assert "recovery" in statuses or f.moving_guard.dropped > 0  # type: ignore[union-attr]
    assert min(clear) >= ROOM.d_min - 1e-9, min(clear)
    assert not info["collision"]
    assert abs(info["output"][1] - 1.0) > 0.1 + ROOM.d_min  # it stepped out of the path
