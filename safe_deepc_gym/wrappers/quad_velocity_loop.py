"""The quadcopter as a velocity-commanded robot: a PD loop wrapped around its rotor thrusts.

The action of the wrapped env becomes a velocity command ``v_cmd`` (m/s, box
``|v_cmd|_inf <= v_max``); :class:`~safe_deepc_gym.data.hold.QuadAttitudeLoop` turns it into
rotor thrusts at the measured state. The closed loop ``v_cmd -> y`` is what DeePC learns from
data in the "controlled quadcopter" variant of Sec. 6.1. The applied thrust is
``info["thrust"]``; ``info["applied_action"]`` is the velocity command.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .._typing import FloatArray
from ..data.hold import QuadAttitudeLoop
from ..geometry import Polytope

__all__ = ["QuadVelocityLoop"]


class QuadVelocityLoop(gym.Wrapper):  # type: ignore[type-arg]
    """Hand-tuned PD velocity/attitude loop on the measured quadcopter state (no model).

    Parameters
    ----------
    env : gymnasium.Env
        A ``SafeDeePC-Quadcopter-v0`` env.
    v_max : float
        Bound of the velocity command (m/s).
    k_v, w_att : float
        Gains of :class:`~safe_deepc_gym.data.hold.QuadAttitudeLoop`.
    """

    def __init__(self, env: gym.Env, v_max: float = 0.5, k_v: float = 3.0,  # type: ignore[type-arg]
                 w_att: float = 15.0) -> None:
        super().__init__(env)
        self._loop = QuadAttitudeLoop(env.unwrapped.robot.params,  # type: ignore[attr-defined]
                                      k_v=k_v, w_att=w_att)
        self.v_max = float(v_max)
        self.input_set = Polytope.from_bounds(-self.v_max * np.ones(3), self.v_max * np.ones(3))
        self.action_space = gym.spaces.Box(-self.v_max, self.v_max, (3,), np.float64)
        self._y = np.zeros(12)
        base = env.unwrapped  # thrusts <-> actions (normalize_actions=True)
        self._to_action = getattr(base, "action_from_thrust", np.asarray)
        self._to_thrust = getattr(base, "thrust_from_action", np.asarray)

    def thrust(self, v_cmd: FloatArray) -> FloatArray:
        """Rotor thrusts (N) for the velocity command at the last measured state."""
        return self.thrust_at(self._y, v_cmd)

    def thrust_at(self, y: FloatArray, v_cmd: FloatArray) -> FloatArray:
        """Rotor thrusts (N) of the PD loop for the velocity command at the 12-state ``y``."""
        return self._loop.thrust_at(y, v_cmd)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and remember the measured state."""
        obs, info = self.env.reset(**kwargs)
        self._y = np.asarray(info["output"], dtype=np.float64)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Apply the velocity command through the PD loop for one 0.01 s step."""
        a = np.clip(np.asarray(action, dtype=np.float64).ravel(), -self.v_max, self.v_max)
        obs, r, term, trunc, info = self.env.step(self._to_action(self.thrust(a)))
        info = dict(info)
        info["thrust"] = np.asarray(self._to_thrust(info["applied_action"]), dtype=np.float64)
        info["applied_action"] = a
        self._y = np.asarray(info["output"], dtype=np.float64)
        return obs, r, term, trunc, info
