"""SB3 conventions on the envs: TensorBoard logging works with the ``rl`` extra."""

from __future__ import annotations

import gymnasium as gym
import pytest


def test_ppo_tensorboard_log_on_the_normalised_quadcopter(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    pytest.importorskip("tensorboard", reason="the rl extra: pip install 'safe_deepc_gym[rl]'")
    env = gym.make("SafeDeePC-Quadcopter-v0", normalize_actions=True, max_episode_steps=50)
    model = sb3.PPO("MlpPolicy", env, n_steps=32, batch_size=16, n_epochs=1, seed=0,
                    device="cpu", tensorboard_log=str(tmp_path))
    model.learn(total_timesteps=32, tb_log_name="quad")
    events = list(tmp_path.glob("quad_1/events.out.tfevents.*"))
    assert len(events) == 1 and events[0].stat().st_size > 0
