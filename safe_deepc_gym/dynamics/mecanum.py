"""Four-wheel mecanum robot of Sec. 7 (omni-directional base, heading held fixed).

Signal chain per control step (sampling period ``dt_s``, zero-order hold on the command):

1. body-velocity command ``(v_x, v_y)`` in m/s (yaw-rate command 0: the heading stays fixed,
   so body frame = world frame);
2. inverse kinematics (rollers at 45 degrees, wheel order FL, FR, RL, RR)::

       w_FL = (v_x - v_y - (l_x + l_y) w_z) / r      w_FR = (v_x + v_y + (l_x + l_y) w_z) / r
       w_RL = (v_x + v_y - (l_x + l_y) w_z) / r      w_RR = (v_x - v_y + (l_x + l_y) w_z) / r

3. saturation of each commanded wheel speed to ``[-max_wheel_speed_rad_s, max_wheel_speed_rad_s]``;
4. first-order motor lag ``tau dw/dt = w_cmd - w``, discretized exactly:
   ``w_{t+1} = a w_t + (1 - a) w_cmd`` with ``a = exp(-dt / tau)``;
5. forward kinematics ``v_x = r/4 (w_FL + w_FR + w_RL + w_RR)``,
   ``v_y = r/4 (-w_FL + w_FR + w_RL - w_RR)``;
6. position update with the exact integral of the lagged wheel speeds over the step:
   ``int_0^dt w dt = dt w_cmd + tau (1 - a) (w_t - w_cmd)`` mapped through the forward kinematics.

With the default wheel radius 0.05 m and wheel-speed limit 20 rad/s the rim speed limit is
1 m/s, so the saturation region of the wheels is exactly the paper's input set
``|v_x| + |v_y| <= 1 m/s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.dynamics._validation import PositiveParams
from safe_deepc_gym.dynamics.model import RobotModel


@dataclass(frozen=True)
class MecanumParams(PositiveParams):
    """Parameters of the mecanum robot (defaults: the 0.5 m x 0.4 m robot of Sec. 7).

    Attributes
    ----------
    dt_s : float
        Sampling period in s (paper: 0.1 s).
    wheel_radius_m : float
        Wheel radius ``r`` in m.
    half_length_m : float
        ``l_x``: longitudinal distance from the center to a wheel contact point, in m
        (taken at the chassis corner: half of the 0.5 m length).
    half_width_m : float
        ``l_y``: lateral distance from the center to a wheel contact point, in m
        (half of the 0.4 m width).
    motor_time_constant_s : float
        Time constant ``tau`` of the first-order wheel-motor lag, in s.
    max_wheel_speed_rad_s : float
        Wheel-speed saturation, in rad/s.
    max_speed_l1_m_s : float
        Bound on ``|v_x| + |v_y|`` of the command in m/s (paper: 1 m/s, the motor drive limit).
    body_length_m, body_width_m : float
        Footprint in m (used for rendering only).
    """

    dt_s: float = 0.1
    wheel_radius_m: float = 0.05
    half_length_m: float = 0.25
    half_width_m: float = 0.20
    motor_time_constant_s: float = 0.1
    max_wheel_speed_rad_s: float = 20.0
    max_speed_l1_m_s: float = 1.0
    body_length_m: float = 0.5
    body_width_m: float = 0.4


class MecanumRobot(RobotModel):
    """Mecanum base with motor lag and wheel-speed limits (see the module docstring).

    State (6): ``[x_m, y_m, w_FL, w_FR, w_RL, w_RR]`` (position in m, wheel speeds in rad/s).
    Input (2): body-velocity command ``(v_x, v_y)`` in m/s.

    Parameters
    ----------
    params : MecanumParams, optional
        Physical parameters; defaults to the Sec. 7 robot.
    """

    state_dim = 6
    input_dim = 2

    def __init__(self, params: MecanumParams | None = None) -> None:
        p = params if params is not None else MecanumParams()
        self.params = p
        self.dt = float(p.dt_s)
        self._r = float(p.wheel_radius_m)
        self._lxy = float(p.half_length_m + p.half_width_m)
        self._wmax = float(p.max_wheel_speed_rad_s)
        self._a = math.exp(-p.dt_s / p.motor_time_constant_s)
        # exact integral weight of the (w_t - w_cmd) transient over one step, in s
        self._int_transient_s = p.motor_time_constant_s * (1.0 - self._a)

    # -- kinematics -------------------------------------------------------------------------
    def inverse_kinematics(self, v_x: float, v_y: float, w_z: float = 0.0) -> list[float]:
        """Wheel speeds ``[FL, FR, RL, RR]`` in rad/s for a body twist (m/s, m/s, rad/s)."""
        r, k = self._r, self._lxy * w_z
        return [(v_x - v_y - k) / r, (v_x + v_y + k) / r, (v_x + v_y - k) / r, (v_x - v_y + k) / r]

    def forward_kinematics(self, wheels: Sequence[float]) -> tuple[float, float, float]:
        """Body twist ``(v_x m/s, v_y m/s, w_z rad/s)`` from wheel speeds ``[FL, FR, RL, RR]``."""
        w1, w2, w3, w4 = wheels
        q = 0.25 * self._r
        return (
            q * (w1 + w2 + w3 + w4),
            q * (-w1 + w2 + w3 - w4),
            q * (-w1 + w2 - w3 + w4) / self._lxy,
        )

    def body_velocity(self, state: Sequence[float]) -> tuple[float, float]:
        """Current body velocity ``(v_x, v_y)`` in m/s (wheel odometry) of a state."""
        v_x, v_y, _ = self.forward_kinematics(state[2:6])
        return v_x, v_y

    def initial_state(self, position: Sequence[float]) -> FloatArray:
        """State at rest at ``position`` (m)."""
        return np.array([float(position[0]), float(position[1]), 0.0, 0.0, 0.0, 0.0])

    # -- stepping ---------------------------------------------------------------------------
    def step_list(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        """Float-list variant of :meth:`step`."""
        r, wmax, a, c = self._r, self._wmax, self._a, self._int_transient_s
        dt = self.dt
        v_x, v_y = u[0], u[1]
        d = (v_x - v_y) / r  # FL and RR command (yaw-rate command 0)
        s = (v_x + v_y) / r  # FR and RL command
        d = wmax if d > wmax else (-wmax if d < -wmax else d)
        s = wmax if s > wmax else (-wmax if s < -wmax else s)
        w1, w2, w3, w4 = state[2], state[3], state[4], state[5]
        b = 1.0 - a
        n1, n2, n3, n4 = a * w1 + b * d, a * w2 + b * s, a * w3 + b * s, a * w4 + b * d
        # integrated wheel angles over the step (rad)
        i1, i2 = dt * d + c * (w1 - d), dt * s + c * (w2 - s)
        i3, i4 = dt * s + c * (w3 - s), dt * d + c * (w4 - d)
        q = 0.25 * r
        return [
            state[0] + q * (i1 + i2 + i3 + i4),
            state[1] + q * (-i1 + i2 + i3 - i4),
            n1,
            n2,
            n3,
            n4,
        ]
