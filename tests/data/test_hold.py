import numpy as np
import pytest

from safe_deepc_gym.data import QuadAttitudeLoop, hold_position
from safe_deepc_gym.dynamics import QuadcopterParams


def test_hold_position_pulls_back_to_the_anchor():
    ctrl = hold_position([1.0, 2.0], output_indices=[0, 2], gain=0.5)
    np.testing.assert_array_equal(ctrl(np.array([0.0, 9.0, 4.0])), [0.5, -1.0])


def test_attitude_loop_hovers_at_rest():
    p = QuadcopterParams()
    u = QuadAttitudeLoop(p).thrust_at(np.zeros(12), np.zeros(3))
    np.testing.assert_allclose(u, np.full(4, p.hover_thrust_n))


@pytest.mark.parametrize("axis, rotors", [(0, (2, 0)), (1, (3, 1))])
def test_attitude_loop_tilts_towards_the_command(axis, rotors):
    # +x: pitch up (rotor 3 above rotor 1); +y: negative roll (rotor 4 above rotor 2)
    v = np.zeros(3)
    v[axis] = 1.0
    u = QuadAttitudeLoop(QuadcopterParams()).thrust_at(np.zeros(12), v)
    assert u[rotors[0]] > u[rotors[1]]
