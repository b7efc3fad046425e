from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.envs.actions import (
    action_floats,
    check_noise_std,
    clip_to_box,
    map_to_l1_ball,
    velocity_input,
)


def test_velocity_input_is_the_diamond():
    U, space = velocity_input(0.5)
    assert U.contains([0.25, 0.25]) and not U.contains([0.3, 0.3])
    np.testing.assert_array_equal(space.low, [-0.5, -0.5])
    assert space.dtype == np.float32


def test_map_to_l1_ball_keeps_the_direction():
    u, clipped = map_to_l1_ball([3.0, -1.0], 1.0)
    assert clipped and u == pytest.approx([0.75, -0.25])
    assert map_to_l1_ball([0.2, 0.3], 1.0) == ([0.2, 0.3], False)


def test_clip_to_box():
    assert clip_to_box([-1.0, 0.5, 3.0], 2.0) == ([0.0, 0.5, 2.0], True)
    assert clip_to_box([0.0, 2.0], 2.0) == ([0.0, 2.0], False)


def test_argument_errors():
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        action_floats([1.0], 2)
    with pytest.raises(ValueError, match="finite"):
        action_floats([1.0, np.nan], 2)
    with pytest.raises(ValueError, match="standard deviation"):
        check_noise_std("measurement_noise_std", -1.0)
