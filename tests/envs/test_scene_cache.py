from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.envs import Workspace2DEnv
from safe_deepc_gym.envs.scene_cache import SceneCache
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, get_scene, random_scene


@pytest.mark.parametrize("name", ["six_obstacles", "quadcopter_walls"])
def test_box_scene_queries_match_the_scene(name):
    scene = get_scene(name)
    cache = SceneCache(scene)
    pts = np.random.default_rng(1).uniform(*scene.workspace.bounds, (200, scene.dim))
    for p in pts:
        q = p.tolist()
        assert cache.clearance(q) == pytest.approx(scene.clearance(p), abs=1e-12)
        assert cache.in_target(q) == scene.in_target(p)
        assert cache.dist_to_target(q) == pytest.approx(np.linalg.norm(p - scene.target.center))


def test_starts():
    scene = get_scene("two_obstacles")
    cache = SceneCache(scene)
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = cache.random_start(rng)
        assert scene.is_safe(s) and not scene.in_target(s)
    np.testing.assert_array_equal(cache.check_start([0.1, 0.1]), [0.1, 0.1])
    with pytest.raises(ValueError, match="outside the workspace"):
        cache.check_start([5.0, 0.1])
    with pytest.raises(ValueError, match="dimension 2"):
        cache.check_start([0.1, 0.1, 0.1])


def test_general_polytope_and_many_box_scenes_use_exact_clearance():
    rotated = random_scene(0, dim=2, n_obstacles=4, rotated=True)
    boxes = tuple(
        Polytope.from_center_size([0.2 + 0.1 * i, 1.5], 0.04) for i in range(20)
    )  # > 16 boxes: vectorized path
    many = Scene(
        workspace=Polytope.from_bounds([0, 0], [3, 2]),
        obstacles=boxes,
        start=np.array([0.2, 0.2]),
        target=Polytope.from_center_size([2.8, 0.2], 0.02),
        d_min=0.02,
    )
    for scene in (rotated, many):
        cache = SceneCache(scene)
        pts = np.random.default_rng(0).uniform(*scene.workspace.bounds, (50, 2))
        for p in pts:
            assert cache.clearance(p.tolist()) == pytest.approx(scene.clearance(p), abs=1e-9)
            assert cache.in_workspace(p.tolist()) == scene.in_workspace(p)
        env = Workspace2DEnv(scene=scene)
        free = [p for p in pts if scene.in_workspace(p) and scene.clearance(p) > 0.0]
        for seed in range(3):
            _, info = env.reset(seed=seed, options={"start": free[seed]})
            assert info["clearance"] == pytest.approx(scene.clearance(free[seed]), abs=1e-9)
        inside = [p for p in pts if scene.clearance(p) <= 0.0]
        for p in inside[:2]:  # a start in an obstacle is refused (rotated boxes included)
            with pytest.raises(ValueError, match=r"inside obstacle \d+"):
                env.reset(seed=0, options={"start": p})
