"""Registry-wide tests: every id passes the checkers, is deterministic, pickles and vectorizes."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.envs import ENV_IDS, ENV_SPECS

# The checkers (gymnasium's and SB3's check_env) run in test_checker_warnings.py, which asserts
# that they print no warning. Every id's default (the quadcopter's [-1, 1] action box too) is
# warning-free, so here a UserWarning (e.g. of the vector env's checks) is a failure.
pytestmark = pytest.mark.filterwarnings("error::UserWarning")


def test_all_ids_registered_with_time_limit():
    assert set(ENV_IDS) == {
        "SafeDeePC-Workspace2D-v0",
        "SafeDeePC-Mecanum-v0",
        "SafeDeePC-Quadcopter-v0",
    }
    for env_id in ENV_IDS:
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == ENV_SPECS[env_id][1] > 0
        assert spec.entry_point == ENV_SPECS[env_id][0]


def test_reimport_does_not_reregister():
    import importlib

    import safe_deepc_gym.envs as envs_mod

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(envs_mod)


def _rollout(env, seed, n=60):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    lo, hi = env.action_space.low, env.action_space.high
    traj = [(obs, info["output"])]
    for _ in range(n):
        a = rng.uniform(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo)).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        traj.append((obs, r, term, trunc, info["output"], info["cost"], info["applied_action"]))
        if term or trunc:
            obs, info = env.reset()
            traj.append((obs, info["output"]))
    return traj


def _assert_same(t1, t2):
    assert len(t1) == len(t2)
    for a, b in zip(t1, t2, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_seeded_rollouts_are_reproducible(make):
    noisy = {"process_noise_std": 1e-3, "measurement_noise_std": 1e-2}
    t1 = _rollout(make(**noisy), seed=7)
    t2 = _rollout(make(**noisy), seed=7)
    _assert_same(t1, t2)
    t3 = _rollout(make(**noisy), seed=8)
    assert not np.array_equal(t1[0][1], t3[0][1])  # noise differs with the seed


def test_pickle_round_trip(make):
    env = make(measurement_noise_std=1e-2, render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(5):
        env.step(env.action_space.sample())
    env.render()  # creates a figure, which must not be pickled
    clone = pickle.loads(pickle.dumps(env))
    a = np.array(env.action_space.sample())
    for _ in range(5):
        o1, r1, *_, i1 = env.step(a)
        o2, r2, *_, i2 = clone.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(i1["output"], i2["output"])
        assert r1 == r2
    assert clone.render().shape == env.render().shape


def test_make_vec(variant):
    env_id, kwargs = variant
    vec = gym.make_vec(env_id, num_envs=8, **kwargs)
    try:
        obs, info = vec.reset(seed=0)
        vec.action_space.seed(0)
        assert obs.shape == (8, *vec.single_observation_space.shape)
        assert obs.dtype == np.float32
        for _ in range(20):
            obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
        assert rew.shape == (8,)
        assert "cost" in info and np.asarray(info["cost"]).shape == (8,)
    finally:
        vec.close()
