"""Quadcopter dynamics against closed-form motion."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.dynamics import Quadcopter
from safe_deepc_gym.dynamics.quadcopter import euler_to_quaternion, quaternion_to_euler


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
