"""The shared path utilities: line-of-sight distillation and resampling."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry
from safe_deepc_gym.planning.samplers import distill, resample
from safe_deepc_gym.scenes import get_scene


def test_resample_keeps_waypoints_and_spacing() -> None:
    wp = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.35]])
    pts = resample(wp, 0.3)
    assert np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 0.3 + 1e-12)
    assert all(np.any(np.all(np.isclose(pts, w), axis=1)) for w in wp)
    with pytest.raises(PlanningError, match="spacing"):
        resample(wp, 0.0)


def test_distill_prunes_a_free_straight_line() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    s = np.asarray(g.scene.start, dtype=float)
    raw = s + np.linspace(0.0, 0.1, 6)[:, None] * np.array([0.0, 1.0])
    out = distill(g, raw, margin=0.0, start_margin=0.0)
    np.testing.assert_array_equal(out, raw[[0, -1]])
