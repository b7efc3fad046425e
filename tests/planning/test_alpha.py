"""The exact alpha of problem (6): against Algorithm 1, tight against the geometry QP, culling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import (
    PlanningError,
    SceneGeometry,
    alpha_bisection,
    alpha_exact,
    alpha_exact_batch,
    pi_nonempty,
)
from safe_deepc_gym.scenes import Scene, get_scene, random_scene


@pytest.mark.parametrize(
    "scene",
    [
        get_scene("six_obstacles"),
        get_scene("quadcopter_walls"),
        random_scene(3, dim=2, rotated=True),
        random_scene(4, dim=3, rotated=True),
    ],
    ids=["six", "quad", "rot2d", "rot3d"],
)
def test_exact_matches_bisection(scene, free_points) -> None:
    g = SceneGeometry(scene)
    Y = free_points(g, 12, 0, draws=20)
    a_ex, _ = alpha_exact_batch(g, Y)
    for y, ae in zip(Y, a_ex, strict=True):
        ab = alpha_bisection(g, y, eps=1e-3)
        assert 0.0 <= ae - ab <= 1e-3 + 1e-9
        # exact alpha is feasible and (when < 1) tight
        d = g.set_distances(y, ae)
        assert d.min() >= scene.d_min
        if ae < 1:
            assert d.min() - scene.d_min < 1e-5
            assert not pi_nonempty(g, y, min(1.0, ae + 1e-4))


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(0.3, 2.7),
    cy=st.floats(0.3, 1.7),
    w=st.floats(0.05, 0.6),
    h=st.floats(0.05, 0.6),
    th=st.floats(0, np.pi),
    yx=st.floats(0.01, 2.99),
    yy=st.floats(0.01, 1.99),
)
def test_property_exact_vs_bisection(cx, cy, w, h, th, yx, yy) -> None:
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2 @ R.T + [cx, cy]
    box = Polytope.from_bounds([cx - w / 2, cy - h / 2], [cx + w / 2, cy + h / 2])
    y = np.array([yx, yy])
    for obs in (Polytope.from_vertices(corners), box):
        if obs.distance_to_point(y) < 0.06:
            continue
        try:
            sc = Scene(
                Polytope.from_bounds([0, 0], [3, 2]),
                (obs,),
                y,
                Polytope.from_center_size([2.95, 1.95], 0.02),
                0.05,
            )
        except ValueError:
            continue
        g = SceneGeometry(sc)
        ae, _ = alpha_exact(g, y)
        ab = alpha_bisection(g, y, eps=1e-3)
        assert -1e-9 <= ae - ab <= 1e-3 + 1e-9
        assert g.ws.homothety(y, ae).distance_to(obs) >= 0.05 - 1e-9


@pytest.mark.parametrize("which", ["rot3d", "rot2d", "hexagon"])
def test_culled_exact_alpha_is_tight(which: str, hexagon_scene, free_points) -> None:
    """Every returned alpha is safe and tight against an independent QP distance."""
    scene = {"rot3d": lambda: random_scene(16, dim=3, rotated=True),
             "rot2d": lambda: random_scene(7, dim=2, rotated=True),
             "hexagon": lambda: hexagon_scene}[which]()
    g = SceneGeometry(scene)
    Y = free_points(g, 60, 3, factor=1.02)
    a, k = alpha_exact_batch(g, Y)
    for y, ai, ki in zip(Y, a, k, strict=True):
        # the geometry module's polished QP distance, not the planner's feature kernel
        H = scene.workspace.homothety(y, ai)
        d = np.array([H.distance_to(o) for o in scene.obstacles])
        assert d.min() >= scene.d_min
        if ai < 1:  # tight: the sets are sized for d_min + 1e-8 m
            assert d.min() - scene.d_min < 1e-8 + 1e-9
            assert d[ki] - scene.d_min < 1e-8 + 1e-9


def test_culled_alpha_matches_per_obstacle_minimum(free_points) -> None:
    """Culling keeps the minimum over obstacles: compare with one-obstacle scenes."""
    sc = random_scene(18, dim=3, rotated=True)
    g = SceneGeometry(sc)
    Y = free_points(g, 25, 4, factor=1.02)
    a, _ = alpha_exact_batch(g, Y)
    per = []
    for o in sc.obstacles:
        g1 = SceneGeometry(Scene(sc.workspace, (o,), sc.start, sc.target, sc.d_min, name="one"))
        per.append(alpha_exact_batch(g1, Y)[0])
    np.testing.assert_allclose(a, np.min(per, axis=0), atol=1e-12)


def test_no_obstacles_gives_alpha_one() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(Scene(sc.workspace, (), sc.start, sc.target, sc.d_min, name="empty"))
    a, k = alpha_exact_batch(g, np.array([[0.5, 0.5], [2.0, 1.0]]))
    assert np.array_equal(a, [1.0, 1.0]) and np.array_equal(k, [-1, -1])


def test_bad_sample_raises() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    with pytest.raises(PlanningError, match="d_min"):
        alpha_exact(g, np.array([0.71, 0.5]))  # inside obstacle 0
    with pytest.raises(PlanningError, match="outside the workspace"):
        alpha_exact(g, np.array([-1.0, 0.5]))
    with pytest.raises(PlanningError, match="shape"):
        alpha_exact(g, np.array([0.5, 0.5, 0.5]))
