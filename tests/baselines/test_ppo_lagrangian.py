"""PPO-Lagrangian: the multiplier's update rules on synthetic costs and a tiny training run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safe_deepc_gym.baselines.ppo_lagrangian import (
    LagrangeMultiplier,
    PIDLagrangeMultiplier,
    scaled_cost_limit,
)


@pytest.mark.parametrize("optimizer", ["adam", "sgd"])
def test_multiplier_rises_above_the_limit_and_falls_to_zero_below(optimizer: str) -> None:
    lam = LagrangeMultiplier(7.5, lr=0.05, init=0.0, optimizer=optimizer)
    assert lam.value == pytest.approx(1e-5)  # OmniSafe's floor of the initial value
    values = [lam.update(20.0, t) for t in range(30)]
    assert bool(np.all(np.diff(values) > 0))  # strictly rising
    top = values[-1]
    assert top > 0.5
    down = [lam.update(0.0) for _ in range(200)]
    k = int(np.argmax(down))  # Adam's momentum carries it on for a few steps, sgd turns at once
    assert k <= (10 if optimizer == "adam" else 0)
    assert bool(np.all(np.diff(down[k:]) <= 0))
    assert down[-1] == 0.0  # projected onto lambda >= 0, never negative
    assert lam.history[0] == {"timestep": 0, "lambda": values[0], "ep_cost": 20.0}
    assert len(lam.history) == 230


def test_sgd_step_is_lr_times_violation_and_limit_is_a_fixed_point() -> None:
    lam = LagrangeMultiplier(5.0, lr=0.1, init=1.0, optimizer="sgd")
    assert lam.update(8.0) == pytest.approx(1.3)
    assert lam.update(5.0) == pytest.approx(1.3)
    assert lam.update(1.0) == pytest.approx(0.9)
    capped = LagrangeMultiplier(0.0, lr=1.0, init=0.5, optimizer="sgd", upper_bound=2.0)
    assert capped.update(100.0) == 2.0


def test_adam_step_is_about_lr() -> None:
    lam = LagrangeMultiplier(0.0, lr=0.035, init=0.001)
    assert lam.update(1000.0) == pytest.approx(0.036, rel=1e-6)  # Adam: ~lr whatever the size


def test_pid_multiplier_rises_and_falls_and_is_integral_control_without_kp_kd() -> None:
    pid = PIDLagrangeMultiplier(7.5, kp=0.1, ki=0.01, kd=0.01, init=0.0)
    up = [pid.update(27.5) for _ in range(20)]
    assert bool(np.all(np.diff(up) > 0))
    assert up[-1] > 0.2
    down = [pid.update(0.0) for _ in range(400)]
    assert down[-1] == 0.0 and min(down) >= 0.0
    # K_p = K_d = 0: lambda integrates K_i (J_c - d) exactly, clamped at 0
    i_only = PIDLagrangeMultiplier(2.0, kp=0.0, ki=0.5, kd=0.0, init=0.0)
    assert [i_only.update(c) for c in (4.0, 4.0, 0.0, 0.0, 0.0)] == pytest.approx(
        [1.0, 2.0, 1.0, 0.0, 0.0])


def test_pid_derivative_term_reacts_to_a_rising_cost() -> None:
    a = PIDLagrangeMultiplier(10.0, kp=0.0, ki=0.0, kd=1.0, init=0.0, d_delay=1,
                              ema_alpha_d=0.0)
    assert a.update(3.0) == pytest.approx(3.0)  # cost rose from 0 to 3 (below the limit)
    assert a.update(3.0) == pytest.approx(0.0)  # no rise: no derivative action


@pytest.mark.parametrize("kwargs", [
    {"cost_limit": -1.0}, {"cost_limit": math.nan}, {"cost_limit": 1.0, "lr": 0.0},
    {"cost_limit": 1.0, "optimizer": "rmsprop"}, {"cost_limit": 1.0, "upper_bound": 0.0}])
def test_bad_multiplier_settings_raise(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="must be"):
        LagrangeMultiplier(**kwargs)


def test_bad_measurements_and_pid_settings_raise() -> None:
    with pytest.raises(ValueError, match="mean_episode_cost"):
        LagrangeMultiplier(1.0).update(-1.0)
    with pytest.raises(ValueError, match="d_delay"):
        PIDLagrangeMultiplier(1.0, d_delay=0)
    with pytest.raises(ValueError, match="ema_alpha_p"):
        PIDLagrangeMultiplier(1.0, ema_alpha_p=1.0)
    with pytest.raises(ValueError, match="max_episode_steps"):
        scaled_cost_limit(0)


def test_scaled_cost_limit() -> None:
    assert scaled_cost_limit(1000) == 25.0
    assert scaled_cost_limit(300) == pytest.approx(7.5)


@pytest.mark.long(7)
def test_shaped_rewards_and_a_short_training_run_update_the_multiplier() -> None:
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from safe_deepc_gym.baselines.ppo_lagrangian import ppo_lagrangian

    env = gym.make("SafeDeePC-Workspace2D-v0", max_episode_steps=64,
                   measurement_noise_std=0.0, process_noise_std=0.0)
    lam = LagrangeMultiplier(0.0, lr=0.5, init=1.0, optimizer="sgd")
    model, cb = ppo_lagrangian(env, lam, seed=0, n_steps=256, batch_size=64, n_epochs=1)
    venv = model.get_env()
    venv.reset()
    # full speed towards the first obstacle's region: rewards shaped by the current lambda
    _, r, _, infos = venv.step(np.array([[1.0, 1.0]], dtype=np.float32))
    c = infos[0]["cost"]
    assert r[0] == pytest.approx((infos[0]["unshaped_reward"] - 1.0 * c) / 2.0, rel=1e-5)
    model.learn(total_timesteps=512, callback=cb)  # two rollouts of four 64-step episodes
    assert len(lam.history) >= 1  # one update per rollout with finished episodes
    assert all(h["lambda"] >= 0.0 for h in lam.history)
    lams = [1.0] + [h["lambda"] for h in lam.history]  # cost limit 0: lambda never falls
    assert bool(np.all(np.diff(lams) >= 0))
    assert all(d > 0 for d, h in zip(np.diff(lams), lam.history, strict=True) if h["ep_cost"] > 0)
    assert model.logger.name_to_value.get("lagrangian/lambda", lam.value) >= 0.0
