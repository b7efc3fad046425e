"""SceneGeometry: exact clearances of points and segments, homothety distances."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import SceneGeometry
from safe_deepc_gym.scenes import get_scene, random_scene

SCENES = [get_scene("six_obstacles"), random_scene(5, dim=3, rotated=True)]


@pytest.mark.parametrize("scene", SCENES, ids=["boxes", "rot3d"])
def test_clearance_matches_scene(scene) -> None:
    g = SceneGeometry(scene)
    rng = np.random.default_rng(0)
    Y = g.ws_lo + rng.random((200, g.dim)) * (g.ws_hi - g.ws_lo)
    c = g.clearance(Y)
    ref = np.array([scene.clearance(y) for y in Y])
    np.testing.assert_allclose(c, ref, atol=1e-9)
    assert np.all(g.clearance_lower_bound(Y) <= c + 1e-12)


@pytest.mark.parametrize("scene", SCENES, ids=["boxes", "rot3d"])
def test_segment_clearance_is_min_along_segment(scene) -> None:
    g = SceneGeometry(scene)
    rng = np.random.default_rng(1)
    P0 = g.ws_lo + rng.random((30, g.dim)) * (g.ws_hi - g.ws_lo)
    P1 = g.ws_lo + rng.random((30, g.dim)) * (g.ws_hi - g.ws_lo)
    seg = g.segment_clearance(P0, P1)
    t = np.linspace(0.0, 1.0, 401)
    for k in range(P0.shape[0]):
        dense = g.clearance(P0[k] + t[:, None] * (P1[k] - P0[k])).min()
        assert seg[k] <= dense + 1e-12
        assert seg[k] >= dense - np.linalg.norm(P1[k] - P0[k]) / 400  # 1-Lipschitz


def test_set_distances_box_formula_matches_qp() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    y = np.array([0.4, 0.5])
    d = g.set_distances(y, 0.3)
    H = sc.workspace.homothety(y, 0.3)
    np.testing.assert_allclose(d, [H.distance_to(o) for o in sc.obstacles], atol=1e-7)
    lo, hi = g.homothety_box(y, 0.3)
    np.testing.assert_allclose(np.c_[lo, hi], np.c_[H.bounds[0], H.bounds[1]], atol=1e-12)
