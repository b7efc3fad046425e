"""Tests of the filter's safe sets: first set, band start, grown sets, switches."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.control.filter_qp import slack_bound
from safe_deepc_gym.scenes import get_scene
from safe_deepc_gym.wrappers.filter_sets import FilterSets

STATS = {"set_switches": 0, "band_start_sets": 0}


def test_first_set_grown_sets_and_switches() -> None:
    scene = get_scene("mecanum_lab")
    sets = FilterSets(scene, "auto", 0.01, dict(STATS))
    assert sets.is_box and sets.polytope is None and sets.set_id == -1
    p, u = np.array([0.3, 0.3]), np.array([0.1, 0.0])
    sets.start(p, u, soft=True)
    assert sets.h is not None and sets.set_id == 0 and sets.stats["set_switches"] == 1
    assert not sets.h.flags.writeable
    poly = sets.polytope
    assert poly is not None and poly.contains(p)
    assert sets.slack_max(sets.h) is None  # a full-margin set: the QP's own bound
    assert sets.grow(p, u) is None  # the same set again
    h = sets.grow(np.array([[0.3, 0.95], [0.8, 0.95]]), u)  # towards the gap right of p
    assert h is not None and sets.h is not None and not np.allclose(h, sets.h)
    sets.switch(h)
    assert sets.set_id == 1 and sets.stats["set_switches"] == 2
    sets.reset()
    assert sets.h is None and sets.set_id == -1


def test_band_start_has_a_smaller_margin_and_slack() -> None:
    scene = get_scene("mecanum_lab")  # obstacle 0: x in [0.6, 0.9], y in [0, 0.6]
    margin = 0.05
    sets = FilterSets(scene, "auto", margin, dict(STATS))
    p = np.array([0.6 - 0.26, 0.3])  # 1 cm outside d_min = 0.25
    assert sets.grower.grow(p, None) is None  # no set with the full margin holds p
    sets.start(p, np.zeros(2), soft=True)
    assert sets.h is not None and sets.stats["band_start_sets"] == 1
    room = float(scene.clearance(p)) - scene.d_min
    assert sets.slack_max(sets.h) == pytest.approx(slack_bound(0.5 * room, 2))
    hard = FilterSets(scene, "auto", margin, dict(STATS))
    hard.start(p, np.zeros(2), soft=False)
    assert hard.h is not None and hard.slack_max(hard.h) == 0.0
    inside = FilterSets(scene, "auto", margin, dict(STATS))
    inside.start(np.array([0.6 - 0.2, 0.3]), np.zeros(2), soft=True)  # closer than d_min
    assert inside.h is None and inside.stats["band_start_sets"] == 0


def test_set_scene_changes_the_grower_only_for_a_new_scene() -> None:
    scene = get_scene("mecanum_lab")
    sets = FilterSets(scene, "auto", 0.01, dict(STATS))
    grower = sets.grower
    sets.set_scene(scene)
    assert sets.grower is grower
    other = get_scene("six_obstacles")
    sets.set_scene(other)
    assert sets.scene is other and sets.grower is not grower


def test_a_robot_that_has_not_moved_gets_the_last_grown_set_without_regrowth() -> None:
    scene = get_scene("mecanum_lab")
    sets = FilterSets(scene, "auto", 0.01, dict(STATS))
    p, u = np.array([0.3, 0.3]), np.array([0.1, 0.0])
    sets.start(p, u, soft=True)
    calls = []
    grow = sets.grower.grow  # the box grower's growth as FilterSets.grow calls it

    def counting(points, direction=None):
        calls.append(1)
        return grow(points, direction)

    sets.grower.grow = counting  # type: ignore[method-assign]
    pts = np.array([[0.3, 0.95], [0.8, 0.95]])
    h1 = sets.grow(pts, u)
    h2 = sets.grow(pts.copy(), u.copy())  # the same points and proposal: no new growth
    assert len(calls) == 1 and h1 is not None and h2 is not None and h2 is not h1
    np.testing.assert_array_equal(h1, h2)
    h3 = sets.grow(pts + 1e-3, u)  # moved: grown again
    assert len(calls) == 2 and h3 is not None
    sets.grow(pts + 1e-3, -u)  # another proposal: grown again
    assert len(calls) == 3
    sets.reset()
    sets.grow(pts + 1e-3, -u)  # a new episode forgets it
    assert len(calls) == 4


def _corner_at_wall_scene():  # type: ignore[no-untyped-def]
    """A wall y >= 0 and a box whose corner nearly meets it: a 2.7 cm corridor below the box."""
    from safe_deepc_gym.geometry import Polytope
    from safe_deepc_gym.scenes import Scene

    return Scene(Polytope.from_bounds([0.0, 0.0], [3.0, 1.0]),
                 (Polytope.from_bounds([1.2, 0.027], [2.0, 0.8]),), np.array([0.1, 0.0025]),
                 Polytope.from_bounds([2.8, 0.8], [2.9, 0.9]), 0.02)


def test_band_set_is_the_roomiest_box_not_the_greedy_flat_one() -> None:
    """Greedy growth towards a diagonal proposal runs x up to the corner and leaves a 1 mm slab."""
    scene = _corner_at_wall_scene()
    margin = 0.03
    sets = FilterSets(scene, "auto", margin, dict(STATS))
    p, u = np.array([0.1, 0.0025]), np.array([0.5, 0.5])
    flat = sets.grower.grow(p, u)  # the greedy box with the full margin: none (the wall)
    assert flat is None
    sets.start(p, u, soft=True)
    assert sets.h is not None and sets.stats["band_start_sets"] == 1
    lo, hi = -sets.h[2:], sets.h[:2]
    assert hi[1] - lo[1] > 0.05  # room to move away from the wall (the greedy box: ~1 mm)
    assert np.all(lo <= p) and np.all(p <= hi)


def test_band_set_is_left_once_the_margin_is_regained() -> None:
    scene = get_scene("mecanum_lab")
    margin = 0.05
    sets = FilterSets(scene, "auto", margin, {**STATS, "band_exits": 0})
    sets.start(np.array([0.6 - 0.26, 0.3]), np.zeros(2), soft=True)
    assert sets.in_band_set
    q = np.array([0.6 - 0.32, 0.3])  # d_min + margin + 1 cm from the obstacle
    sets.leave_band(q, np.zeros(2))
    assert not sets.in_band_set and sets.stats["band_exits"] == 1
    assert sets.grower.grow(q, np.zeros(2)) is not None and sets.polytope is not None
    assert sets.polytope.contains(q)


def test_an_output_that_excludes_every_box_means_no_growth() -> None:
    """``excludes(p)``: no box around points with ``p`` (grow's None), seen from ``p`` alone."""
    scene = get_scene("mecanum_lab")
    sets = FilterSets(scene, "auto", 0.01, dict(STATS))
    rng = np.random.default_rng(0)
    lo, hi = scene.workspace.bounds
    assert not sets.excludes(np.array([0.0, 0.0]))  # only tried after a growth found no box
    excluded = 0
    p = rng.uniform(lo, hi)
    for _ in range(400):
        p = p + rng.normal(0.0, 0.1, 2) if rng.random() < 0.8 else rng.uniform(lo, hi)
        pts = np.vstack([p, p + rng.normal(0.0, 0.05, (5, 2))])
        u = rng.normal(0.0, 1.0, 2)
        if sets.excludes(p):
            excluded += 1
            assert not sets.grower.is_safe(p.tolist(), p.tolist())
            assert sets.grower.grow(pts, u) is None
        else:
            sets.grow(pts, u)
    assert excluded > 10  # the walls and the last obstacle that was too close
    homothety = FilterSets(scene, "homothety", 0.01, dict(STATS))
    homothety._no_box = True
    assert not homothety.excludes(np.array([0.0, 0.0]))  # only the box grower's test
