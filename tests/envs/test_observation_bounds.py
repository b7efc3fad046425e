"""Finite observation bounds: documented, respected, and clipped to far outside the workspace."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.envs import ENV_IDS
from safe_deepc_gym.envs.observation import OBS_MARGIN_M, ObservationBox

QUAD = "SafeDeePC-Quadcopter-v0"


def _layout(env):
    """The observation layout's bounds as the docstrings state them."""
    base = env.unwrapped
    lo, hi = base.scene.workspace.bounds
    lo, hi = lo - OBS_MARGIN_M, hi + OBS_MARGIN_M
    if base.spec.id == QUAD:
        v, w = base.obs_speed_limit_m_s, base.obs_rate_limit_rad_s
        mid_lo = [-v] * 3 + [-math.pi] * 3 + [-w] * 3
    elif base.spec.id == "SafeDeePC-Mecanum-v0":
        p = base.robot.params
        mid_lo = [-p.wheel_radius_m * p.max_wheel_speed_rad_s] * 2
    else:
        mid_lo = []
    low = np.array([*lo, *mid_lo, *(lo - hi)], dtype=np.float32)
    return low, np.array([*hi, *(-np.array(mid_lo)), *(hi - lo)], dtype=np.float32)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bounds_are_finite_and_as_documented(env_id):
    env = gym.make(env_id)
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    low, high = _layout(env)
    np.testing.assert_array_equal(space.low, low)
    np.testing.assert_array_equal(space.high, high)
    doc = type(env.unwrapped).__doc__
    assert "Box(-inf" not in doc and "Box(low, high" in doc and "clipped" in doc


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_stay_inside_even_far_outside_the_workspace(env_id):
    # no termination, strong process noise and full actions: the robot leaves the workspace
    env = gym.make(env_id, terminate_on_collision=False, process_noise_std=0.5,
                   measurement_noise_std=0.05, max_episode_steps=400)
    space, rng = env.observation_space, np.random.default_rng(0)
    obs, info = env.reset(seed=0)
    clipped = inside_equal = 0
    n_y = env.unwrapped.position_dim
    for _ in range(400):
        assert space.contains(obs), (obs, space)
        y = np.float32(info["output"][:n_y])
        if np.all((y > space.low[:n_y]) & (y < space.high[:n_y])):
            np.testing.assert_array_equal(obs[:n_y], y)  # inside: not changed
            inside_equal += 1
        else:
            clipped += 1  # the observation sits on the bound; info["output"] does not
            assert np.any(obs[:n_y] == space.low[:n_y]) or np.any(obs[:n_y] == space.high[:n_y])
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert clipped > 0 and inside_equal > 0


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_normal_episode_is_not_clipped(env_id):
    env = gym.make(env_id, measurement_noise_std=0.01)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(3)
    base = env.unwrapped
    for _ in range(50):
        y = np.asarray(info["output"], dtype=np.float32)
        np.testing.assert_array_equal(obs[: base.output_dim], y)
        c = np.asarray(base._geometry.target_center, dtype=np.float64)
        np.testing.assert_allclose(obs[-base.position_dim:],
                                   c - info["output"][: base.position_dim], atol=1e-5)
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break


def test_observation_box_rejects_bad_bounds():
    with pytest.raises(ValueError, match="finite with low <= high"):
        ObservationBox([0.0, np.inf], [1.0, 1.0], np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match="finite with low <= high"):
        ObservationBox([2.0], [1.0], np.zeros(1), np.ones(1))
