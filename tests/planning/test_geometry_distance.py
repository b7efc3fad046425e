"""The batched distances of geometry.distance against the Polytope QP distances."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.geometry.distance import (
    box_dist,
    point_dist,
    poly_arrays,
    poly_dist,
    segment_box_dist,
    segment_dist,
)


def _random_polys(rng: np.random.Generator, n: int, m: int) -> list[Polytope]:
    return [Polytope.from_vertices(rng.uniform(-3, 3, n) + 0.4 * rng.normal(size=(8, n)))
            for _ in range(m)]


@pytest.mark.parametrize("n", [2, 3])
def test_point_dist_matches_polytope(n: int) -> None:
    rng = np.random.default_rng(n)
    polys = _random_polys(rng, n, 4)
    X = rng.uniform(-4, 4, (30, n))
    D = point_dist(X, poly_arrays(polys, n))
    ref = np.array([[max(0.0, float(P.distance_to_point(x))) for P in polys] for x in X])
    np.testing.assert_allclose(D, ref, atol=1e-7)


@pytest.mark.parametrize("n", [2, 3])
def test_poly_dist_matches_qp_for_disjoint_pairs(n: int) -> None:
    rng = np.random.default_rng(20 + n)
    P, Q = _random_polys(rng, n, 6), _random_polys(rng, n, 6)
    keep = [j for j in range(6) if not P[j].intersects(Q[j])]
    Pa, Qa = poly_arrays([P[j] for j in keep], n), poly_arrays([Q[j] for j in keep], n)
    d, p, q = poly_dist(Pa.V, Pa.E0, Pa.E1, Pa.A, Pa.b, Qa)
    ref = [P[j].distance_to(Q[j]) for j in keep]
    np.testing.assert_allclose(d, ref, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(p - q, axis=1), d)


def test_segment_box_dist_matches_general_kernel() -> None:
    rng = np.random.default_rng(7)
    lo = rng.uniform(0, 4, (5, 2))
    hi = lo + rng.uniform(0.1, 1.0, (5, 2))
    boxes = poly_arrays([Polytope.from_bounds(a, b) for a, b in zip(lo, hi, strict=True)], 2)
    P0, P1 = rng.uniform(-1, 5, (40, 2)), rng.uniform(-1, 5, (40, 2))
    np.testing.assert_allclose(segment_box_dist(P0, P1, lo, hi), segment_dist(P0, P1, boxes),
                               atol=1e-9)
    np.testing.assert_allclose(box_dist(lo[0], hi[0], lo, hi)[0], 0.0)


class _NoVertices:
    def vertices(self) -> np.ndarray:
        raise ValueError("flat")


def test_degenerate_polytope_raises_the_given_error() -> None:
    with pytest.raises(ValueError, match="degenerate"):
        poly_arrays([_NoVertices()], 2)  # type: ignore[list-item]
    with pytest.raises(KeyError):
        poly_arrays([_NoVertices()], 2, error=KeyError)  # type: ignore[list-item]
