"""The shared closed loop: what it records and when it stops."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import safe_deepc_gym.envs  # noqa: F401  (registers the ids)
from safe_deepc_gym.experiments.rollout import run_closed_loop


class _Still:
    """Zero input; counts the calls the loop makes."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def reset(self) -> None:
        self.calls.append("reset")

    def predict(self, observation, *, output):
        self.calls.append("predict")
        return np.zeros(2), None

    def observe(self, u, y) -> None:
        self.calls.append("observe")
        assert u.dtype == np.float64 and y.shape == (2,)


def test_rollout_records_every_step_and_honours_the_cap() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles", max_episode_steps=50)
    pol = _Still()
    roll = run_closed_loop(env, pol, seed=0, max_steps=7)
    assert pol.calls == ["reset"] + ["predict", "observe"] * 7
    assert roll.steps == 7 and not roll.reached
    assert roll.outputs.shape == (8, 2) and roll.inputs.shape == (7, 2)
    assert roll.plant_inputs.shape == (7, 2) and roll.clearance.shape == (8,)
    assert roll.step_times.shape == (7,) and roll.solve_ms == [] and roll.frames == []
    # standing still: the output stays at the start, the clearance is the start's
    start = np.asarray(env.unwrapped.scene.start)
    assert np.allclose(roll.outputs, start, atol=1e-12)
    assert np.allclose(roll.clearance, roll.clearance[0])


def test_rollout_stops_at_the_env_time_limit() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles", max_episode_steps=4)
    roll = run_closed_loop(env, _Still(), seed=0)
    assert roll.steps == 4 and roll.outputs.shape == (5, 2)
