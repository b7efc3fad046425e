"""Box shape: the planner's builder and the filter's grower keep d_min from box obstacles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import PlanningError, SceneGeometry, plan_safe_sets
from safe_deepc_gym.planning.shapes import BoxBuilder, BoxSetGrower, set_polytope
from safe_deepc_gym.planning.shapes.box_general import slanted_rows, workspace_bound
from safe_deepc_gym.scenes import Scene, get_scene, random_scene


def test_box_plan_verifies() -> None:
    rep = plan_safe_sets("six_obstacles", set_shape="box").verify()
    assert rep.ok, rep.failures


def test_box_sets_in_a_triangle_workspace_without_obstacles() -> None:
    sc = get_scene("six_obstacles")
    tri = Polytope.from_vertices([[0.0, 0.0], [3.0, 0.0], [0.0, 2.5]])
    tri_scene = Scene(name="tri", workspace=tri, obstacles=(), start=np.array([0.2, 0.2]),
                      target=Polytope.from_bounds([0.5, 0.5], [0.7, 0.7]), d_min=sc.d_min)
    S, _ = BoxBuilder(SceneGeometry(tri_scene))(np.array([1.0, 0.5]))
    lo, hi = S.bounds
    # grown to the legs and the hypotenuse (2.5 x + 3 y <= 7.5), not left at the first cube
    assert lo[0] == 0.0 and lo[1] == 0.0 and hi[0] > 1.2 and hi[1] > 0.6
    assert 2.5 * hi[0] + 3.0 * hi[1] == pytest.approx(7.5, abs=1e-12)
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    assert np.all(tri.contains(corners, tol=1e-12))
    with pytest.raises(PlanningError, match="not inside the workspace"):
        BoxBuilder(SceneGeometry(tri_scene))(np.array([2.0, 1.5]))
    assert plan_safe_sets(tri_scene, set_shape="box").verify().ok


def _chamfered(sc: Scene) -> Scene:
    """``sc`` with every corner of its box workspace cut off where the start and target allow."""
    lo, hi = (np.asarray(x, dtype=float) for x in sc.workspace.bounds)
    n = sc.dim
    A, b = [*np.eye(n), *-np.eye(n)], [*hi, *-lo]
    keep = np.vstack([sc.start, sc.target.vertices()])
    for corner in range(2 ** n):
        signs = np.array([1.0 if corner >> j & 1 else -1.0 for j in range(n)])
        a = signs / np.sqrt(n)
        at_corner = a @ np.where(signs > 0, hi, lo)
        cut = max(float(np.max(keep @ a)) + 0.05, at_corner - 0.25 * float(np.min(hi - lo)))
        if cut < at_corner:
            A.append(a)
            b.append(cut)
    return dataclasses.replace(sc, workspace=Polytope(np.array(A), np.array(b)))


@pytest.mark.parametrize(("seed", "dim", "rotated"),
                         [(0, 2, False), (3, 2, True), (1, 3, False), (2, 3, True)])
def test_box_plan_in_a_chamfered_workspace_verifies_and_reaches_the_cuts(
        seed: int, dim: int, rotated: bool) -> None:
    sc = _chamfered(random_scene(seed, dim=dim, rotated=rotated))
    assert not sc.workspace.is_box
    plan = plan_safe_sets(sc, set_shape="box")
    assert plan.verify().ok  # the independent check: in the workspace, d_min from obstacles
    W = sc.workspace
    cuts = slice(2 * dim, None)
    slack = min(float(np.min(W.b[cuts] - S.vertices() @ W.A[cuts].T)) for S in plan.sets[:-1])
    assert -1e-12 < slack < 1e-9  # a box pushed up to a slanted facet, not past it


def _corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(len(lo), -1).T


def test_workspace_bound_is_the_vertex_limit() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 4))
        a = rng.normal(size=n)
        a[rng.random(n) < 0.3] = 0.0
        lo = rng.uniform(-1.0, 0.0, n)
        hi = lo + rng.uniform(0.1, 1.0, n)
        b = float(np.max(_corners(lo, hi) @ a)) + 0.5
        k, side = int(rng.integers(n)), int(rng.choice([1, -1]))
        rows = slanted_rows(a[None, :], [b])
        t = workspace_bound(*rows, lo, hi, k, side, side * np.inf)
        if rows[0].shape[0] == 0 or a[k] * side <= 0:
            assert t == side * np.inf
            continue
        moved_lo, moved_hi = lo.copy(), hi.copy()
        (moved_hi if side > 0 else moved_lo)[k] = t
        assert np.max(_corners(moved_lo, moved_hi) @ a) == pytest.approx(b, abs=1e-12)


@pytest.mark.parametrize(("seed", "dim"), [(5, 2), (8, 2), (16, 3)])
def test_box_plan_with_rotated_obstacles_verifies(seed: int, dim: int) -> None:
    """Boxes grown against general polytopes keep d_min (the independent verify: exact QPs)."""
    sc = random_scene(seed, dim=dim, rotated=True)
    plan = plan_safe_sets(sc, set_shape="box")
    assert all(S.is_box for S in plan.sets[:-1])
    rep = plan.verify()
    assert rep.ok, rep.failures
    assert rep.min_clearance >= sc.d_min


def test_box_with_rotated_obstacle_is_tight() -> None:
    """A face stops where the box touches the d_min offset of a rotated obstacle, not before."""
    diamond = Polytope.from_vertices([[2.0, 0.5], [2.5, 1.0], [2.0, 1.5], [1.5, 1.0]])
    sc = Scene(name="diamond", workspace=Polytope.from_bounds([0.0, 0.0], [4.0, 2.0]),
               obstacles=(diamond,), start=np.array([0.5, 1.0]),
               target=Polytope.from_bounds([3.5, 0.8], [3.9, 1.2]), d_min=0.1)
    S, _ = BoxBuilder(SceneGeometry(sc))(np.array([0.5, 1.0]))
    P = S.polytope()
    d = P.distance_to(diamond)
    assert sc.d_min <= d <= sc.d_min + 1e-6


def test_box_builder_contains_center_and_keeps_d_min() -> None:
    sc = get_scene("six_obstacles")
    g = SceneGeometry(sc)
    y = np.array([1.2, 0.3])
    S, alpha = BoxBuilder(g)(y)
    assert np.isnan(alpha) and S.contains(y)
    P = S.polytope()
    assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min
    assert sc.workspace.contains_polytope(P)


@pytest.mark.parametrize("margin", [0.0, 0.01])
def test_box_grower_keeps_margin(margin: float) -> None:
    sc = get_scene("six_obstacles")
    grower = BoxSetGrower(sc, margin)
    p = np.array([[1.2, 0.3], [1.22, 0.35]])
    for direction in (None, np.array([1.0, 0.0]), np.array([0.0, -1.0])):
        h = grower.grow(p, direction)
        assert h is not None
        P = set_polytope(grower.F, h)
        assert np.all(P.contains(p))
        assert min(P.distance_to(o) for o in sc.obstacles) >= sc.d_min + margin - 1e-9
        lo, hi = sc.workspace.bounds
        assert sc.workspace.contains_polytope(P) and np.all(P.bounds[0] >= lo + margin - 1e-12)


def test_box_grower_prefers_the_direction_and_rejects_unsafe_seeds() -> None:
    sc = get_scene("six_obstacles")
    grower = BoxSetGrower(sc)
    assert grower.face_order([0.2, -1.0])[0] == (1, -1)
    assert grower.grow(np.array([0.69, 0.5])) is None  # within d_min of obstacle 0
    with pytest.raises(PlanningError, match="box workspace"):
        BoxSetGrower(random_scene(5, dim=2, rotated=True))
    with pytest.raises(PlanningError, match="margin"):
        BoxSetGrower(sc, margin=-1.0)
    assert isinstance(set_polytope(grower.F, grower.grow(np.array([0.3, 0.3]))), Polytope)

