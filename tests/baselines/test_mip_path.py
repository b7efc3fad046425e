"""Tests of the MILP waypoint path of the MIP-based DeePC (safe_deepc_gym.baselines.mip_path)."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.baselines import MIPPathError, plan_mip_path
from safe_deepc_gym.scenes import get_scene


def test_mip_path_waypoints_avoid_inflated_obstacles() -> None:
    sc = get_scene("two_obstacles")
    path = plan_mip_path(sc, K=34)
    P = path.points
    np.testing.assert_allclose(P[0], sc.start)
    assert sc.target.contains(P[-1], tol=1e-7)
    assert np.all(np.abs(np.diff(P, axis=0)).sum(axis=1) <= 0.1 + 1e-7)
    assert np.all(sc.workspace.contains(P, tol=1e-7))
    assert path.waypoint_clearance(sc).min() >= sc.d_min - 1e-7
    assert path.n_binaries == 34 * 8


def test_mip_path_infeasible_raises() -> None:
    with pytest.raises(MIPPathError, match="raise K"):
        plan_mip_path("two_obstacles", K=5)
    with pytest.raises(MIPPathError, match="objective"):
        plan_mip_path("two_obstacles", objective="fast")  # type: ignore[arg-type]
