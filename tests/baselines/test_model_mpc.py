"""Tests of the model-based MPC baseline (safe_deepc_gym.baselines.mpc)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from safe_deepc_gym.baselines import ModelMPC, timed_reference
from safe_deepc_gym.geometry import Polytope

DT = 0.1
Loop = Callable[[Any, Any, int], np.ndarray]


def test_model_mpc_point_robot_reaches_reference(diamond: Polytope, close_loop: Loop) -> None:
    goal = np.array([0.8, 0.3])
    ref = timed_reference([[0.0, 0.0], goal], DT)
    mpc = ModelMPC(np.eye(2), DT * np.eye(2), np.eye(2), ref, N=10, Q=np.diag([30.0, 30.0]),
                   R=np.diag([0.5, 0.5]), input_set=diamond)
    ys = close_loop(mpc, np.zeros(2), 40)
    assert np.all(np.abs(np.diff(ys, axis=0)).sum(axis=1) <= DT * (1.0 + 1e-6))
    np.testing.assert_allclose(ys[-1], goal, atol=1e-3)
    assert mpc.n_fallbacks == 0
    assert len(mpc.solve_times) == 40


def test_model_mpc_infeasible_qp_stops_the_robot(diamond: Polytope, close_loop: Loop) -> None:
    far = Polytope.from_bounds([5.0, 5.0], [6.0, 6.0])  # no prediction can reach it
    mpc = ModelMPC(np.eye(2), DT * np.eye(2), np.eye(2), [[5.5, 5.5]], N=5, Q=np.eye(2),
                   R=np.eye(2), input_set=diamond, output_set=far)
    ys = close_loop(mpc, np.zeros(2), 3)
    np.testing.assert_array_equal(ys, np.zeros((4, 2)))
    assert mpc.n_fallbacks == 3
