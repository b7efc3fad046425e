import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.data import (
    DataError,
    InputSampler,
    check_persistency_of_excitation,
    collect_data,
    excitation_signal,
)
from safe_deepc_gym.geometry import Polytope

L1 = Polytope(np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]), np.ones(4))


def test_signals_inside_U():
    rng = np.random.default_rng(0)
    for sig in ("uniform", "prbs", "multisine"):
        u = excitation_signal(L1, 500, sig, seed=rng.integers(1 << 30))
        assert u.shape == (500, 2)
        assert np.all(L1.contains(u, 1e-9))
        check_persistency_of_excitation(u, 10)
    s = InputSampler(L1.A, L1.b)
    np.testing.assert_allclose(s.center, 0, atol=1e-9)
    out = s.pull_inside(np.array([3.0, 0.0]))
    assert L1.contains(out) and out[0] > 0.99


class _PointEnv(gym.Env):
    """Tiny duck-typed env: x+ = x + dt u, ends when |x| leaves a box."""

    def __init__(self, limit=np.inf):
        self.action_space = gym.spaces.Box(-1, 1, (2,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.input_set = L1
        self.output_indices = (0, 1)
        self.dt = 0.1
        self.limit = limit

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = np.zeros(2)
        return self.x.copy(), {"output": self.x.copy()}

    def step(self, u):
        self.x = self.x + self.dt * np.asarray(u, float)
        term = bool(np.any(np.abs(self.x) > self.limit))
        return self.x.copy(), 0.0, term, False, {"output": self.x.copy()}


def test_collect_data_open_loop_alignment():
    env = _PointEnv()
    d = collect_data(env, 120, signal="uniform", seed=3)
    assert d.u.shape == (120, 2) and d.y.shape == (120, 2) and d.dt == 0.1
    assert np.all(L1.contains(d.u, 1e-6))
    np.testing.assert_allclose(d.y[1:], d.y[:-1] + 0.1 * d.u[:-1], atol=1e-12)
    assert d.metadata["output_indices"] == [0, 1]
    d2 = collect_data(_PointEnv(), 120, signal="uniform", seed=3)
    np.testing.assert_array_equal(d.u, d2.u)


def test_collect_data_terminations_split_experiments():
    env = _PointEnv(limit=0.3)
    d = collect_data(env, 200, signal="prbs", seed=0, prbs_hold=20, episodes=2)
    assert d.n_experiments > 2 and d.T == 400
    assert d.metadata["terminations"] == d.n_experiments - 2
    for u, y in d.segments():
        np.testing.assert_allclose(y[1:], y[:-1] + 0.1 * u[:-1], atol=1e-12)


def test_collect_closed_loop_records_applied_input():
    env = _PointEnv()
    d = collect_data(env, 100, seed=1, pre_controller=lambda y: -5.0 * y, dither=0.5)
    assert d.metadata["closed_loop"]
    assert np.all(L1.contains(d.u, 1e-6))
    np.testing.assert_allclose(d.y[1:], d.y[:-1] + 0.1 * d.u[:-1], atol=1e-6)


def test_input_set_errors():
    with pytest.raises(DataError, match="input set must be a polytope"):
        excitation_signal(object(), 10)
    flat = Polytope.from_bounds([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(DataError, match="no interior"):
        InputSampler(flat.A, flat.b)
