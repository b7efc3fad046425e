"""The shield's margin comes from its data, not from a declared noise level."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.data.iodata import IOData
from safe_deepc_gym.envs.mecanum import MecanumEnv
from safe_deepc_gym.wrappers.filter_margin import (
    HARD_FLOOR,
    NOISE_FLOOR,
    data_margin,
    noise_from_folds,
)
from safe_deepc_gym.wrappers.safety_filter import SafetyFilter

SENSOR_STD = 0.005


class SensorNoiseMecanum(MecanumEnv):
    """A user's env: 5 mm sensor noise of its own, ``measurement_noise_std`` left at 0."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(measurement_noise_std=0.0, process_noise_std=0.0, **kw)

    def _measure(self) -> tuple[list[float], list[float]]:
        y, obs = super()._measure()
        w = self.np_random.normal(0.0, SENSOR_STD, size=self.position_dim)
        y = [a + float(w[i]) if i < self.position_dim else a for i, a in enumerate(y)]
        obs = [a + float(w[i]) if i < self.position_dim else a for i, a in enumerate(obs)]
        return y, obs


def test_margin_rule() -> None:
    assert data_margin(0.0) == HARD_FLOOR
    assert data_margin(NOISE_FLOOR / 2) == HARD_FLOOR  # numerical noise: exact data
    assert data_margin(0.005) == pytest.approx(HARD_FLOOR + 0.025)
    with pytest.raises(ValueError, match="margin="):
        data_margin(math.inf)


def test_noise_free_data_keep_the_exact_defaults() -> None:
    f = SafetyFilter(gym.make("SafeDeePC-Mecanum-v0", measurement_noise_std=0.0,
                              process_noise_std=0.0))
    assert f.autoconf["noise_std_m"] < NOISE_FLOOR
    assert f.margin == HARD_FLOOR and f.T_data == 200


def test_undeclared_sensor_noise_is_found_in_the_data_and_kept_safe() -> None:
    env = gym.wrappers.TimeLimit(SensorNoiseMecanum(), max_episode_steps=150)
    assert env.unwrapped.measurement_noise_std == 0.0  # nothing declares the noise
    f = SafetyFilter(env)
    # the held-out error contains the sensor noise: sigma >= its std, margin >= 5 sigma
    assert SENSOR_STD * 0.9 <= f.noise_estimate <= SENSOR_STD * 2.0, f.autoconf
    assert f.margin >= 1e-3 + 5 * 0.9 * SENSOR_STD and f.T_data == 1000
    # an adversarial agent driving at the nearest obstacle stays clear of d_min (true state)
    scene = env.unwrapped.scene
    obs, info = f.reset(seed=3)
    worst = math.inf
    for _ in range(150):
        p = np.asarray(info["output"])[:2]
        c = np.array([np.clip(p, o.bounds[0], o.bounds[1]) for o in scene.obstacles])
        near = c[int(np.argmin(np.linalg.norm(c - p, axis=1)))]
        obs, _, term, trunc, info = f.step(2.0 * (near - p) / max(np.linalg.norm(near - p), 1e-9))
        worst = min(worst, float(info["clearance"]))
        if term or trunc:
            break
    assert worst >= scene.d_min, worst


def test_given_data_are_cross_validated_when_they_can_be_split() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", measurement_noise_std=0.0)
    ref = SafetyFilter(env)
    sigma = noise_from_folds(ref.data, 20, 10, ref.output_indices, rank=int(ref.model.rank),
                             robust=bool(ref.robust_model), lambda_sigma=1e4)
    assert sigma == math.inf or sigma < NOISE_FLOOR  # exact data, or too fragmented to split
    short = IOData(ref.data.u[:40], ref.data.y[:40], dt=ref.data.dt)
    assert noise_from_folds(short, 20, 10, ref.output_indices, rank=62, robust=False,
                            lambda_sigma=1e4) == math.inf
