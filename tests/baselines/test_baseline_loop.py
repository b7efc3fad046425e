"""Tests of the closed loop shared by the baselines (safe_deepc_gym.baselines.loop)."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.baselines import timed_reference
from safe_deepc_gym.baselines.loop import BaselineLoop, reference_window


def test_timed_reference_spacing() -> None:
    r = timed_reference([[0.0, 0.0], [1.0, 0.0], [1.0, 0.55]], 0.1)
    steps = np.abs(np.diff(r, axis=0)).sum(axis=1)
    assert np.all(steps <= 0.1 + 1e-12)
    np.testing.assert_allclose(r[-1], [1.0, 0.55])
    assert r.shape[0] == 17


def test_timed_reference_errors_and_single_point() -> None:
    np.testing.assert_array_equal(timed_reference([[0.3, 0.2]], 0.1), [[0.3, 0.2]])
    with pytest.raises(ValueError, match="step"):
        timed_reference([[0.0, 0.0], [1.0, 0.0]], 0.0)
    with pytest.raises(ValueError, match="shape"):
        timed_reference([0.0, 1.0], 0.1)


def test_reference_window_holds_the_last_point() -> None:
    r = np.arange(10.0).reshape(5, 2)
    np.testing.assert_array_equal(reference_window(r, 0, 2), r[1:3])
    np.testing.assert_array_equal(reference_window(r, 3, 3), r[[4, 4, 4]])


def test_loop_history_and_validation() -> None:
    loop = BaselineLoop(n_u=2, n_y=2, depth=3)
    loop.reset([1.0, 2.0])
    np.testing.assert_array_equal(loop.y_hist, np.tile([1.0, 2.0], (3, 1)))
    loop.observe([0.5, -0.5])
    assert loop.t == 1
    np.testing.assert_array_equal(loop.u_hist[-1], [0.5, -0.5])
    with pytest.raises(ValueError, match="y0 must have 2"):
        loop.reset([1.0])
    with pytest.raises(ValueError, match="u must have 2"):
        loop.observe([1.0, 2.0, 3.0])
