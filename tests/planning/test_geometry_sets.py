"""The light sets of geometry.sets: LP-free intersection test, numpy vertex enumeration."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.geometry.sets import (
    BoxSet,
    HSet,
    as_hset,
    as_polytope,
    enumerate_vertices,
    homothety_offsets,
    sets_intersect,
)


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


def test_box_set_matches_polytope() -> None:
    B = BoxSet(np.array([0.0, 1.0]), np.array([2.0, 3.0]))
    P = as_polytope(B)
    assert P is B.polytope() and P == Polytope.from_bounds([0, 1], [2, 3])
    assert B.dim == 2 and B.is_box
    assert B.contains(np.array([2.0, 3.0])) and not B.contains(np.array([2.0, 3.0]), tol=-1e-12)
    np.testing.assert_array_equal(B.contains(np.array([[1.0, 2.0], [3.0, 2.0]])), [True, False])
    H = as_hset(B)
    assert isinstance(H, HSet) and sets_intersect(H, as_hset(P))
    np.testing.assert_allclose(np.c_[H.lo, H.hi], np.c_[B.lo, B.hi])


def test_flat_hset_raises_the_given_error() -> None:
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    with pytest.raises(ValueError, match="flat or empty"):
        HSet(A, np.array([1.0, -1.0, 1.0, 1.0]))  # x = 1 exactly
    with pytest.raises(KeyError):
        HSet(A, np.array([1.0, -1.0, 1.0, 1.0]), error=KeyError)


def test_homothety_offsets_match_polytope_homothety() -> None:
    Y = Polytope.from_vertices(np.array([[0, 0], [3, 0], [2, 2], [0, 1.5]]))
    y = np.array([1.0, 0.7])
    np.testing.assert_array_equal(homothety_offsets(Y.A, Y.b, y, 0.4), Y.homothety(y, 0.4).b)
