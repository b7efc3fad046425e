"""Robot physics used by the environments, kept apart from the thin env classes.

Every model is a :class:`RobotModel` with a frozen, validated parameter dataclass (units in the
field names) and two step functions:

- ``step(state, u) -> next_state`` on numpy arrays (pure, for users and tests);
- ``step_list(state, u) -> next_state`` on python floats (allocation-light, used by the envs).

Models
------
:class:`PointRobot`
    Example 2.3 of the paper: ``y_{t+1} = y_t + dt u``.
:class:`MecanumRobot`
    Sec. 7: four-wheel mecanum base with inverse kinematics, first-order motor lag, wheel-speed
    saturation and forward kinematics.
:class:`Quadcopter`
    Sec. 6.1: 12-state quadcopter driven by four rotor thrusts, ``"linear"`` (hover
    linearization, exact zero-order hold) or ``"nonlinear"`` (rigid body, RK4).
"""

from safe_deepc_gym.dynamics.mecanum import MecanumParams, MecanumRobot
from safe_deepc_gym.dynamics.model import RobotModel
from safe_deepc_gym.dynamics.point import PointRobot, PointRobotParams
from safe_deepc_gym.dynamics.quadcopter import (
    QUADCOPTER_MODELS,
    STATE_NAMES,
    Quadcopter,
    QuadcopterParams,
)

__all__ = [
    "QUADCOPTER_MODELS",
    "STATE_NAMES",
    "MecanumParams",
    "MecanumRobot",
    "PointRobot",
    "PointRobotParams",
    "Quadcopter",
    "QuadcopterParams",
    "RobotModel",
]
