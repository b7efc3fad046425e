"""The filter's certificate and plan check keep working after pickling (their offset views)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.wrappers import SafetyFilter
from safe_deepc_gym.wrappers.filter_episode import FilterEpisode


def test_unpickled_certificate_and_plan_check_see_new_sets() -> None:
    f = SafetyFilter(gym.make("SafeDeePC-Mecanum-v0", measurement_noise_std=0.0))
    f.reset(seed=0)
    for _ in range(5):
        f.step(np.array([0.1, 0.05]))
    cert, check = f.certificate, f.filter_qp._plan_check
    cert2, check2 = pickle.loads(pickle.dumps((cert, check)))
    th, u = f.initial_trajectory, np.array([0.1, 0.05])
    u_c, y_c = cert.plan(th, u)
    w = np.concatenate([u_c.ravel(), y_c.ravel()])
    rng = np.random.default_rng(0)
    assert f.sets.h is not None
    verdicts = set()
    for _ in range(100):  # writeable sets: the offsets are rebuilt for each
        h = f.sets.h + rng.normal(0.0, 0.3, f.sets.h.size)
        s = float(rng.choice([0.0, 1e-3]))
        v = cert.check_values(cert.values(th, u), h)
        assert cert2.check_values(cert2.values(th, u), h) == v
        assert check2.ok(w, h, s, 1e-6) == check.ok(w, h, s, 1e-6)
        verdicts.add(v)
    assert verdicts == {True, False}


def test_unpickled_episode_pushes_into_its_history() -> None:
    ep = FilterEpisode(T_ini=3, N=4, n_y=2, stop_input=np.zeros(2))
    ep.reset(np.array([1.0, 2.0]))
    ep2 = pickle.loads(pickle.dumps(ep))
    for e in (ep, ep2):
        e.push(np.array([0.5, -0.5]), np.array([3.0, 4.0]))
    assert ep2.theta.tobytes() == ep.theta.tobytes()
    np.testing.assert_array_equal(ep2.theta[-2:], [3.0, 4.0])
