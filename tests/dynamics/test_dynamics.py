"""Dynamics against closed-form motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safe_deepc_gym.dynamics import (
    MecanumParams,
    MecanumRobot,
    PointRobot,
    PointRobotParams,
    Quadcopter,
    QuadcopterParams,
)
from safe_deepc_gym.dynamics.quadcopter import euler_to_quaternion, quaternion_to_euler

# ----------------------------------------------------------------------------- point robot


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


# ----------------------------------------------------------------------------- mecanum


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


# ----------------------------------------------------------------------------- quadcopter


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_quadcopter_hover_is_equilibrium(model):
    quad = Quadcopter(model=model)
    s0 = quad.hover_state([1.0, 0.5, 0.5])
    s = s0.copy()
    u = np.full(4, quad.hover_thrust_n)
    for _ in range(200):
        s = quad.step(s, u)
    np.testing.assert_allclose(s, s0, atol=1e-12)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_quadcopter_free_fall(model):
    quad = Quadcopter(model=model)
    g = quad.params.gravity_m_s2
    s = quad.hover_state([0.0, 0.0, 5.0])
    n = 50
    for _ in range(n):
        s = quad.step(s, np.zeros(4))
    t = n * quad.dt
    np.testing.assert_allclose(s[2], 5.0 - 0.5 * g * t**2, atol=1e-10)
    np.testing.assert_allclose(s[5], -g * t, atol=1e-10)
    np.testing.assert_allclose(np.delete(s, [2, 5]), 0.0, atol=1e-12)


def test_quadcopter_linear_and_nonlinear_agree_for_small_deviations():
    lin, nonlin = Quadcopter(model="linear"), Quadcopter(model="nonlinear")
    rng = np.random.default_rng(1)
    s_lin = lin.hover_state([1.0, 1.0, 1.0])
    s_lin[3:] = rng.normal(scale=1e-3, size=9)
    s_non = s_lin.copy()
    for _ in range(30):  # 0.3 s
        u = lin.hover_thrust_n + rng.uniform(-1e-3, 1e-3, size=4)
        s_lin, s_non = lin.step(s_lin, u), nonlin.step(s_non, u)
    np.testing.assert_allclose(s_lin, s_non, atol=1e-5)
    # and the deviation is not trivially zero
    assert np.max(np.abs(s_lin[3:])) > 1e-4


def test_quadcopter_torque_directions():
    quad = Quadcopter(model="nonlinear")
    h = quad.hover_thrust_n
    d = 0.05
    s = quad.step(quad.hover_state([0, 0, 1]), np.array([h, h + d, h, h - d]))
    assert s[9] > 0 and abs(s[10]) < 1e-12  # roll rate up
    s = quad.step(quad.hover_state([0, 0, 1]), np.array([h - d, h, h + d, h]))
    assert s[10] > 0 and abs(s[9]) < 1e-12  # pitch rate up
    s = quad.step(quad.hover_state([0, 0, 1]), np.array([h + d, h - d, h + d, h - d]))
    assert s[11] > 0  # yaw rate up


def test_quadcopter_zoh_matches_continuous_matrices():
    quad = Quadcopter(model="linear")
    dt = quad.dt
    # first-order consistency of the exact ZOH with the continuous model
    np.testing.assert_allclose(quad.A_d, np.eye(12) + dt * quad.A_c, atol=dt**2 * 10)
    np.testing.assert_allclose(quad.B_d, dt * quad.B_c, atol=dt**2 * 200)


def test_quadcopter_tumbling_stays_finite():
    quad = Quadcopter(model="nonlinear")
    rng = np.random.default_rng(3)
    s = quad.hover_state([0, 0, 0])
    for _ in range(2000):
        s = quad.step(s, rng.uniform(0, quad.params.max_thrust_n, size=4))
    assert np.all(np.isfinite(s))


def test_euler_quaternion_roundtrip():
    rng = np.random.default_rng(0)
    for _ in range(100):
        e = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        np.testing.assert_allclose(quaternion_to_euler(*euler_to_quaternion(*e)), e, atol=1e-9)


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "factory, field, value",
    [
        (PointRobotParams, "dt_s", 0.0),
        (PointRobotParams, "max_speed_l1_m_s", -1.0),
        (MecanumParams, "motor_time_constant_s", float("nan")),
        (MecanumParams, "wheel_radius_m", -0.05),
        (QuadcopterParams, "mass_kg", 0.0),
        (QuadcopterParams, "dt_s", float("inf")),
    ],
)
def test_params_reject_bad_values(factory, field, value):
    with pytest.raises(ValueError, match=field):
        factory(**{field: value})


def test_quadcopter_params_reject_too_weak_rotors():
    with pytest.raises(ValueError, match="max_thrust_n"):
        QuadcopterParams(max_thrust_n=1.0)


def test_quadcopter_rejects_unknown_model():
    with pytest.raises(ValueError, match="'nonlin'.*linear"):
        Quadcopter(model="nonlin")
