"""``DeePCTracker.from_env``: the one-line path reaches the target safely, choices reported."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401
from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.from_env import GENERIC_PROFILE, env_profile, read_env
from safe_deepc_gym.experiments.rollout import run_closed_loop


def test_read_env_and_profile():
    v = read_env(gym.make("SafeDeePC-Quadcopter-v0"))
    assert v.quadcopter and v.output_indices == (0, 1, 2)
    np.testing.assert_allclose(v.equilibrium_input, np.full(4, v.equilibrium_input[0]))
    assert env_profile(v)["T"] == 246
    w = read_env(gym.make("SafeDeePC-Workspace2D-v0"))
    assert not w.quadcopter and np.array_equal(w.equilibrium_input, np.zeros(2))
    assert env_profile(w) is not GENERIC_PROFILE


def test_from_env_reaches_safely_and_reports_its_choices():
    env = gym.make("SafeDeePC-Workspace2D-v0", max_episode_steps=800)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        policy = DeePCTracker.from_env(env, seed=0)
        roll = run_closed_loop(env, policy, 0)
    a = policy.autoconf
    for key in ("T", "lambda_g", "lambda_sigma", "rank", "output_margin_m", "step_margins_m",
                "T_history"):
        assert key in a, a
    assert len(a["step_margins_m"]) == policy.N
    assert policy.output_margin == pytest.approx(a["output_margin_m"])
    assert a["output_margin_m"] < 1e-3  # noise-free data predict (almost) exactly
    assert policy.plan.verify().ok
    assert roll.reached
    assert roll.clearance.min() >= env.unwrapped.scene.d_min


def test_overrides_are_kept_and_autoconf_can_be_off():
    env = gym.make("SafeDeePC-Workspace2D-v0", measurement_noise_std=0.005)
    p = DeePCTracker.from_env(env, seed=1, autoconf=False, output_margin=0.03, T=120)
    assert p.output_margin == 0.03 and p.data.T == 120 and p.autoconf["autoconf"] is False
    with pytest.raises(ValueError, match="set_shape"):
        DeePCTracker.from_env(env, set_shape="blob")
