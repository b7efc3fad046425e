"""Tests of the subspace identification DeePC (safe_deepc_gym.baselines.subspace).

Also the contraction QP of problem (11) it solves (control.contraction).
"""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from safe_deepc_gym.baselines import (
    ContractionQP,
    SubspaceSafeSetController,
    n4sid,
    predictor_from_state_space,
)
from safe_deepc_gym.data import IOData
from safe_deepc_gym.geometry import Polytope

Loop = Callable[[Any, Any, int], np.ndarray]
# two overlapping boxes, the second the target; the reference point lies in their overlap
PLAN = SimpleNamespace(
    sets=[Polytope.from_bounds([0.0, 0.0], [0.6, 0.3]), Polytope.from_bounds([0.5, 0.0],
                                                                            [1.0, 0.3])],
    references=[[0.55, 0.15]],
)


def test_contraction_qp_keeps_predictions_in_set(diamond: Polytope) -> None:
    pred = predictor_from_state_space(np.eye(2), 0.1 * np.eye(2), np.eye(2), 8)
    box = Polytope.from_bounds([0.0, 0.0], [1.0, 0.5])
    qp = ContractionQP(pred, diamond, n_faces=4, Q=np.eye(2), R=0.01 * np.eye(2))
    y_r = np.array([0.9, 0.4])
    qp.set_active(box, y_r)
    y = np.array([0.1, 0.1])
    for _ in range(60):
        uf, sol = qp.solve(y, y)
        assert uf is not None and sol.found
        assert -1e-7 <= sol.extras["beta_N"] <= 1 + 1e-7
        traj = y + 0.1 * np.cumsum(uf, axis=0)
        assert np.all(box.contains(traj, tol=1e-6))
        y = y + 0.1 * uf[0]
    assert np.linalg.norm(y - y_r) < 1e-2


def test_subspace_controller_switches_once_and_reaches_the_target(
    point_robot_data: IOData, diamond: Polytope, close_loop: Loop
) -> None:
    ctrl = SubspaceSafeSetController(point_robot_data, PLAN, N=8, input_set=diamond, window=3,
                                     Q=np.eye(2), R=0.01 * np.eye(2))
    assert ctrl.model.n_x == 2
    ys = close_loop(ctrl, [0.1, 0.15], 60)
    union = PLAN.sets[0].contains(ys, tol=1e-6) | PLAN.sets[1].contains(ys, tol=1e-6)
    assert np.all(union)
    assert ctrl.active == 1 and len(ctrl.switch_steps) == 1
    np.testing.assert_allclose(ys[-1], PLAN.sets[1].center, atol=1e-2)
    assert ctrl.n_fallbacks == 0
    assert set(ctrl.timings) == {"n4sid", "qp_build"}


def test_subspace_controller_starts_in_the_highest_set_and_takes_a_model(
    point_robot_data: IOData, diamond: Polytope
) -> None:
    model = n4sid(point_robot_data, feedthrough=False)
    ctrl = SubspaceSafeSetController(point_robot_data, PLAN, N=5, input_set=diamond, model=model)
    assert ctrl.model is model
    ctrl.reset([0.55, 0.15])
    ctrl.control([0.55, 0.15])  # in both sets: the target is active from the start
    assert ctrl.active == 1 and ctrl.switch_steps == []


def test_subspace_controller_checks_the_plan(point_robot_data: IOData, diamond: Polytope) -> None:
    bad = SimpleNamespace(sets=PLAN.sets, references=[[0.55, 0.15], [0.7, 0.1]])
    with pytest.raises(ValueError, match="expected n_sets - 1 = 1"):
        SubspaceSafeSetController(point_robot_data, bad, N=5, input_set=diamond)
    not_sets = SimpleNamespace(sets=[PLAN.sets[0], "target"], references=[[0.55, 0.15]])
    with pytest.raises(ValueError, match=r"plan.sets\[1\] must be a polytope"):
        SubspaceSafeSetController(point_robot_data, not_sets, N=5, input_set=diamond)
