"""Box faces near general polytopes: the closed-form limits are safe and tight (independent checks).

The distances here are the geometry module's exact feature distances (``poly_dist``,
``point_dist``), not the face limits' own arithmetic.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.geometry.distance import PolyArrays, point_dist, poly_arrays, poly_dist
from safe_deepc_gym.planning import PlanningError, SceneGeometry
from safe_deepc_gym.planning.shapes import BoxBuilder
from safe_deepc_gym.planning.shapes.box_general import face_limit_general
from safe_deepc_gym.planning.shapes.box_slab import ConvexObstacles, k_range
from safe_deepc_gym.scenes import random_scene


def _box_dist(lo: np.ndarray, hi: np.ndarray, ob: PolyArrays) -> float:
    """Exact distance of the box ``[lo, hi]`` to the nearest obstacle (disjoint from all)."""
    ba = poly_arrays([Polytope.from_bounds(lo, hi)], lo.size)
    m = ob.m

    def rep(x: np.ndarray) -> np.ndarray:
        return np.repeat(x, m, axis=0)

    d, _, _ = poly_dist(rep(ba.V), rep(ba.E0), rep(ba.E1), rep(ba.A), rep(ba.b), ob)
    return float(d.min())


def _random_polytope(rng: np.random.Generator, dim: int) -> Polytope:
    """A rotated box or the hull of random points (no axis-parallel facets, generically)."""
    c = rng.uniform(0.5, 2.5, dim)
    if rng.random() < 0.5:
        half = rng.uniform(0.05, 0.4, dim)
        corners = np.array(np.meshgrid(*[[-1, 1]] * dim, indexing="ij")).reshape(dim, -1).T
        q, _ = np.linalg.qr(rng.normal(size=(dim, dim)))
        return Polytope.from_vertices(c + (corners * half) @ q.T)
    return Polytope.from_vertices(c + rng.normal(size=(int(rng.integers(dim + 1, 10)), dim)) * 0.25)


@pytest.mark.parametrize("dim", [2, 3])
def test_face_limits_are_safe_and_tight(dim: int) -> None:
    """Random polytopes, random safe boxes, faces pushed in turn: ``dist >= d`` at the limit
    (up to rounding) and ``< d`` 1e-6 beyond it; a face not limited reaches ``t_max``."""
    rng = np.random.default_rng(10 + dim)
    n_limited = 0
    for _ in range(40):
        polys = [_random_polytope(rng, dim) for _ in range(int(rng.integers(1, 5)))]
        ob = poly_arrays(polys, dim)
        d = float(rng.uniform(0.01, 0.3))
        obs = ConvexObstacles(ob, d)
        y = rng.uniform(0.0, 3.0, dim)
        cl = float(point_dist(y[None], ob).min())
        if not cl > 1.01 * d:
            continue
        h = (cl - d) / math.sqrt(dim) * rng.uniform(0.1, 0.99)
        lo, hi = y - h * rng.uniform(0.2, 1.0, dim), y + h * rng.uniform(0.2, 1.0, dim)
        for _ in range(4):  # later faces start from boxes touching O + d-ball
            k, side = int(rng.integers(dim)), int(rng.choice([-1, 1]))
            t0 = hi[k] if side > 0 else lo[k]
            t_max = float(t0 + side * rng.uniform(0.01, 3.0))
            t, limited = face_limit_general(obs, lo.tolist(), hi.tolist(), k, side, t_max)
            assert (t - t0) * side >= 0.0
            (hi if side > 0 else lo)[k] = t
            assert _box_dist(lo, hi, ob) >= d - 1e-9
            if limited:
                n_limited += 1
                L, H = lo.copy(), hi.copy()
                (H if side > 0 else L)[k] = t + side * 1e-6
                assert _box_dist(L, H, ob) < d
            else:
                assert t == t_max
    assert n_limited >= 10


def test_k_range_of_a_diamond() -> None:
    """The strip ``|y - 1| <= 0.1`` against the diamond of radius 0.5 at (2, 1), d = 0.2."""
    P = Polytope.from_vertices([[2.0, 0.5], [2.5, 1.0], [2.0, 1.5], [1.5, 1.0]])
    obs = ConvexObstacles(poly_arrays([P], 2), 0.2)
    kmin, kmax = k_range(obs, 0, [0.0, 0.9], [0.0, 1.1], 0)
    assert kmin == pytest.approx(1.3, abs=1e-12) and kmax == pytest.approx(2.7, abs=1e-12)
    # y in [1.6, 1.65]: the offset upper edges y = 1.5 -+ (x - 2) + 0.2 sqrt(2) cross y = 1.6
    kmin, kmax = k_range(obs, 0, [0.0, 1.6], [0.0, 1.65], 0)
    r2 = 0.2 * math.sqrt(2.0)
    assert kmin == pytest.approx(2.1 - r2, abs=1e-12) and kmax == pytest.approx(1.9 + r2, abs=1e-12)
    # y in [1.66, 1.68] (above the offset edges, which end at 1.5 + 0.1 sqrt(2)): the vertex arc
    kmin, kmax = k_range(obs, 0, [0.0, 1.66], [0.0, 1.68], 0)
    w = math.sqrt(0.2**2 - 0.16**2)
    assert kmin == pytest.approx(2.0 - w, abs=1e-12) and kmax == pytest.approx(2.0 + w, abs=1e-12)
    assert k_range(obs, 0, [0.0, 1.8], [0.0, 1.9], 0) == (math.inf, -math.inf)



def test_k_range_of_an_octahedron_on_a_corner_line() -> None:
    """``|x|_1 <= 0.5``, d = 0.1, ``(y, z)`` in ``[0.2, 0.3]^2``: the extremes along x are where
    the slab's corner line (0.2, 0.2) crosses the offset facets ``-+x + y + z = 0.5 + d sqrt 3``."""
    V = [[s * 0.5 if i == j else 0.0 for j in range(3)] for i in range(3) for s in (1, -1)]
    obs = ConvexObstacles(poly_arrays([Polytope.from_vertices(V)], 3), 0.1)
    kmin, kmax = k_range(obs, 0, [0.0, 0.2, 0.2], [0.0, 0.3, 0.3], 0)
    x = 0.4 - 0.5 - 0.1 * math.sqrt(3.0)
    assert kmin == pytest.approx(x, abs=1e-12) and kmax == pytest.approx(-x, abs=1e-12)



def test_k_range_over_a_wide_slab_is_the_bounding_box() -> None:
    """A slab whose rectangle holds the obstacle's projection with room to spare: every vertex
    and edge is inside it, no corner line comes near, so the extremes are the lowest and the
    highest vertex -+ d, bit for bit (the edges inside the slab give nothing lower)."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        P = _random_polytope(rng, 3)
        obs = ConvexObstacles(poly_arrays([P], 3), 0.1)
        V = obs.vertices(0)
        lo, hi = (V.min(axis=0) - 1.0).tolist(), (V.max(axis=0) + 1.0).tolist()
        for k in range(3):
            assert k_range(obs, 0, lo, hi, k) == (float(V[:, k].min()) - 0.1,
                                                  float(V[:, k].max()) + 0.1)


def test_a_flat_side_contact_does_not_block_a_face() -> None:
    """The box sits exactly d above a box obstacle's top (a flat offset facet): its right face
    slides along it freely; the left face of a box touching with its corner cannot move."""
    P = Polytope.from_bounds([1.0, 0.0], [2.0, 0.5])
    tri = Polytope.from_vertices([[0.0, 1.6], [0.3, 1.6], [0.0, 1.9]])  # general obstacles
    obs = ConvexObstacles(poly_arrays([P, tri], 2), 0.1)
    assert face_limit_general(obs, [1.2, 0.6], [1.4, 0.8], 0, 1, 2.5) == (2.5, False)
    # corner (2 + 0.1 cos 45deg, 0.5 + 0.1 sin 45deg) on the arc around (2, 0.5): blocked
    c = 0.1 / math.sqrt(2.0)
    t, limited = face_limit_general(obs, [2.0 + c, 0.5 + c], [2.3, 0.8], 0, -1, 1.5)
    assert limited and t == pytest.approx(2.0 + c, abs=1e-9)


@pytest.mark.parametrize(("seed", "dim"), [(6, 2), (17, 3)])
def test_clearance_matches_the_geometry_module(seed: int, dim: int) -> None:
    g = SceneGeometry(random_scene(seed, dim=dim, rotated=True))
    obs = ConvexObstacles(g.obs, g.d_safe)
    X = np.random.default_rng(seed).uniform(g.ws_lo, g.ws_hi, (400, dim))
    ours = np.array([obs.clearance(x.tolist()) for x in X])
    ref = g.clearance(X)
    assert np.array_equal(ours == 0.0, ref == 0.0)
    np.testing.assert_allclose(ours, ref, rtol=0.0, atol=1e-12)


def _clear_points(g: SceneGeometry, seed: int, factor: float, n: int) -> list[np.ndarray]:
    """``n`` seeded uniform points of the workspace with clearance above ``factor d_safe``."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        y = rng.uniform(g.ws_lo, g.ws_hi)
        if g.clearance(y)[0] > factor * g.d_safe:
            out.append(y)
    return out


@pytest.mark.parametrize(("seed", "dim"), [(7, 2), (15, 3)])
def test_grown_boxes_are_face_maximal(seed: int, dim: int) -> None:
    """Every face of a grown box is at the workspace or cannot move 1e-6 further."""
    sc = random_scene(seed, dim=dim, rotated=True)
    g = SceneGeometry(sc)
    build = BoxBuilder(g)
    for y in _clear_points(g, seed, 1.5, 4):
        S, _ = build(y)
        lo, hi = S.bounds
        assert np.all(lo <= y) and np.all(y <= hi)
        assert _box_dist(lo, hi, g.obs) >= g.d_safe - 1e-9
        for k in range(dim):
            for side in (1, -1):
                L, H = lo.copy(), hi.copy()
                if side > 0:
                    if H[k] >= g.ws_hi[k]:
                        continue
                    H[k] += 1e-6
                else:
                    if L[k] <= g.ws_lo[k]:
                        continue
                    L[k] -= 1e-6
                assert _box_dist(L, H, g.obs) < g.d_safe


@pytest.mark.parametrize(("seed", "dim"), [(8, 2), (16, 3)])
def test_boxes_do_not_depend_on_the_obstacle_order(seed: int, dim: int) -> None:
    """The faces visit the obstacles nearest first and stop at the first out of reach, the
    searches are capped at the limit so far: the boxes are bit-identical for any order."""
    sc = random_scene(seed, dim=dim, rotated=True)
    rev = dataclasses.replace(sc, obstacles=tuple(reversed(sc.obstacles)))
    g, g_rev = SceneGeometry(sc), SceneGeometry(rev)
    build, build_rev = BoxBuilder(g), BoxBuilder(g_rev)
    obs = ConvexObstacles(g.obs, g.d_safe)
    for k in range(dim):
        x = obs.data
        assert x.lo[x.by_lo[k], k].tolist() == sorted(x.lo[:, k].tolist())
        assert x.hi[x.by_hi[k], k].tolist() == sorted(x.hi[:, k].tolist(), reverse=True)
    for y in _clear_points(g, seed, 1.2, 20):
        lo, hi = build(y)[0].bounds
        lo_r, hi_r = build_rev(y)[0].bounds
        assert np.array_equal(lo, lo_r) and np.array_equal(hi, hi_r)


def test_convex_obstacles_reject_a_bad_distance() -> None:
    P = Polytope.from_vertices([[2.0, 0.5], [2.5, 1.0], [2.0, 1.5]])
    with pytest.raises(PlanningError, match="distance"):
        ConvexObstacles(poly_arrays([P], 2), 0.0)


_GROW = """
import sys
import numpy as np
from safe_deepc_gym.planning import SceneGeometry
from safe_deepc_gym.planning.shapes import BoxBuilder
from safe_deepc_gym.scenes import random_scene
for seed, dim, rotated in ((7, 2, True), (15, 3, True), (3, 2, False), (12, 3, False)):
    g = SceneGeometry(random_scene(seed, dim=dim, rotated=rotated))
    build = BoxBuilder(g)
    rng = np.random.default_rng(seed)
    for _ in range(60):
        y = rng.uniform(g.ws_lo, g.ws_hi)
        if g.clearance(y)[0] > 1.2 * g.d_safe:
            lo, hi = build(y)[0].bounds
            print(" ".join(float(v).hex() for v in np.concatenate([lo, hi])))
"""


def test_compiled_growth_is_the_python_growth() -> None:
    """The boxes grown by the compiled face limits are the bits of the same functions run as
    Python (``SAFE_DEEPC_GYM_JIT=0``), in 2-D and 3-D near rotated obstacles and near boxes
    (:mod:`.box_general` and :mod:`.box`'s own growth)."""
    run = [sys.executable, "-c", _GROW]
    py = subprocess.run(run, env={**os.environ, "SAFE_DEEPC_GYM_JIT": "0"}, check=True,
                        capture_output=True, text=True).stdout
    compiled = subprocess.run(run, check=True, capture_output=True, text=True).stdout
    assert len(py.splitlines()) > 40 and py == compiled
