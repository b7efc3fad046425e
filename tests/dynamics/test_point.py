"""Point robot dynamics against closed-form motion."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.dynamics import PointRobot, PointRobotParams


def test_point_robot_straight_line():
    robot = PointRobot()
    y = np.array([0.25, 0.25])
    u = np.array([0.6, -0.4])
    for _ in range(30):
        y = robot.step(y, u)
    np.testing.assert_allclose(y, [0.25 + 3.0 * 0.6, 0.25 - 3.0 * 0.4], atol=1e-12)


def test_point_robot_list_matches_numpy():
    robot = PointRobot(PointRobotParams(dt_s=0.05))
    y = [1.0, 2.0]
    assert robot.step_list(y, (1.0, -1.0)) == pytest.approx([1.05, 1.95])
    np.testing.assert_allclose(robot.step(np.array(y), np.array([1.0, -1.0])), [1.05, 1.95])
