"""The interface every robot model of :mod:`safe_deepc_gym.dynamics` has.

A model is a discrete-time map ``x_{t+1} = f(x_t, u_t)`` with the sampling period ``dt`` (s)
held by a zero-order hold on ``u``. It steps python float lists (:meth:`RobotModel.step_list`,
allocation-light, what the envs call) and, through the same arithmetic, numpy arrays
(:meth:`RobotModel.step`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from safe_deepc_gym._typing import FloatArray

__all__ = ["RobotModel"]


class RobotModel:
    """Base class of the robot models: ``state_dim``, ``input_dim``, ``dt`` and the steps."""

    #: length of the state vector
    state_dim: ClassVar[int]
    #: length of the input vector
    input_dim: ClassVar[int]
    #: sampling period in s
    dt: float

    def step(self, state: FloatArray, u: FloatArray) -> FloatArray:
        """Return the next state (new float64 array) for the input ``u``."""
        s = np.asarray(state, dtype=np.float64).tolist()
        uu = np.asarray(u, dtype=np.float64).tolist()
        return np.array(self.step_list(s, uu))

    def step_list(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        """Float-list variant of :meth:`step`."""
        raise NotImplementedError
