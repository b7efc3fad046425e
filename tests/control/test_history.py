"""The (u_ini, y_ini) window."""

import numpy as np
import pytest

from safe_deepc_gym.control.history import IOHistory


def test_init_push_and_theta():
    h = IOHistory(2, 1, 2, record=True)
    assert not h.started
    with pytest.raises(ValueError, match="history is empty"):
        h.theta()
    h.measure(np.array([1.0, 2.0]), np.array([0.5]))
    np.testing.assert_array_equal(h.u, [[0.5], [0.5]])
    np.testing.assert_array_equal(h.y, [[1, 2]] * 3)
    h.pending = np.array([0.1])
    h.measure(np.array([3.0, 4.0]), np.array([0.5]))
    np.testing.assert_array_equal(h.u, [[0.5], [0.1]])
    np.testing.assert_array_equal(h.y[-1], [3, 4])
    np.testing.assert_array_equal(h.theta(), [0.5, 0.1, 1, 2, 3, 4])
    h0 = IOHistory(2, 1, 2, output_shift=0)
    h0.set(h.u, h.y)
    np.testing.assert_array_equal(h0.theta(), [0.5, 0.1, 1, 2, 1, 2])
    assert len(h.online_u) == 1 and len(h.online_y) == 2


def test_observe_replaces_the_pending_input_and_set_resets_it():
    h = IOHistory(2, 1, 1)
    h.observe(np.array([9.0]), np.array([1.0]), np.array([0.0]))  # first: rest at y
    assert h.fresh and h.pending is None
    np.testing.assert_array_equal(h.u.ravel(), [0, 0])
    h.pending = np.array([5.0])
    h.observe(np.array([0.3]), np.array([2.0]), np.array([0.0]))
    assert h.pending is None
    h.measure(np.array([2.5]), np.array([0.0]))  # replaces the current output
    np.testing.assert_array_equal(h.u.ravel(), [0, 0.3])
    np.testing.assert_array_equal(h.y.ravel(), [1, 1, 2.5])
    assert h.online_experiment(1) is None  # not recording


def test_online_experiment():
    h = IOHistory(1, 1, 1, record=True)
    h.measure(np.array([0.0]), np.array([0.0]))
    for k in range(4):
        h.pending = np.array([float(k)])
        h.measure(np.array([k + 1.0]), np.array([0.0]))
    assert h.online_experiment(5) is None
    u, y = h.online_experiment(4)
    np.testing.assert_array_equal(u.ravel(), [0, 1, 2, 3])
    np.testing.assert_array_equal(y.ravel(), [0, 1, 2, 3])


@pytest.mark.parametrize("shift", [1, 0])
def test_theta_is_the_window_joined_after_every_kind_of_update(shift):
    rng = np.random.default_rng(shift)
    h = IOHistory(3, 2, 2, output_shift=shift)
    assert h.u is None and h.y is None
    h.measure(rng.normal(size=2), np.zeros(2))
    for k in range(12):
        if k % 4 == 3:
            h.set(rng.normal(size=(3, 2)), rng.normal(size=(4, 2)))
        elif k % 4 == 2:
            h.observe(rng.normal(size=2), rng.normal(size=2), np.zeros(2))
        else:
            h.pending = rng.normal(size=2) if k % 4 == 0 else None
            h.measure(rng.normal(size=2), np.zeros(2))
        yi = h.y[1:] if shift == 1 else h.y[:-1]
        assert h.y.shape == (4, 2) and h.u.shape == (3, 2)
        np.testing.assert_array_equal(h.theta(), np.concatenate([h.u.ravel(), yi.ravel()]))
    theta = h.theta()
    h.pending = rng.normal(size=2)
    h.measure(rng.normal(size=2), np.zeros(2))
    assert not np.array_equal(theta, h.theta())  # a copy: the window moved on, theta did not
