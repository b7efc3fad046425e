"""The shared model interface: ``step`` is ``step_list`` on arrays."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.dynamics import MecanumRobot, PointRobot, Quadcopter, RobotModel


@pytest.mark.parametrize("robot", [PointRobot(), MecanumRobot(), Quadcopter(model="linear"),
                                   Quadcopter(model="nonlinear")], ids=type)
def test_step_is_step_list_on_arrays(robot):
    assert isinstance(robot, RobotModel)
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.1, 0.1, robot.state_dim)
    u = rng.uniform(0.0, 1.0, robot.input_dim)
    nxt = robot.step(x, u)
    assert nxt.dtype == np.float64 and nxt.shape == (robot.state_dim,)
    assert nxt.tolist() == robot.step_list(x.tolist(), u.tolist())
