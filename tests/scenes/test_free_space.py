import numpy as np

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, get_scene, roomiest_point
from safe_deepc_gym.scenes.free_space import connected, free_grid


def _wall(gap: bool) -> Scene:
    top = 1.2 if gap else 2.0
    return Scene(
        workspace=Polytope.from_bounds([0, 0], [2, 2]),
        obstacles=(Polytope.from_bounds([0.9, 0.0], [1.1, top]),),
        start=np.array([0.2, 0.2]),
        target=Polytope.from_center_size([1.8, 0.2], 0.02),
        d_min=0.05,
    )


def test_free_grid_marks_obstacle_cells():
    free, lo, step = free_grid(_wall(gap=True), 0.1)
    assert free.shape == (20, 20)
    np.testing.assert_allclose(lo, 0.0)
    np.testing.assert_allclose(step, 0.1)
    assert not free[10, 5] and free[2, 2]


def test_connected_needs_a_gap():
    assert connected(_wall(gap=True), 0.05)
    assert not connected(_wall(gap=False), 0.05)


def test_roomiest_point_is_safe():
    for name in ("six_obstacles", "quadcopter_walls"):
        s = get_scene(name)
        p = roomiest_point(s, n_grid=30)
        assert s.is_safe(p)
