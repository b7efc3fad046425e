"""Bad input raises ValueError naming the offending value and the fix."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.envs import MecanumEnv, QuadcopterEnv, Workspace2DEnv
from safe_deepc_gym.geometry import Polytope

W2D, MEC, QUAD = "SafeDeePC-Workspace2D-v0", "SafeDeePC-Mecanum-v0", "SafeDeePC-Quadcopter-v0"


@pytest.mark.parametrize(
    "env_id, kwargs, pattern",
    [
        (W2D, {"scene": "six_obstacle"}, r"'six_obstacle'.*six_obstacles"),
        (MEC, {"scene": "nowhere"}, r"'nowhere'.*mecanum_lab"),
        (W2D, {"scene": "quadcopter_walls"}, r"2-D scene.*3-D.*quadcopter_walls"),
        (QUAD, {"scene": "six_obstacles"}, r"3-D scene.*2-D.*six_obstacles"),
        (W2D, {"scene": 42}, r"name or a Scene"),
        (QUAD, {"dynamics": "nonlin"}, r"'nonlin'.*\['linear', 'nonlinear'\]"),
        (QUAD, {"dynamics": "Linear"}, r"'Linear'"),
        (W2D, {"process_noise_std": -0.1}, r"process_noise_std.*>= 0, got -0.1"),
        (MEC, {"measurement_noise_std": -1e-3}, r"measurement_noise_std.*-0.001"),
        (QUAD, {"measurement_noise_std": float("nan")}, r"measurement_noise_std.*nan"),
        (W2D, {"process_noise_std": "big"}, r"process_noise_std.*'big'"),
        (MEC, {"render_mode": "rgb"}, r"'rgb'.*rgb_array"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")
def test_constructor_errors(env_id, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("cls", [Workspace2DEnv, MecanumEnv, QuadcopterEnv])
@pytest.mark.parametrize(
    "options, pattern",
    [
        ({"sceen": "six_obstacles"}, r"\['sceen'\].*options are"),
        ({"start": [1.0]}, r"options\['start'\].*dimension"),
        ({"start": [0.1, 0.1, 0.1, 0.1]}, r"options\['start'\].*dimension"),
        ({"start": [0.2, 0.2, 0.2], "random_start": True}, r"either"),
        ({"scene": "unknown_scene"}, r"'unknown_scene'"),
    ],
)
def test_reset_option_errors(cls, options, pattern):
    env = cls()
    with pytest.raises(ValueError, match=pattern):
        env.reset(seed=0, options=options)


def test_start_outside_workspace():
    env = Workspace2DEnv()
    with pytest.raises(ValueError, match=r"\[-1.0, 0.5\] is outside the workspace"):
        env.reset(options={"start": [-1.0, 0.5]})


@pytest.mark.parametrize(
    "cls, start, pattern",
    [
        # six_obstacles: obstacle 0 is [0.7, 1.0] x [0, 1], workspace [0, 3] x [0, 2.5]
        (Workspace2DEnv, [0.8, 0.5],
         r"\[0.8, 0.5\] is inside obstacle 0 of scene 'six_obstacles' \(bounding box "
         r"\[0.7, 0.0\] to \[1.0, 1.0\]"),
        (Workspace2DEnv, [0.7, 0.5], r"inside obstacle 0"),  # on its boundary: clearance 0
        (Workspace2DEnv, [3.5, 1.0], r"outside the workspace of scene 'six_obstacles' "
                                     r"\(bounds \[0.0, 0.0\] to \[3.0, 2.5\]\)"),
        (MecanumEnv, [0.75, 0.3], r"inside obstacle 0 of scene 'mecanum_lab'"),
        (QuadcopterEnv, [3.1, 1.0, 2.0], r"inside obstacle 0 of scene 'quadcopter_walls'"),
        (QuadcopterEnv, [5.0, 1.0, -0.1], r"outside the workspace"),
        (Workspace2DEnv, [np.nan, 0.5], r"finite point of dimension 2, got \[nan, 0.5\]"),
        (MecanumEnv, [np.inf, 0.5], r"finite point.*inf"),
        (Workspace2DEnv, "corner", r"finite point of dimension 2, got 'corner'"),
        (Workspace2DEnv, [[0.2, 0.2], [0.3, 0.3]], r"finite point of dimension 2"),
    ],
)
def test_start_that_cannot_be_honoured(cls, start, pattern):
    env = cls()
    with pytest.raises(ValueError, match=pattern) as err:
        env.reset(seed=0, options={"start": start})
    assert "random_start" in str(err.value) and "scene's start" in str(err.value)  # the fix


def test_start_closer_than_d_min_is_accepted():
    env = MecanumEnv()  # d_min = 0.25 m; obstacle 0 starts at x = 0.6
    _, info = env.reset(seed=0, options={"start": [0.5, 0.3]})
    assert 0.0 < info["clearance"] < env.scene.d_min and info["cost"] == 1.0
    assert not info["collision"]


@pytest.mark.parametrize(
    "cls, action, pattern",
    [
        (Workspace2DEnv, np.zeros(3), r"2 numbers.*shape \(3,\)"),
        (MecanumEnv, np.zeros((1, 2)), r"2 numbers.*shape \(1, 2\)"),
        (QuadcopterEnv, np.zeros(2), r"4 numbers"),
        (Workspace2DEnv, 0.5, r"2 numbers"),
        (Workspace2DEnv, np.array([np.nan, 0.0]), r"finite.*nan"),
        (QuadcopterEnv, np.array([1.0, np.inf, 1.0, 1.0]), r"finite"),
    ],
)
def test_action_errors(cls, action, pattern):
    env = cls()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step(action)


def test_safe_set_dimension_error():
    env = Workspace2DEnv()
    with pytest.raises(ValueError, match=r"safe set 1 must be a 2-D Polytope"):
        env.set_safe_sets(
            [Polytope.from_bounds([0, 0], [1, 1]), Polytope.from_bounds([0, 0, 0], [1, 1, 1])]
        )
