"""Gymnasium's and SB3's env checkers print no warning for any registered id.

The quadcopter's default action space is the paper's absolute rotor thrusts ``[0, T_max]`` N;
both checkers recommend a symmetric ``[-1, 1]`` box for it, and that recommendation is the only
warning the default gives. ``normalize_actions=True`` (the documented setting for SB3 agents)
gives no warning at all.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from safe_deepc_gym.envs import ENV_IDS

QUAD = "SafeDeePC-Quadcopter-v0"
#: every id, and the quadcopter's variants (as SB3 agents use it: normalize_actions=True)
CASES = [(i, {}) for i in ENV_IDS if i != QUAD] + [
    (QUAD, {"normalize_actions": True}),
    (QUAD, {"normalize_actions": True, "dynamics": "nonlinear"}),
    (QUAD, {"normalize_actions": True, "measurement_noise_std": 0.01}),
]


def _warnings_of(check, env) -> list[str]:
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check(env)
    return [str(w.message) for w in rec]


def _ids(case):
    return case if isinstance(case, str) else ",".join(f"{k}={v}" for k, v in case.items())


@pytest.mark.parametrize(("env_id", "kwargs"), CASES, ids=_ids)
def test_gymnasium_check_env_prints_no_warning(env_id, kwargs):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs).unwrapped
    assert _warnings_of(gym_check_env, env) == []
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CASES, ids=_ids)
def test_sb3_check_env_prints_no_warning(env_id, kwargs):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **kwargs).unwrapped
    assert _warnings_of(lambda e: sb3.check_env(e, warn=True), env) == []


def test_quadcopter_default_warns_only_about_its_physical_action_box():
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    for check in (gym_check_env, lambda e: sb3.check_env(e, warn=True)):
        msgs = _warnings_of(check, gym.make(QUAD).unwrapped)
        assert len(msgs) == 1 and "symmetric and normalized" in msgs[0], msgs
