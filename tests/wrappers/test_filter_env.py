"""Tests of what the safety filter reads from its env (wrappers/filter_env.py)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.data.iodata import DataError, IOData
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.wrappers.filter_env import (
    T_DATA_EXACT,
    T_DATA_NOISY,
    collect_and_fit,
    default_data_length,
    default_margin,
    env_noise_std,
    interior_stop_input,
    into_input_set,
    is_zero,
    read_env,
    read_output,
)
from safe_deepc_gym.wrappers.safety_filter import SafetyFilterError

NOISE_FREE = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}
BOX = Polytope.from_bounds([-1.0, -1.0], [1.0, 1.0])


def test_read_env_and_output() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", **NOISE_FREE)
    base, idx, Fu, fu = read_env(env)
    assert base is env.unwrapped and idx == (0, 1)
    np.testing.assert_array_equal(Fu, np.asarray(base.input_set.A))
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(read_output(info, 2), info["output"])
    with pytest.raises(SafetyFilterError, match="shape"):
        read_output(info, 3)
    with pytest.raises(SafetyFilterError, match="no 'output'"):
        read_output({}, 2)
    with pytest.raises(SafetyFilterError, match="scene"):
        read_env(gym.make("CartPole-v1"))


def test_stop_input_must_be_interior() -> None:
    stop, slack = interior_stop_input(None, BOX.A, BOX.b)
    np.testing.assert_array_equal(stop, [0.0, 0.0])
    np.testing.assert_array_equal(slack, BOX.b)
    with pytest.raises(SafetyFilterError, match="shape"):
        interior_stop_input([0.0], BOX.A, BOX.b)
    with pytest.raises(SafetyFilterError, match="not in U"):
        interior_stop_input([2.0, 0.0], BOX.A, BOX.b)
    with pytest.raises(SafetyFilterError, match="interior"):
        interior_stop_input([1.0, 0.0], BOX.A, BOX.b)


def test_into_input_set_scales_radially_towards_the_stop_input() -> None:
    stop = np.array([0.5, 0.0])
    _, slack = interior_stop_input(stop, BOX.A, BOX.b)
    inside = np.array([0.9, -0.3])
    assert into_input_set(inside, stop, BOX.A, slack) is inside
    u = into_input_set(np.array([3.5, 1.0]), stop, BOX.A, slack)
    np.testing.assert_allclose(u, [1.0, 1.0 / 6.0])  # on the face x = 1, same direction
    assert float(np.max(BOX.A @ u - BOX.b)) == pytest.approx(0.0, abs=1e-12)


def test_into_input_set_with_a_zero_stop_is_the_same_bits() -> None:
    # zero_stop skips u - stop: the same arrays for every u (-0.0 and the scaled ones too)
    stop = np.zeros(2)
    assert is_zero(stop) and not is_zero(np.array([0.0, -0.0])) and not is_zero(np.ones(2))
    _, slack = interior_stop_input(stop, BOX.A, BOX.b)
    rng = np.random.default_rng(1)
    for k in range(300):
        u = rng.choice([-0.0, 0.0, 0.3, -2.0, 5.0], size=2) * rng.uniform(0.5, 2.0, size=2) ** (
            k % 2)
        want = into_input_set(u, stop, BOX.A, slack)
        got = into_input_set(u, stop, BOX.A, slack, zero_stop=True)
        assert got.tobytes() == want.tobytes()


def test_defaults_follow_the_noise() -> None:
    class Noisy:
        measurement_noise_std = 0.004
        process_noise_std = 0.001

    assert env_noise_std(Noisy()) == pytest.approx(0.005)
    assert env_noise_std(object()) == 0.0
    assert default_margin(0.0) == 1e-3
    assert default_margin(0.005) == pytest.approx(0.026)
    assert default_data_length(0.0) == T_DATA_EXACT == 200
    assert default_data_length(1e-3) == T_DATA_NOISY == 1000


def test_collect_and_fit_collects_more_after_a_data_error() -> None:
    base = gym.make("SafeDeePC-Workspace2D-v0", **NOISE_FREE).unwrapped
    lengths: list[int] = []

    def fit(data: IOData) -> Any:
        lengths.append(data.T)
        if len(lengths) < 3:
            raise DataError("too short")
        return "model"

    data, model = collect_and_fit(base, 20, 0, fit)
    assert model == "model" and lengths == [20, 60, 140] and data.T == 140

    def never(data: IOData) -> Any:
        raise DataError("never enough")

    with pytest.raises(DataError, match="never enough"):
        collect_and_fit(base, 10, 0, never)


def test_body_in_a_tight_scene_collects_under_the_hold() -> None:
    """Uniform inputs end the body's episodes > 100 times at 5 mm: the data come from the hold."""
    from safe_deepc_gym.data import CollectionError, collect_data
    from safe_deepc_gym.experiments.monte_carlo_runs import make_env
    from safe_deepc_gym.wrappers import SafetyFilter
    from safe_deepc_gym.wrappers.filter_env import collection_settings, hold_settings

    env = make_env("mecanum-body", 0.005, "named", 150)
    base = env.unwrapped
    with pytest.raises(CollectionError, match="ended"):
        collect_data(base, 1000, signal="uniform", seed=0, **collection_settings(base))
    held = hold_settings(base)
    assert held is not None and "pre_controller" in held
    shield = SafetyFilter(env, data_seed=0)
    assert shield.autoconf["collection"] == "hold"
    assert shield.autoconf["T_data"] == 1000
    shield.reset(seed=0)
    # the quadcopter is held already: no second choice
    assert hold_settings(gym.make("SafeDeePC-Quadcopter-v0").unwrapped) is None
