"""Mecanum dynamics against closed-form motion."""

from __future__ import annotations

import math

import numpy as np

from safe_deepc_gym.dynamics import MecanumParams, MecanumRobot


def test_mecanum_kinematics_roundtrip():
    robot = MecanumRobot()
    for twist in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, -0.5, 0.7)]:
        wheels = robot.inverse_kinematics(*twist)
        np.testing.assert_allclose(robot.forward_kinematics(wheels), twist, atol=1e-12)


def test_mecanum_constant_command_first_order_lag():
    p = MecanumParams()
    robot = MecanumRobot(p)
    s = robot.initial_state([0.0, 0.0])
    cmd = np.array([0.4, -0.3])
    a = math.exp(-p.dt_s / p.motor_time_constant_s)
    for k in range(1, 40):
        s = robot.step(s, cmd)
        v = np.array(robot.body_velocity(s))
        # velocity: v_k = (1 - a^k) v_cmd
        np.testing.assert_allclose(v, (1.0 - a**k) * cmd, atol=1e-12)
        # position: integral of v_cmd (1 - exp(-t/tau)) from 0 to t = k dt
        t = k * p.dt_s
        tau = p.motor_time_constant_s
        np.testing.assert_allclose(s[:2], cmd * (t - tau * (1.0 - math.exp(-t / tau))), atol=1e-12)
    np.testing.assert_allclose(robot.body_velocity(s), cmd, atol=1e-6)


def test_mecanum_wheel_saturation():
    p = MecanumParams()
    robot = MecanumRobot(p)
    s = robot.initial_state([0.0, 0.0])
    for _ in range(100):
        s = robot.step(s, np.array([3.0, 0.0]))  # far beyond |v|_1 <= 1
    assert np.all(np.abs(s[2:]) <= p.max_wheel_speed_rad_s + 1e-9)
    np.testing.assert_allclose(
        robot.body_velocity(s), [p.max_wheel_speed_rad_s * p.wheel_radius_m, 0.0], atol=1e-9
    )


def test_mecanum_heading_stays_fixed():
    robot = MecanumRobot()
    s = robot.initial_state([0.0, 0.0])
    rng = np.random.default_rng(0)
    for _ in range(50):
        s = robot.step(s, rng.uniform(-2, 2, size=2))
        assert abs(robot.forward_kinematics(s[2:])[2]) < 1e-12
