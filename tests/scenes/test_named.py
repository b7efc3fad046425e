import numpy as np
import pytest

from safe_deepc_gym.scenes import SCENE_NAMES, get_scene, resolve_scene

PAPER = {
    "six_obstacles": dict(n=6, start=[0.25, 0.25], target=[2.5, 2.0], d_min=0.02, dim=2),
    "two_obstacles": dict(n=2, start=[0.05, 0.15], target=[1.4, 0.8], d_min=0.1, dim=2),
    "quadcopter_walls": dict(n=5, start=[1, 0.5, 0.5], target=[9, 1.5, 1.5], d_min=0.02, dim=3),
    "mecanum_lab": dict(n=5, start=[0.1, 0.1], target=[3.3, 1.2], d_min=0.25, dim=2),
}


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_named_scenes_match_the_paper(name):
    s = get_scene(name)
    p = PAPER[name]
    assert s.name == name
    assert s.dim == p["dim"]
    assert len(s.obstacles) == p["n"]
    np.testing.assert_allclose(s.start, p["start"])
    np.testing.assert_allclose(s.target.center, p["target"])
    assert s.d_min == p["d_min"]
    assert s.clearance(s.start) >= s.d_min
    assert all(o.distance_to(s.target) > 0 for o in s.obstacles)


def test_scene_sizes_from_the_paper():
    lo, hi = get_scene("quadcopter_walls").workspace.bounds
    np.testing.assert_allclose(hi - lo, [10, 3, 3])
    lo, hi = get_scene("mecanum_lab").workspace.bounds
    np.testing.assert_allclose(hi - lo, [3.6, 1.5])
    for o in get_scene("mecanum_lab").obstacles:
        olo, ohi = o.bounds
        side = np.sort(np.round(ohi - olo, 9))
        assert side[0] == pytest.approx(0.3) and side[1] in (pytest.approx(0.3), pytest.approx(0.6))
    t_lo, t_hi = get_scene("mecanum_lab").target.bounds
    np.testing.assert_allclose(t_hi - t_lo, [0.036, 0.015])


def test_unknown_scene_name_lists_known_ones():
    with pytest.raises(ValueError, match="six_obstacles"):
        get_scene("seven_obstacles")
    with pytest.raises(ValueError, match="name or a Scene"):
        resolve_scene(3)
