"""Per-scene caches: the SceneGeometry and the A* grid are built once and change no plan."""

import pickle

import numpy as np

from safe_deepc_gym.planning import plan_safe_sets
from safe_deepc_gym.planning.scene_geometry import scene_geometry
from safe_deepc_gym.scenes import get_scene


def _same(p, q) -> None:
    assert len(p.sets) == len(q.sets)
    for S, T in zip(p.sets, q.sets, strict=True):
        assert np.array_equal(S.A, T.A) and np.array_equal(S.b, T.b)
    for a, b in ((p.references, q.references), (p.alphas, q.alphas), (p.samples, q.samples)):
        assert np.array_equal(a, b, equal_nan=True)


def test_repeated_plans_of_one_scene_are_the_plans_of_fresh_scenes() -> None:
    sc = get_scene("six_obstacles")
    first = plan_safe_sets(sc)
    g = scene_geometry(sc)
    assert scene_geometry(sc) is g and g.grids and "planning.checked" in sc._derived
    for _ in range(2):
        _same(plan_safe_sets(sc), first)
    _same(plan_safe_sets(get_scene("six_obstacles")), first)
    _same(plan_safe_sets(sc, set_shape="box"), plan_safe_sets(get_scene("six_obstacles"),
                                                               set_shape="box"))
    # another resolution gets its own grid
    _same(plan_safe_sets(sc, resolution=0.05), plan_safe_sets(get_scene("six_obstacles"),
                                                              resolution=0.05))


def test_the_cache_is_not_pickled() -> None:
    sc = get_scene("two_obstacles")
    plan_safe_sets(sc)
    other = pickle.loads(pickle.dumps(sc))
    assert scene_geometry(other) is not scene_geometry(sc)
    _same(plan_safe_sets(other), plan_safe_sets(sc))
