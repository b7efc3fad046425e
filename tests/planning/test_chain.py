"""Algorithms 2 and 3 on the sets of real plans, and their input errors."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry.sets import BoxSet, HSet, as_polytope
from safe_deepc_gym.planning import PlanningError, SceneGeometry, algorithm2, algorithm3
from safe_deepc_gym.planning.chain import _enter_t
from safe_deepc_gym.planning.shapes import make_builder
from safe_deepc_gym.scenes import get_scene


@pytest.mark.parametrize("shape", ["homothety", "iris"])
def test_algorithm2_neighbours_hold_the_next_center(named_plans, shape: str) -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    S = named_plans["six_obstacles"].samples
    build = make_builder(g, shape, "exact", 1e-3)
    build.prepare(S[:-1])
    sets, centers, alphas, _ = algorithm2(S, sc.target, build, g.clearance, g.d_safe)
    assert len(sets) == centers.shape[0] + 1 and sets[-1] is sc.target
    assert as_polytope(sets[0]).contains(sc.start)
    for i, c in enumerate(centers):
        assert as_polytope(sets[i]).contains(c) and as_polytope(sets[i + 1]).contains(c)
    assert np.all(np.isfinite(alphas)) == (shape == "homothety")


def test_algorithm3_keeps_ends_and_references_in_both_sets(named_plans) -> None:
    plan = named_plans["two_obstacles"]
    sets = list(plan.sets_before)
    kept, refs = algorithm3(sets)
    assert kept[0] == 0 and kept[-1] == len(sets) - 1 and kept == sorted(set(kept))
    for i, y in enumerate(refs):
        assert sets[kept[i]].contains(y) and sets[kept[i + 1]].contains(y)


def test_algorithm2_input_errors() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    build = make_builder(g, "homothety", "exact", 1e-3)
    with pytest.raises(PlanningError, match="two samples"):
        algorithm2(sc.start[None], sc.target, build, g.clearance, g.d_safe)
    with pytest.raises(PlanningError, match="not in the target"):
        algorithm2(np.stack([sc.start, sc.start]), sc.target, build, g.clearance, g.d_safe)


def test_enter_t_of_a_box_in_floats_is_the_array_one() -> None:
    """The float entry point into a BoxSet has the bits of the same formula on its H-form."""
    rng = np.random.default_rng(7)
    for it in range(3000):
        n = 2 + it % 2
        lo = rng.normal(size=n) * rng.choice([1e-3, 1.0, 100.0])
        hi = lo + rng.random(n) * rng.choice([1e-3, 1.0, 100.0])
        S = BoxSet(lo, hi)
        q = lo + rng.random(n) * (hi - lo)
        p = rng.normal(size=n) * 10
        if it % 5 == 0:
            p[1] = q[1]  # parallel to a pair of facets
        if it % 7 == 0:
            p[0] = hi[0]  # on a facet
        t = _enter_t(S, p, q)
        assert 0.0 <= t <= 1.0
        assert t == _enter_t(HSet(S.A, S.b), p, q)
