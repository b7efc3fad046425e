"""Rendering: rgb_array frames, safe sets, speed, human mode under Agg."""

from __future__ import annotations

import warnings

import gymnasium as gym
import matplotlib
import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope

# the drawing depends on the env class (envs/rendering.py), not on the quadcopter's dynamics:
# one quadcopter variant here, both in the env tests that step the dynamics
RENDER_VARIANTS = pytest.mark.parametrize(
    "variant",
    [("SafeDeePC-Workspace2D-v0", {}), ("SafeDeePC-Mecanum-v0", {}),
     ("SafeDeePC-Quadcopter-v0", {"dynamics": "linear"})],
    ids=["workspace2d", "mecanum", "quad-linear"],
    indirect=True,
)


@RENDER_VARIANTS
def test_rgb_array_frames(make):
    # frame time is a benchmark (scripts/bench_envs.py), not an assertion here
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    env.action_space.seed(0)  # a seeded draw: unseeded actions made this test flaky
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    for _ in range(30):
        env.step(env.action_space.sample())
        frame = env.render()
        assert frame.shape == first.shape and frame.dtype == np.uint8
    assert not np.array_equal(frame, first) or env.unwrapped.trajectory[-1] == tuple(
        env.unwrapped.scene.start
    )


@RENDER_VARIANTS
def test_safe_sets_are_drawn(variant):
    env_id, kwargs = variant
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    before = env.render()
    sc = env.unwrapped.scene
    lo, hi = sc.workspace.bounds
    box = Polytope.from_bounds(lo + 0.3 * (hi - lo), lo + 0.6 * (hi - lo))
    env.unwrapped.set_safe_sets([box])
    after = env.render()
    assert not np.array_equal(before, after)
    env.unwrapped.set_safe_sets(None)
    np.testing.assert_array_equal(env.render(), before)
    env.close()


def test_render_without_mode_warns():
    env = gym.make("SafeDeePC-Workspace2D-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.unwrapped.render() is None


def test_human_mode_runs_headless(monkeypatch):
    import matplotlib.pyplot as plt

    if matplotlib.get_backend().lower() != "agg":
        plt.switch_backend("agg")
    monkeypatch.setattr(plt, "pause", lambda interval: None)
    env = gym.make("SafeDeePC-Mecanum-v0", render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(3):
            env.step(env.action_space.sample())
    n_figs = len(plt.get_fignums())
    assert n_figs >= 1
    env.close()
    assert len(plt.get_fignums()) == n_figs - 1
