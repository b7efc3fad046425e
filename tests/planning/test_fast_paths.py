"""The fast paths: culled exact alpha, LP-free intersection test, numpy vertex enumeration."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import SceneGeometry, alpha_exact_batch, plan_safe_sets
from safe_deepc_gym.planning.sequence import HSet, enumerate_vertices, sets_intersect
from safe_deepc_gym.scenes import Scene, random_scene


def _free_points(geom: SceneGeometry, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Y = geom.ws_lo + rng.random((40 * k, geom.dim)) * (geom.ws_hi - geom.ws_lo)
    Y = Y[geom.ws.contains(Y)]
    return Y[geom.clearance(Y) > geom.d_safe * 1.02][:k]


def _hexagon_scene() -> Scene:
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    ws = Polytope.from_vertices(np.c_[2 + 2 * np.cos(t), 2 + 1.5 * np.sin(t)])
    rot = [
        Polytope.from_vertices(c + np.array([[0.3, 0.1], [-0.1, 0.3], [-0.3, -0.1], [0.1, -0.3]]))
        for c in (np.array([1.5, 2.0]), np.array([2.6, 1.4]))
    ]
    return Scene(
        workspace=ws,
        obstacles=tuple(rot),
        start=np.array([0.6, 2.0]),
        target=Polytope.from_center_size([3.3, 2.0], 0.3),
        d_min=0.05,
        name="hexagon",
    )


@pytest.mark.parametrize(
    "scene",
    [random_scene(16, dim=3, rotated=True), random_scene(7, dim=2, rotated=True), _hexagon_scene()],
    ids=["rot3d", "rot2d", "hexagon"],
)
def test_culled_exact_alpha_is_tight(scene: Scene) -> None:
    """Every returned alpha is safe and tight against an independent QP distance."""
    g = SceneGeometry(scene)
    Y = _free_points(g, 60, 3)
    a, k = alpha_exact_batch(g, Y)
    for y, ai, ki in zip(Y, a, k, strict=True):
        # the geometry module's polished QP distance, not the planner's feature kernel
        H = scene.workspace.homothety(y, ai)
        d = np.array([H.distance_to(o) for o in scene.obstacles])
        assert d.min() >= scene.d_min
        if ai < 1:  # tight: the sets are sized for d_min + 1e-8 m
            assert d.min() - scene.d_min < 1e-8 + 1e-9
            assert d[ki] - scene.d_min < 1e-8 + 1e-9


def test_culled_alpha_matches_per_obstacle_minimum() -> None:
    """Culling keeps the minimum over obstacles: compare with one-obstacle scenes."""
    sc = random_scene(18, dim=3, rotated=True)
    g = SceneGeometry(sc)
    Y = _free_points(g, 25, 4)
    a, _ = alpha_exact_batch(g, Y)
    per = []
    for o in sc.obstacles:
        g1 = SceneGeometry(Scene(sc.workspace, (o,), sc.start, sc.target, sc.d_min, name="one"))
        per.append(alpha_exact_batch(g1, Y)[0])
    np.testing.assert_allclose(a, np.min(per, axis=0), atol=1e-12)


def test_plan_on_non_box_workspace_verifies() -> None:
    p = plan_safe_sets(_hexagon_scene())
    assert p.verify().ok


def _random_hset(rng: np.random.Generator, n: int) -> HSet:
    c = rng.uniform(-1, 1, n)
    V = c + rng.normal(size=(8, n)) * rng.uniform(0.2, 0.8)
    P = Polytope.from_vertices(V)
    return HSet(np.asarray(P.A), np.asarray(P.b))


@pytest.mark.parametrize("n", [2, 3])
def test_sets_intersect_matches_lp(n: int) -> None:
    rng = np.random.default_rng(n)
    agree = 0
    for _ in range(60):
        S, T = _random_hset(rng, n), _random_hset(rng, n)
        lp = Polytope(S.A, S.b).intersects(Polytope(T.A, T.b))
        assert sets_intersect(S, T) == lp
        agree += lp
    assert 5 < agree < 55  # both outcomes exercised


@pytest.mark.parametrize("n", [2, 3])
def test_enumerate_vertices_matches_geometry(n: int) -> None:
    rng = np.random.default_rng(10 + n)
    for _ in range(10):
        H = _random_hset(rng, n)
        V, act = enumerate_vertices(H.A, H.b)
        W = Polytope(H.A, H.b).vertices()
        assert V.shape == W.shape
        dist = np.linalg.norm(V[:, None, :] - W[None, :, :], axis=-1).min(axis=1)
        assert dist.max() < 1e-9
        assert np.all(act.sum(axis=1) >= n)
        lo, hi = Polytope(H.A, H.b).bounds
        np.testing.assert_allclose(H.lo, lo, atol=1e-9)
        np.testing.assert_allclose(H.hi, hi, atol=1e-9)
