"""IRIS shape: regions keep d_min and the plan verifies."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, plan_safe_sets
from safe_deepc_gym.planning.shapes import IrisBuilder
from safe_deepc_gym.scenes import get_scene, random_scene


@pytest.mark.parametrize("scene", ["six_obstacles", "rot3d"])
def test_iris_plan_verifies(scene: str) -> None:
    sc = random_scene(4, dim=3, rotated=True) if scene == "rot3d" else scene
    rep = plan_safe_sets(sc, set_shape="iris").verify()
    assert rep.ok, rep.failures


def test_iris_region_keeps_d_min() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    y = np.array([1.2, 0.3])
    S, alpha = IrisBuilder(g)(y)
    P = S.polytope()
    assert np.isnan(alpha) and P.contains(y)
    assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min - 1e-9
    with pytest.raises(PlanningError, match="iterations"):
        IrisBuilder(g, iterations=0)(y)


@pytest.mark.parametrize("n", [2, 3])
def test_small_cholesky_helpers_match_numpy(n: int) -> None:
    """The explicit Cholesky, solve and triangular inverse of the IRIS Newton steps."""
    from safe_deepc_gym.planning.shapes.iris import _chol_small, _chol_solve, _tri_inv_upper

    rng = np.random.default_rng(n)
    M = rng.standard_normal((n, n))
    H = M @ M.T + n * np.eye(n)
    g = rng.standard_normal(n)
    L = _chol_small(H)
    np.testing.assert_allclose(L, np.linalg.cholesky(H), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(_chol_solve(L, g), np.linalg.solve(H, g), rtol=1e-10)
    R = L.T
    Ri = _tri_inv_upper(R)
    np.testing.assert_allclose(Ri @ Ri.T, np.linalg.inv(H), rtol=1e-10, atol=1e-12)
    with pytest.raises(PlanningError, match="positive definite"):
        _chol_small(-H)
