"""The environment protocol: env_interface on the project's envs, the tutorial env and bad input."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from tutorial_env import PointRobotEnv

from safe_deepc_gym.data import collect_data
from safe_deepc_gym.envs import EnvInterface, EnvProtocolError, env_interface
from safe_deepc_gym.geometry import Polytope

ADAPTER = {"output_fn": lambda obs, info: obs[:2], "output_indices": (0, 1),
           "equilibrium_input": np.zeros(2)}


class _CountResets(gym.Wrapper):
    resets = 0

    def reset(self, **kw):
        self.resets += 1
        return self.env.reset(**kw)


def test_project_envs_meet_the_protocol(make, variant):
    env = _CountResets(make())
    iface = env_interface(env)
    base = env.unwrapped
    assert env.resets == 0  # n_y is declared (output_dim): env_interface does not touch the env
    assert iface.scene is base.scene and iface.input_set is base.input_set
    assert iface.output_indices == tuple(range(base.position_dim))
    assert iface.n_y == base.output_dim and iface.n_u == base.action_space.shape[0]
    assert iface.input_set.contains(iface.equilibrium_input)
    if variant[0] == "SafeDeePC-Quadcopter-v0":  # the hover thrust m g / 4, in action units
        hover = np.full(4, base.hover_thrust_n)
        np.testing.assert_allclose(hover, 0.5 * 9.81 / 4)
        np.testing.assert_allclose(base.thrust_from_action(iface.equilibrium_input), hover)
        np.testing.assert_array_equal(iface.equilibrium_input, base.action_from_thrust(hover))
        assert np.all(iface.input_set.b - iface.input_set.A @ iface.equilibrium_input > 0)
    else:
        np.testing.assert_array_equal(iface.equilibrium_input, np.zeros(2))
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(iface.output(obs, info), info["output"])
    _, _, _, _, info = env.step(iface.equilibrium_input.astype(np.float32))
    np.testing.assert_array_equal(iface.output(None, info), info["output"])


def test_tutorial_env_through_the_adapter():
    env = PointRobotEnv(measurement_noise_std=0.005)
    assert not hasattr(env, "output_indices") and not hasattr(env, "equilibrium_input")
    iface = env_interface(env, **ADAPTER)  # scene and input set are read from the attributes
    assert iface.scene is env.scene and iface.input_set is env.input_set
    assert iface.n_y == 2 and iface.output_indices == (0, 1)  # n_y measured by one reset
    obs, info = env.reset(seed=1)
    y = iface.output(obs, info)
    np.testing.assert_array_equal(y, obs[:2])
    # the interface is what collect_data needs from the env
    data = collect_data(env, 60, seed=0, input_set=iface.input_set, output_fn=iface.output)
    assert data.y.shape == (60, 2) and np.all(iface.input_set.contains(data.u, 1e-6))


def test_tutorial_env_error_names_what_is_missing_and_how():
    with pytest.raises(EnvProtocolError) as err:
        env_interface(PointRobotEnv())
    assert isinstance(err.value, ValueError)
    assert len(err.value.problems) == 2
    text = str(err.value)
    for piece in ("output_indices", "equilibrium_input"):
        assert f"{piece}: missing" in text
        assert f"env.unwrapped.{piece}" in text and f"{piece}=..." in text
    assert "PointRobotEnv" in text and "docs/env_protocol.md" in text


def test_bare_env_error_lists_every_piece():
    class Bare(gym.Env):
        action_space = gym.spaces.Box(-1, 1, (2,))
        observation_space = gym.spaces.Box(-1, 1, (2,))

        def reset(self, *, seed=None, options=None):
            raise RuntimeError("no reset today")

    with pytest.raises(EnvProtocolError) as err:
        env_interface(Bare())
    names = [p.split(":")[0] for p in err.value.problems]
    assert names == ["scene", "input_set", "output_indices", "equilibrium_input", "n_y"]
    assert "no reset today" in str(err.value) and "n_y=..." in str(err.value)


def test_wrapper_attributes_are_read():
    class Adapter(gym.Wrapper):
        output_indices = (0, 1)
        equilibrium_input = np.zeros(2)
        output_dim = 2

        @staticmethod
        def output_fn(obs, info):
            return obs[:2]

    env = Adapter(PointRobotEnv())
    iface = env_interface(env)
    assert iface.output_indices == (0, 1) and iface.n_y == 2
    np.testing.assert_array_equal(iface.output(np.arange(4.0), {}), [0.0, 1.0])


def test_keywords_override_attributes():
    env = gym.make("SafeDeePC-Mecanum-v0")
    U = Polytope.from_bounds([-0.2, -0.2], [0.2, 0.2])
    iface = env_interface(env, output_indices=[1, 0], input_set=U, scene="two_obstacles",
                          equilibrium_input=[0.1, 0.0])
    assert iface.output_indices == (1, 0) and iface.input_set is U
    assert iface.scene.name == "two_obstacles" and iface.equilibrium_input.tolist() == [0.1, 0]


def test_invalid_pieces_are_all_named_in_one_error():
    env = gym.make("SafeDeePC-Workspace2D-v0")
    with pytest.raises(EnvProtocolError) as err:
        env_interface(env, scene=42, input_set="U", output_indices=[0.5, 1],
                      equilibrium_input=[np.nan, 0.0], output_fn=3, n_y=0)
    names = sorted(p.split(":")[0] for p in err.value.problems)
    assert names == ["equilibrium_input", "input_set", "n_y", "output_fn", "output_indices",
                     "scene"]
    text = str(err.value)
    assert "'U'" in text and "[0.5, 1]" in text and "got 0" in text and "nan" in text


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"equilibrium_input": [2.0, 0.0]}, r"equilibrium_input: \[2.0, 0.0\] is not in U"),
        ({"equilibrium_input": [0.0, 0.0, 0.0]}, r"equilibrium_input: must be 2 finite"),
        ({"equilibrium_input": "stop"}, r"equilibrium_input: must be 2 finite.*'stop'"),
        ({"output_indices": (0, 2)}, r"range\(n_y\) with n_y = 2 \(bad: \[2\]\)"),
        ({"output_indices": (1, 1)}, r"distinct.*repeated"),
        ({"output_indices": (-1, 0)}, r"bad: \[-1\]"),
        ({"output_indices": (0,)}, r"names 1 position entries.*2-D"),
        ({"output_indices": (True, False)}, r"sequence of integers"),
        ({"output_indices": [[0, 1]]}, r"sequence of integers"),
        ({"scene": "nowhere"}, r"scene: .*'nowhere'"),
        ({"scene": "quadcopter_walls"}, r"names 2 position entries.*3-D"),
        ({"input_set": Polytope.from_bounds([-1, -1, -1], [1, 1, 1]),
          "equilibrium_input": np.zeros(3)}, r"U is 3-D but env.action_space has shape \(2,\)"),
        ({"n_y": 2.0}, r"n_y: must be an integer >= 1, got 2.0"),
    ],
)
def test_invalid_piece(kwargs, pattern):
    env = gym.make("SafeDeePC-Workspace2D-v0")
    with pytest.raises(EnvProtocolError, match=pattern):
        env_interface(env, **kwargs)


def test_input_set_without_interior():
    flat = Polytope(np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), [0.0, 0.0, 1.0, 1.0])
    with pytest.raises(EnvProtocolError, match=r"input_set: .*no interior"):
        env_interface(PointRobotEnv(), input_set=flat, **ADAPTER)


def test_property_that_raises_is_reported():
    class Broken(PointRobotEnv):
        @property
        def equilibrium_input(self):
            raise RuntimeError("not calibrated")

    with pytest.raises(EnvProtocolError, match=r"equilibrium_input: .*RuntimeError: not calib"):
        env_interface(Broken(), output_fn=ADAPTER["output_fn"], output_indices=(0, 1))


def test_output_reads_and_checks():
    iface = env_interface(PointRobotEnv(), output_indices=(0, 1), equilibrium_input=[0, 0],
                          n_y=2)
    np.testing.assert_array_equal(iface.output(np.zeros(4), {"output": [1, 2]}), [1.0, 2.0])
    np.testing.assert_array_equal(iface.output(np.array([3.0, 4.0]), {}), [3.0, 4.0])
    np.testing.assert_array_equal(iface.output(np.array([3.0, 4.0])), [3.0, 4.0])
    y = iface.output(None, {"output": [np.nan, np.inf]})  # passed on: the callers flag it
    assert np.isnan(y[0]) and np.isinf(y[1])
    with pytest.raises(EnvProtocolError, match=r"the observation .* not 2 numbers"):
        iface.output(np.zeros(4), {})
    with pytest.raises(EnvProtocolError, match=r"info\['output'\] gave 'a'"):
        iface.output(None, {"output": "a"})


def test_env_interface_is_frozen_and_validated():
    iface = env_interface(PointRobotEnv(), **ADAPTER)
    with pytest.raises(dataclasses.FrozenInstanceError):
        iface.n_y = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        iface.equilibrium_input[0] = 1.0
    with pytest.raises(EnvProtocolError, match=r"(?s)EnvInterface\(...\).*equilibrium_input"):
        EnvInterface(iface.scene, iface.input_set, (0, 1), np.array([5.0, 0.0]), 2)
    again = EnvInterface(iface.scene, iface.input_set, [0, 1], [0, 0], np.int64(2))
    assert again.output_indices == (0, 1) and again.n_y == 2 and again.output_fn is None
