"""Point robot of Example 2.3: the input is the velocity, ``y_{t+1} = y_t + dt u``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.dynamics._validation import PositiveParams
from safe_deepc_gym.dynamics.model import RobotModel


@dataclass(frozen=True)
class PointRobotParams(PositiveParams):
    """Parameters of the point robot.

    Attributes
    ----------
    dt_s : float
        Sampling period in seconds (paper: 0.1 s).
    max_speed_l1_m_s : float
        Bound on ``|v_x| + |v_y|`` in m/s; the input set is
        ``U = {u : |u_1| + |u_2| <= max_speed_l1_m_s}`` (paper: 1 m/s).
    """

    dt_s: float = 0.1
    max_speed_l1_m_s: float = 1.0


class PointRobot(RobotModel):
    """Planar single integrator (Example 2.3).

    State and output are the position ``(x, y)`` in m; the input is the velocity
    ``(v_x, v_y)`` in m/s. The model does not bound the input: mapping into ``U`` is the
    caller's (the env's) job.

    Parameters
    ----------
    params : PointRobotParams, optional
        Physical parameters; defaults to the paper's values.
    """

    state_dim = 2
    input_dim = 2

    def __init__(self, params: PointRobotParams | None = None) -> None:
        self.params = params if params is not None else PointRobotParams()
        self.dt = float(self.params.dt_s)

    def step(self, state: FloatArray, u: FloatArray) -> FloatArray:
        """Return the next position ``state + dt * u`` (new float64 array; batches ``(k, 2)``)."""
        return np.asarray(state, dtype=np.float64) + self.dt * np.asarray(u, dtype=np.float64)

    def step_list(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        """Float-list variant of :meth:`step` (no numpy allocation)."""
        dt = self.dt
        return [state[0] + dt * u[0], state[1] + dt * u[1]]
