import json
import pickle

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import SCENE_NAMES, Scene, get_scene, random_scene, resolve_scene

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


def _base():
    return dict(
        workspace=Polytope.from_bounds([0, 0], [2, 2]),
        obstacles=(Polytope.from_bounds([0.8, 0.8], [1.2, 1.2]),),
        start=np.array([0.1, 0.1]),
        target=Polytope.from_center_size([1.8, 1.8], 0.02),
        d_min=0.1,
    )


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (dict(start=np.array([3.0, 0.1])), "outside the workspace"),
        (dict(start=np.array([0.75, 0.75])), "below d_min"),
        (dict(target=Polytope.from_center_size([1.0, 1.0], 0.1)), "intersects obstacle"),
        (dict(target=Polytope.from_center_size([2.0, 2.0], 0.2)), "not inside the workspace"),
        (dict(d_min=0.0), "d_min must be"),
        (dict(d_min=float("nan")), "d_min must be"),
        (dict(start=np.array([0.1, 0.1, 0.1])), "dimension 2"),
        (dict(obstacles=(Polytope.from_bounds([0, 0, 0], [1, 1, 1]),)), "3-D"),
        (dict(obstacles=("box",)), "not a Polytope"),
    ],
)
def test_invalid_scenes_raise(change, match):
    kw = _base() | change
    with pytest.raises(ValueError, match=match):
        Scene(**kw)


def test_unknown_scene_name_lists_known_ones():
    with pytest.raises(ValueError, match="six_obstacles"):
        get_scene("seven_obstacles")
    with pytest.raises(ValueError, match="name or a Scene"):
        resolve_scene(3)


def test_clearance_exact_and_vectorised():
    s = Scene(**_base())
    assert s.clearance([0.5, 1.0]) == pytest.approx(0.3)
    assert s.clearance([0.5, 0.5]) == pytest.approx(np.hypot(0.3, 0.3))
    np.testing.assert_allclose(s.clearance(np.array([[0.5, 1.0], [1.0, 1.0]])), [0.3, 0.0])
    assert s.is_safe([0.5, 1.0]) and not s.is_safe([0.75, 1.0])


def test_roundtrip_json_and_pickle():
    s = get_scene("quadcopter_walls")
    t = Scene.from_dict(json.loads(json.dumps(s.to_dict())))
    assert t.name == s.name and len(t.obstacles) == 5
    np.testing.assert_allclose(t.clearance(t.start), s.clearance(s.start))
    u = pickle.loads(pickle.dumps(s))
    np.testing.assert_allclose(u.start, s.start)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("rotated", [False, True])
def test_random_scenes_valid_and_reproducible(dim, rotated):
    for seed in range(5):
        a = random_scene(seed, dim=dim, rotated=rotated)
        b = random_scene(seed, dim=dim, rotated=rotated)
        assert a.dim == dim and len(a.obstacles) == 6
        np.testing.assert_array_equal(a.start, b.start)
        assert all(np.array_equal(o.A, p.A) for o, p in zip(a.obstacles, b.obstacles, strict=True))
        assert a.clearance(a.start) >= a.d_min
        assert all(o.is_box != rotated for o in a.obstacles)


def test_random_scene_bad_arguments():
    with pytest.raises(ValueError, match="dim"):
        random_scene(0, dim=4)
    with pytest.raises(ValueError, match="n_obstacles"):
        random_scene(0, n_obstacles=-1)
