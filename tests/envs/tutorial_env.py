"""The tutorial env of docs/env_protocol.md: a user's own Gymnasium env, not a SafeDeePCEnv.

It exposes the scene and the input set as attributes; the measured output, the position
indices and the stop input come through the adapter keywords of ``env_interface``. The code
below the docstring is the doc's first snippet verbatim (tests/envs/test_protocol_doc.py).
"""

import gymnasium as gym
import numpy as np

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene


class PointRobotEnv(gym.Env):
    """A point robot, p+ = p + dt u, in a 2 m x 2 m room with one box obstacle."""

    def __init__(self, measurement_noise_std: float = 0.0) -> None:
        self.dt = 0.1
        self.noise_std = measurement_noise_std
        self.action_space = gym.spaces.Box(-0.5, 0.5, (2,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float64)
        # two pieces of the protocol as attributes: the scene and the true input set U
        self.scene = Scene(
            workspace=Polytope.from_bounds([0.0, 0.0], [2.0, 2.0]),
            obstacles=(Polytope.from_bounds([0.8, 0.6], [1.2, 1.4]),),
            start=np.array([0.3, 1.0]),
            target=Polytope.from_center_size([1.7, 1.0], 0.2),
            d_min=0.1,
        )
        self.input_set = Polytope.from_bounds([-0.5, -0.5], [0.5, 0.5])
        self._goal = np.array([1.7, 1.0])
        self._p = self.scene.start.copy()

    def _obs(self) -> np.ndarray:
        y = self._p + self.noise_std * self.np_random.standard_normal(2)
        return np.concatenate([y, self._goal - y])  # [measured position, offset to goal]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._p = self.scene.start.copy()
        return self._obs(), {"clearance": float(self.scene.clearance(self._p))}

    def step(self, action):
        u = np.clip(np.asarray(action, dtype=np.float64), -0.5, 0.5)
        self._p = self._p + self.dt * u
        clearance = float(self.scene.clearance(self._p))
        crashed = clearance <= 0.0 or not self.scene.in_workspace(self._p)
        arrived = bool(self.scene.in_target(self._p))
        reward = 1.0 if arrived else (-1.0 if crashed else 0.0)
        return self._obs(), reward, arrived or crashed, False, {"clearance": clearance}
