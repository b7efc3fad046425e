import json
import pickle

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, get_scene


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
