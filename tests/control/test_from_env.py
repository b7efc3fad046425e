"""``DeePCTracker.from_env``: the one-line path reaches the target safely, choices reported."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401
from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.from_env import (
    GENERIC_PROFILE,
    MIN_OUTPUT_MARGIN,
    env_profile,
    read_env,
)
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
    # noise-free data predict (almost) exactly; the margin is then the floor
    assert max(a["step_margins_m"]) < 1e-6
    assert a["output_margin_m"] == pytest.approx(MIN_OUTPUT_MARGIN)
    assert policy.plan.verify().ok
    assert roll.reached
    assert roll.clearance.min() >= env.unwrapped.scene.d_min


def test_overrides_are_kept_and_autoconf_can_be_off():
    env = gym.make("SafeDeePC-Workspace2D-v0", measurement_noise_std=0.005)
    p = DeePCTracker.from_env(env, seed=1, autoconf=False, output_margin=0.03, T=120)
    assert p.output_margin == 0.03 and p.data.T == 120 and p.autoconf["autoconf"] is False
    with pytest.raises(ValueError, match="set_shape"):
        DeePCTracker.from_env(env, set_shape="blob")


def test_planning_margin_also_keeps_the_sets_off_the_walls():
    # mecanum random_21: with the obstacles' d_min enlarged only, the path ran along the wall
    # y = 0 through a 1.1 cm corridor, and 1 cm noise took the robot out of the workspace
    from safe_deepc_gym.control.from_env import plan_env_sets
    from safe_deepc_gym.envs.profiles import DEMO_SETTINGS
    from safe_deepc_gym.experiments.monte_carlo_runs import make_env

    scene = make_env("mecanum", 0.0, "random_21", 10).unwrapped.scene
    margin = 0.02  # (at 0.04 the target is cut off: the only passage runs along the wall)
    plan = plan_env_sets(scene, {**DEMO_SETTINGS["SafeDeePC-Mecanum-v0"], "plan_margin": margin})
    assert plan.verify().ok
    ws = scene.workspace
    norms = np.linalg.norm(ws.A, axis=1)
    for s in plan.sets[:-1]:  # the target is the scene's own
        V = s.vertices()
        wall = np.min((ws.b[None, :] - V @ ws.A.T) / norms[None, :])
        assert wall >= margin - 1e-9, (V.min(axis=0), V.max(axis=0))
