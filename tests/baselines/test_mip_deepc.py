"""Tests of the standard DeePC and the MIP-based DeePC (safe_deepc_gym.baselines.mip_deepc)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from safe_deepc_gym.baselines import MIPDeePC, ReferenceTrackingDeePC, timed_reference
from safe_deepc_gym.data import IOData
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import get_scene

Loop = Callable[[Any, Any, int], np.ndarray]
WEIGHTS = {"Q": np.diag([30.0, 30.0]), "R": np.diag([0.5, 0.5])}


def test_reference_tracking_deepc_follows_a_timed_reference(
    point_robot_data: IOData, diamond: Polytope, close_loop: Loop
) -> None:
    goal = np.array([0.7, 0.4])
    ref = timed_reference([[0.1, 0.1], goal], 0.1)
    workspace = Polytope.from_bounds([0.0, 0.0], [1.0, 0.5])
    ctrl = ReferenceTrackingDeePC(point_robot_data, ref, T_ini=2, N=10, input_set=diamond,
                                  output_set=workspace, **WEIGHTS)
    ys = close_loop(ctrl, [0.1, 0.1], 30)
    assert np.all(np.abs(np.diff(ys, axis=0)).sum(axis=1) <= 0.1 * (1.0 + 1e-6))
    np.testing.assert_allclose(ys[-1], goal, atol=1e-3)
    assert ctrl.n_fallbacks == 0


def test_mip_deepc_tracks_its_mip_path(point_robot_data: IOData, diamond: Polytope,
                                       close_loop: Loop) -> None:
    scene = get_scene("two_obstacles")
    ctrl = MIPDeePC(scene, point_robot_data, T_ini=2, N=10, input_set=diamond,
                    mip_options={"K": 34}, **WEIGHTS)
    assert ctrl.tracker is ctrl
    np.testing.assert_array_equal(ctrl.reference, ctrl.path.points)
    assert set(ctrl.timings) == {"mip", "deepc_build"}
    ys = close_loop(ctrl, scene.start, 5)
    assert np.all(scene.workspace.contains(ys, tol=1e-6))
    assert ctrl.n_fallbacks == 0


def test_mip_deepc_owns_its_reference_and_output_set(
    point_robot_data: IOData, diamond: Polytope
) -> None:
    with pytest.raises(ValueError, match=r"drop \['output_set'\]"):
        MIPDeePC(get_scene("two_obstacles"), point_robot_data, T_ini=2, N=10,
                 input_set=diamond, output_set=diamond, **WEIGHTS)
