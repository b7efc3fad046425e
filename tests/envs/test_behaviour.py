"""Semantics of the envs: action mapping, info keys, reward, termination, noise, reset options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.envs import MecanumEnv, QuadcopterEnv, Workspace2DEnv
from safe_deepc_gym.envs.base import REWARD_COLLISION, REWARD_PROGRESS_PER_M, REWARD_SUCCESS
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, get_scene

# ----------------------------------------------------------------------------- common API


def test_unwrapped_attributes(make):
    env = make(measurement_noise_std=0.0)
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    assert isinstance(u.input_set, Polytope) and u.input_set.dim == env.action_space.shape[0]
    assert isinstance(u.scene, Scene)
    assert u.dt > 0
    y = info["output"]
    assert y.dtype == np.float64
    np.testing.assert_allclose(y[u.output_indices], u.scene.start)
    assert set(info) >= {"output", "clearance", "cost", "is_success", "collision"}
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert set(info) >= {
        "output", "applied_action", "action_clipped", "clearance", "cost", "is_success",
    }  # fmt: skip
    assert isinstance(info["action_clipped"], bool)
    assert u.input_set.contains(info["applied_action"])
    # offset to target at the end of the observation
    n = u.scene.dim
    np.testing.assert_allclose(
        obs[-n:], (u.scene.target.center - info["output"][u.output_indices]).astype(np.float32),
        rtol=1e-6, atol=1e-6,
    )  # fmt: skip


def test_clearance_and_cost_match_scene(make):
    env = make(terminate_on_collision=False, measurement_noise_std=0.0)
    env.reset(seed=1)
    sc = env.unwrapped.scene
    idx = env.unwrapped.output_indices
    for _ in range(100):
        _, _, _, _, info = env.step(env.action_space.sample())
        p = info["output"][idx]  # no measurement noise: equals the true position
        assert info["clearance"] == pytest.approx(sc.clearance(p), abs=1e-12)
        unsafe = (not sc.in_workspace(p)) or sc.clearance(p) < sc.d_min
        assert info["cost"] == (1.0 if unsafe else 0.0)


# ----------------------------------------------------------------------------- action mapping


@pytest.mark.parametrize("cls", [Workspace2DEnv, MecanumEnv])
@pytest.mark.parametrize(
    "action, expected, clipped",
    [
        ([0.3, -0.2], [0.3, -0.2], False),
        ([1.0, 1.0], [0.5, 0.5], True),  # radial scaling onto |u|_1 = 1
        ([-3.0, 1.0], [-0.75, 0.25], True),
        ([0.0, -1.0], [0.0, -1.0], False),  # on the boundary: unchanged
    ],
)
def test_diamond_action_mapping(cls, action, expected, clipped):
    env = cls()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array(action, dtype=np.float32))
    np.testing.assert_allclose(info["applied_action"], expected, atol=1e-7)
    assert info["action_clipped"] is clipped
    assert env.input_set.contains(info["applied_action"])


def test_quadcopter_action_clipping():
    env = QuadcopterEnv()  # the default: [-1, 1]^4
    env.reset(seed=0)
    tmax = env.robot.params.max_thrust_n
    _, _, _, _, info = env.step(np.array([-3.0, 0.5, 10.0, 1.0], dtype=np.float32))
    np.testing.assert_allclose(info["applied_action"], [-1.0, 0.5, 1.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(info["thrust"], [0.0, 0.75 * tmax, tmax, tmax], rtol=1e-6)
    assert info["action_clipped"] is True
    _, _, _, _, info = env.step(np.full(4, -1.0, dtype=np.float32))
    assert info["action_clipped"] is False


def test_quadcopter_thrust_clipping():
    env = QuadcopterEnv(normalize_actions=False)  # the paper's units: thrusts in N
    env.reset(seed=0)
    tmax = env.robot.params.max_thrust_n
    _, _, _, _, info = env.step(np.array([-1.0, 0.5, 10.0, tmax], dtype=np.float32))
    np.testing.assert_allclose(info["applied_action"], [0.0, 0.5, tmax, tmax], rtol=1e-6)
    np.testing.assert_array_equal(info["thrust"], info["applied_action"])
    assert info["action_clipped"] is True
    _, _, _, _, info = env.step(np.full(4, 1.0, dtype=np.float32))
    assert info["action_clipped"] is False


# ----------------------------------------------------------------------------- closed-form motion


def test_workspace2d_straight_line_through_env():
    env = Workspace2DEnv(scene="six_obstacles")
    _, info = env.reset(seed=0)
    y0 = info["output"]
    u = np.array([0.4, 0.0], dtype=np.float32)
    for k in range(1, 5):
        _, _, _, _, info = env.step(u)
        np.testing.assert_allclose(info["output"], y0 + k * 0.1 * np.array([0.4, 0.0]), atol=1e-7)


def test_mecanum_env_velocity_converges():
    env = MecanumEnv(measurement_noise_std=0.0)
    env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(np.array([0.5, 0.2], dtype=np.float32))
    np.testing.assert_allclose(obs[2:4], [0.5, 0.2], atol=1e-6)


@pytest.mark.parametrize("normalize_actions", [True, False])
@pytest.mark.parametrize("dynamics", ["linear", "nonlinear"])
def test_quadcopter_env_hover(dynamics, normalize_actions):
    env = QuadcopterEnv(dynamics=dynamics, normalize_actions=normalize_actions)
    _, info = env.reset(seed=0)
    y0 = info["output"].copy()
    assert y0.shape == (12,)
    hover = env.action_from_thrust(np.full(4, env.hover_thrust_n))  # 0 when normalised
    np.testing.assert_allclose(hover, env.equilibrium_input)
    for _ in range(100):
        _, _, term, _, info = env.step(hover)
        assert not term
    np.testing.assert_allclose(info["output"], y0, atol=1e-6)


# ----------------------------------------------------------------------------- reward / termination


def _corridor_scene() -> Scene:
    return Scene(
        workspace=Polytope.from_bounds([0.0, 0.0], [2.0, 1.0]),
        obstacles=(Polytope.from_bounds([1.0, 0.0], [1.2, 0.4]),),
        start=np.array([0.2, 0.5]),
        target=Polytope.from_center_size([0.5, 0.5], 0.1),
        d_min=0.05,
        name="corridor",
    )


def test_success_terminates_with_bonus():
    env = Workspace2DEnv(scene=_corridor_scene())
    env.reset(seed=0)
    rewards, infos = [], []
    for _ in range(10):
        _, r, term, trunc, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        rewards.append(r)
        infos.append(info)
        if term:
            break
    assert term and info["is_success"]
    assert len(rewards) == 3  # 0.2 -> 0.3 -> 0.4 -> 0.5
    assert rewards[0] == pytest.approx(REWARD_PROGRESS_PER_M * 0.1)
    assert rewards[-1] == pytest.approx(REWARD_PROGRESS_PER_M * 0.1 + REWARD_SUCCESS)


def test_collision_terminates_or_not():
    scene = _corridor_scene()
    for terminate in (True, False):
        env = Workspace2DEnv(scene=scene, terminate_on_collision=terminate)
        env.reset(seed=0, options={"start": [0.95, 0.2]})
        _, r, term, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))  # x -> 1.05
        assert info["collision"] and info["clearance"] == 0.0 and info["cost"] == 1.0
        progress = np.hypot(0.45, 0.3) - np.hypot(0.55, 0.3)
        assert r == pytest.approx(REWARD_PROGRESS_PER_M * progress + REWARD_COLLISION)
        assert term is terminate


def test_leaving_workspace_is_collision():
    env = Workspace2DEnv(scene=_corridor_scene())
    env.reset(seed=0, options={"start": [0.05, 0.5]})
    _, _, term, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
    assert term and info["collision"] and info["cost"] == 1.0 and not info["is_success"]


def test_time_limit_truncates():
    env = gym.make("SafeDeePC-Workspace2D-v0", max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
    assert trunc and not term


# ----------------------------------------------------------------------------- noise and resets


def test_measurement_noise_statistics():
    env = Workspace2DEnv(measurement_noise_std=0.01)
    env.reset(seed=0)
    ys = np.array([env.step(np.zeros(2))[4]["output"] for _ in range(4000)])
    err = ys - env.scene.start
    assert abs(err.mean()) < 1e-3
    assert err.std() == pytest.approx(0.01, rel=0.05)


def test_process_noise_moves_true_state():
    env = Workspace2DEnv(process_noise_std=0.01)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(2))
    assert not np.allclose(info["output"], env.scene.start)


def test_reset_scene_option_and_kwarg():
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles")
    _, info = env.reset(seed=0)
    assert env.unwrapped.scene.name == "two_obstacles"
    np.testing.assert_allclose(info["output"], [0.05, 0.15])
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="six_obstacles")
    sc = get_scene("two_obstacles")  # fits in six_obstacles' observation bounds
    obs, info = env.reset(options={"scene": sc})
    assert env.unwrapped.scene is sc
    np.testing.assert_allclose(info["output"], sc.start)
    assert env.observation_space.contains(obs)
    env.reset()  # the scene stays
    assert env.unwrapped.scene is sc


def test_reset_scene_must_fit_the_observation_bounds():
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles")
    with pytest.raises(ValueError, match=r"six_obstacles does not fit the observation bounds.*"
                                         r"gym.make\(id, scene=...\)"):
        env.reset(options={"scene": "six_obstacles"})
    assert env.unwrapped.scene.name == "two_obstacles"  # unchanged


def test_random_start_is_safe_and_seeded(make):
    env = make(measurement_noise_std=0.0)
    sc = env.unwrapped.scene
    idx = env.unwrapped.output_indices
    starts = []
    for seed in range(20):
        _, info = env.reset(seed=seed, options={"random_start": True})
        p = info["output"][idx]
        assert sc.is_safe(p) and not sc.in_target(p)
        starts.append(p)
    _, info = env.reset(seed=3, options={"random_start": True})
    np.testing.assert_array_equal(info["output"][idx], starts[3])
    assert len({tuple(s) for s in starts}) == 20
