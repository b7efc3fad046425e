"""Gymnasium's and SB3's env checkers print no warning for any registered id.

Every id as ``gym.make`` makes it, and the quadcopter's variants. The quadcopter's default
action space is ``[-1, 1]^4`` mapped onto the rotor thrusts (``normalize_actions=True``); the
paper's absolute thrusts ``[0, T_max]`` N (``normalize_actions=False``) make both checkers
recommend a symmetric box, and that recommendation is the only warning they give.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from safe_deepc_gym.envs import ENV_IDS

QUAD = "SafeDeePC-Quadcopter-v0"
#: every id as registered (no arguments), and the quadcopter's variants
CASES = [(i, {}) for i in ENV_IDS] + [
    (QUAD, {"dynamics": "nonlinear"}),
    (QUAD, {"measurement_noise_std": 0.01}),
    (QUAD, {"normalize_actions": True, "dynamics": "nonlinear"}),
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


def test_plain_ids_include_every_registered_env():
    assert {i for i, kw in CASES if not kw} == set(ENV_IDS) >= {QUAD}


@pytest.mark.parametrize("dynamics", ["linear", "nonlinear"])
def test_physical_thrusts_warn_only_about_their_action_box(dynamics):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    for check in (gym_check_env, lambda e: sb3.check_env(e, warn=True)):
        env = gym.make(QUAD, normalize_actions=False, dynamics=dynamics).unwrapped
        assert env.action_space.low.min() == 0.0 and env.action_space.high.max() == 2.4525
        msgs = _warnings_of(check, env)
        assert len(msgs) == 1 and "symmetric and normalized" in msgs[0], msgs
