import numpy as np
import pytest

from safe_deepc_gym.scenes import random_scene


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


def test_a_pickled_rotated_scene_plans_the_same_bits():
    # a scene sent to a worker (pickle: to_dict / from_dict) is the same scene bit for bit
    import pickle

    from safe_deepc_gym.planning import plan_safe_sets

    sc = random_scene(7, dim=2, rotated=True)
    back = pickle.loads(pickle.dumps(sc))
    for o, p in zip(sc.obstacles, back.obstacles, strict=True):
        assert o.A.tobytes() == p.A.tobytes() and o.b.tobytes() == p.b.tobytes()
    a, b = plan_safe_sets(sc), plan_safe_sets(back)
    assert all(np.array_equal(s.A, t.A) and np.array_equal(s.b, t.b)
               for s, t in zip(a.sets, b.sets, strict=True))
    assert np.array_equal(a.references, b.references)
