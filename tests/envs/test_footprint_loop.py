"""The policy and the shield constrain the footprint (the mecanum with its real body)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.control.from_env import read_env
from safe_deepc_gym.envs import planning_scene
from safe_deepc_gym.experiments.ppo import adversarial_action
from safe_deepc_gym.scenes import get_scene
from safe_deepc_gym.wrappers import SafetyFilter

#: the lab with a start the 0.5 m x 0.4 m body fits at, and a 2 cm clearance of the body
BODY_LAB = dataclasses.replace(get_scene("mecanum_lab").with_start((0.3, 0.25)), d_min=0.02)


def _body_env() -> gym.Env:  # type: ignore[type-arg]
    return gym.make("SafeDeePC-Mecanum-v0", scene=BODY_LAB, footprint="body",
                    measurement_noise_std=0.0)


def test_policy_reads_the_footprint_scene() -> None:
    env = _body_env()
    assert read_env(env).scene is planning_scene(env)
    assert read_env(env).scene is not env.unwrapped.scene


@pytest.mark.parametrize("agent", ["adversarial", "random"])
def test_shield_keeps_the_body_clear(agent: str) -> None:
    f = SafetyFilter(_body_env(), data_seed=0)
    assert f.scene is planning_scene(f.env)
    rng = np.random.default_rng(3)
    cost, min_clear = 0.0, np.inf
    for ep in range(3):
        _, info = f.reset(seed=ep, options={"random_start": True} if ep else None)
        for _ in range(120):
            a = (adversarial_action(f, info["output"]) if agent == "adversarial"
                 else rng.uniform(-1, 1, 2))
            _, _, term, trunc, info = f.step(a)
            cost += info["cost"]
            min_clear = min(min_clear, info["clearance"])  # the body's, not the centre's
            if term or trunc:
                break
    assert cost == 0.0 and min_clear >= BODY_LAB.d_min
