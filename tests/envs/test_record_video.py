"""``gymnasium.wrappers.RecordVideo`` writes a video for every registered id (the video extra)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo

from safe_deepc_gym.envs import ENV_IDS

pytest.importorskip("moviepy", reason="the video extra: pip install 'safe_deepc_gym[video]'")

STEPS = 6


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video_writes_a_video(env_id, tmp_path):
    env = RecordVideo(gym.make(env_id, render_mode="rgb_array", max_episode_steps=STEPS),
                      video_folder=str(tmp_path / "videos"), name_prefix="episode",
                      episode_trigger=lambda episode: True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(rng.uniform(low, high).astype(np.float32))
        done = term or trunc
    env.close()
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert [v.name for v in videos] == ["episode-episode-0.mp4"]
    assert videos[0].stat().st_size > 1000
    import imageio.v3 as iio  # comes with moviepy

    meta = iio.immeta(videos[0])
    assert meta["fps"] == pytest.approx(env.metadata["render_fps"])
    n = sum(1 for _ in iio.imiter(videos[0]))
    assert n == STEPS + 1  # the reset frame and one per step
