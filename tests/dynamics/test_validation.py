"""Parameter validation of the robot models."""

from __future__ import annotations

import pytest

from safe_deepc_gym.dynamics import MecanumParams, PointRobotParams, Quadcopter, QuadcopterParams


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


def test_invalid_field_is_named_in_declaration_order():
    with pytest.raises(ValueError, match=r"MecanumParams\.dt_s must be"):
        MecanumParams(dt_s=-1.0, body_width_m=-1.0)
