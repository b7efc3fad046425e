"""Lengths and horizons of the data room are integers in range; refusals name the value."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.data import (
    DataError,
    DataLengthError,
    IOData,
    check_data,
    check_length,
    check_persistency_of_excitation,
    collect_data,
    estimate_order,
    excitation_signal,
    required_length,
    select_rank,
)
from safe_deepc_gym.data.excitation import check_int, min_data_length
from safe_deepc_gym.geometry import Polytope

BOX2 = Polytope.from_bounds([-1.0, -1.0], [1.0, 1.0])


class _Integrator(gym.Env):
    """y+ = y + 0.1 u with n_u inputs, never ends."""

    def __init__(self, n_u: int = 2) -> None:
        self.action_space = gym.spaces.Box(-1, 1, (n_u,), np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n_u,), np.float64)
        self.input_set = Polytope.from_bounds(-np.ones(n_u), np.ones(n_u))
        self.y = np.zeros(n_u)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.y = np.zeros_like(self.y)
        return self.y.copy(), {"output": self.y.copy()}

    def step(self, u):
        self.y = self.y + 0.1 * np.asarray(u)
        return self.y.copy(), 0.0, False, False, {"output": self.y.copy()}


@pytest.mark.parametrize(
    "T, pattern",
    [
        (2.7, r"T must be an integer >= 1, got 2.7 \(a float\)"),
        (200.0, r"got 200.0 \(a float\)"),
        (np.float64(50), r"got .*50.* \(a float64\)"),
        (True, r"got True \(a bool\)"),
        ("200", r"got '200' \(a str\)"),
        (None, r"got None"),
        (0, r"T must be an integer >= 1, got 0"),
        (-3, r"got -3"),
    ],
)
def test_collect_data_refuses_non_integer_or_non_positive_T(T, pattern):
    with pytest.raises(DataError, match=pattern) as err:
        collect_data(_Integrator(), T, seed=0)
    assert "T=200" in str(err.value)  # the fix


@pytest.mark.parametrize("n_u, t_min", [(1, 5), (2, 8), (4, 14)])
def test_collect_data_minimum_length(n_u, t_min):
    assert min_data_length(n_u) == t_min == required_length(n_u, 1, 1, 1)
    with pytest.raises(DataLengthError, match=rf"T={t_min - 1} samples .* at least {t_min}"):
        collect_data(_Integrator(n_u), t_min - 1, seed=0)
    d = collect_data(_Integrator(n_u), np.int64(t_min), seed=0)
    assert d.T == t_min


def test_collect_data_T5_on_two_inputs_is_refused():
    # the example: collect_data(env, T=5) on a 2-input env
    with pytest.raises(DataLengthError, match=r"T=5 .*n_u=2.*at least 8.*required_length"):
        collect_data(_Integrator(2), 5)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"episodes": 1.5}, r"episodes must be an integer >= 1, got 1.5"),
        ({"episodes": 0}, r"episodes must be an integer >= 1, got 0"),
        ({"max_restarts": -1}, r"max_restarts must be an integer >= 0, got -1"),
        ({"max_restarts": 2.0}, r"max_restarts .* got 2.0"),
        ({"seed": 1.5}, r"seed must be an integer >= 0, got 1.5.*or None"),
        ({"seed": -1}, r"seed .* got -1"),
        ({"signal": "sine"}, r"signal must be one of .*'sine'"),
        ({"dither": "big"}, r"dither .* 'big'"),
    ],
)
def test_collect_data_other_arguments(kwargs, pattern):
    with pytest.raises(DataError, match=pattern):
        collect_data(_Integrator(), 50, **kwargs)


def test_collect_data_accepts_numpy_integers():
    d = collect_data(_Integrator(), np.int32(20), seed=np.int64(3), episodes=np.int64(2))
    assert d.T == 40 and d.metadata["seed"] == 3 and type(d.metadata["seed"]) is int


def test_excitation_signal_length():
    for bad in (2.5, 0, True):
        with pytest.raises(DataError, match=rf"n_steps must be an integer >= 1, got {bad}"):
            excitation_signal(BOX2, bad)
    assert excitation_signal(BOX2, np.int64(3), seed=0).shape == (3, 2)


@pytest.mark.parametrize(
    "args, pattern",
    [
        ((2, 2.5, 10, 2), r"T_ini must be an integer >= 1, got 2.5"),
        ((2, 0, 10, 2), r"T_ini must be an integer >= 1, got 0"),
        ((2, 20, 10.0, 2), r"N must be an integer >= 1, got 10.0"),
        ((2, 20, True, 2), r"N must be an integer >= 1, got True"),
        ((2, 20, 10, -1), r"n_x must be an integer >= 0, got -1"),
        ((2, 20, 10, 1.5), r"n_x must be an integer >= 0, got 1.5"),
        ((0, 20, 10, 2), r"n_u must be an integer >= 1, got 0"),
    ],
)
def test_required_length_arguments(args, pattern):
    with pytest.raises(DataError, match=pattern):
        required_length(*args)


def test_checks_refuse_non_integer_lengths():
    u = np.random.default_rng(0).uniform(-1, 1, (200, 2))
    d = IOData(u, np.cumsum(u, 0))
    assert required_length(2, 20, 10, 0) == 3 * 30 - 1  # n_x = 0 allowed
    check_length(d, np.int64(20), 10, 0)
    with pytest.raises(DataError, match=r"T_ini must be an integer >= 1, got 2.5"):
        check_length(d, 2.5, 10, 2)
    with pytest.raises(DataError, match=r"N must be an integer >= 1, got 0"):
        check_data(d, 5, 0, 2)
    with pytest.raises(DataError, match=r"order must be an integer >= 1, got 3.0"):
        check_persistency_of_excitation(d, 3.0)
    with pytest.raises(DataError, match=r"L must be an integer >= 1, got 4.5"):
        estimate_order(d, 4.5)
    with pytest.raises(DataError, match=r"min_rank must be an integer >= 1, got 0"):
        select_rank(np.array([3.0, 2.0, 1.0]), 0)
    assert select_rank(np.array([10.0, 9.0, 1e-3]), np.int64(1)) == 2


def test_check_int():
    assert check_int("k", np.int16(4), 1) == 4 and type(check_int("k", np.int16(4), 1)) is int
    with pytest.raises(DataError, match=r"k must be an integer >= 2, got 1; use more"):
        check_int("k", 1, 2, "use more")
    with pytest.raises(ValueError, match=r"got np.True_|got True"):
        check_int("k", np.bool_(True), 0)
