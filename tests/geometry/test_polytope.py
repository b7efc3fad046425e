import json
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safe_deepc_gym.geometry import GeometryError, Polytope

coords = st.floats(-5, 5, allow_nan=False, allow_infinity=False)
sizes = st.floats(0.05, 3, allow_nan=False, allow_infinity=False)


def box_strategy(dim):
    return st.tuples(st.lists(coords, min_size=dim, max_size=dim),
                     st.lists(sizes, min_size=dim, max_size=dim))


def rotated(center, half, theta):
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    return Polytope.from_vertices(np.asarray(center) + corners @ R.T)


@pytest.mark.parametrize(
    ("A", "b", "match"),
    [
        ([[1.0, 0.0]], [1.0, 2.0], "1 rows but b has 2"),
        ([[1.0, np.inf], [0, 1]], [1.0, 1.0], "non-finite"),
        ([[1.0, 0.0], [-1.0, 0.0]], [1.0, 1.0], "unbounded"),
        ([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]], [1.0, 0.0, 0.0, -1.0], "empty"),
        ([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, -2, 1, 1], "empty box"),
        ([[0.0, 0.0], [1.0, 0.0]], [1.0, 1.0], "zero"),
        ([1.0, 2.0], [1.0], "2-D array"),
    ],
)
def test_invalid_polytopes_raise_clear_errors(A, b, match):
    with pytest.raises(ValueError, match=match):
        Polytope(A, b)


def test_bad_box_arguments():
    with pytest.raises(ValueError, match="swap"):
        Polytope.from_bounds([1, 0], [0, 1])
    with pytest.raises(ValueError, match="shape"):
        Polytope.from_bounds([0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="size"):
        Polytope.from_center_size([0, 0], [-1, 1])
    with pytest.raises(ValueError, match="degenerate"):
        Polytope.from_vertices([[0, 0], [1, 1], [2, 2]])


def test_box_recognised_and_immutable():
    p = Polytope([[0, 2], [-3, 0], [0, -1], [1, 0]], [4, 0, 0, 1])
    assert p.is_box
    lo, hi = p.bounds
    np.testing.assert_allclose(lo, [0, 0])
    np.testing.assert_allclose(hi, [1, 2])
    with pytest.raises(ValueError):
        p.A[0, 0] = 5.0
    assert not rotated([0, 0], 1, 0.3).is_box


def test_closed_form_cases():
    box = Polytope.from_center_size([1.0, 1.0], [2.0, 4.0])
    c, r = box.chebyshev_center()
    np.testing.assert_allclose(c, [1, 1])
    assert r == pytest.approx(1.0)
    assert box.volume() == pytest.approx(8.0)
    assert box.distance_to_point([4.0, 1.0]) == pytest.approx(2.0)
    assert box.distance_to_point([3.0, 4.0]) == pytest.approx(np.hypot(1, 1))
    assert box.distance_to_point([1.0, 1.0]) == 0.0
    tri = Polytope.from_vertices([[0, 0], [1, 0], [0, 1]])
    assert tri.volume() == pytest.approx(0.5)
    assert tri.distance_to_point([1, 1]) == pytest.approx(np.sqrt(2) / 2, abs=1e-8)
    r_in = 1 / (2 + np.sqrt(2))
    assert tri.chebyshev_center()[1] == pytest.approx(r_in)
    far = Polytope.from_bounds([2, 2], [3, 3])
    assert tri.distance_to(far) == pytest.approx(1.5 * np.sqrt(2), abs=1e-7)
    cube = Polytope.from_center_size([0, 0, 0], 2.0)
    assert len(cube.vertices()) == 8
    assert cube.volume() == pytest.approx(8.0)
    oct_ = Polytope.from_vertices(np.vstack([np.eye(3), -np.eye(3)]))
    assert len(oct_.vertices()) == 6
    assert oct_.volume() == pytest.approx(4 / 3)


def test_vertices_ccw_2d():
    V = rotated([0.5, -0.2], np.array([1.0, 0.3]), 0.7).vertices()
    area2 = np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    assert area2 > 0
    assert len(V) == 4


def test_homothety_eq5():
    Y = Polytope.from_bounds([0, 0], [4, 2])
    ys = np.array([1.0, 1.0])
    H = Y.homothety(ys, 0.5)
    lo, hi = H.bounds
    np.testing.assert_allclose(lo, 0.5 * np.array([0, 0]) + 0.5 * ys)
    np.testing.assert_allclose(hi, 0.5 * np.array([4, 2]) + 0.5 * ys)
    assert Y.homothety(ys, 1.0) == Y
    with pytest.raises(ValueError, match="alpha"):
        Y.homothety(ys, 0.0)
    with pytest.raises(ValueError, match="shape"):
        Y.homothety([1, 1, 1], 0.5)


def test_intersection_and_margin():
    a = Polytope.from_bounds([0, 0], [1, 1])
    b = Polytope.from_bounds([0.8, 0.2], [2, 2])
    assert a.intersects(b)
    assert a.intersects(b, margin=0.09)
    assert not a.intersects(b, margin=0.11)
    assert not a.intersects(Polytope.from_bounds([1.1, 0], [2, 1]))
    assert a.intersects(Polytope.from_bounds([1.1, 0], [2, 1]), margin=-0.06)
    t = rotated([1.2, 0.5], 0.3, 0.5)
    assert a.intersects(t) == (a.distance_to(t) == 0.0)
    inter = a.intersection(b)
    np.testing.assert_allclose(inter.bounds[0], [0.8, 0.2])
    with pytest.raises(ValueError, match="do not intersect"):
        a.intersection(Polytope.from_bounds([3, 3], [4, 4]))


def test_serialisation_roundtrip():
    p = rotated([0, 0], 1, 0.4)
    q = Polytope.from_dict(json.loads(json.dumps(p.to_dict())))
    np.testing.assert_allclose(q.A, p.A)
    np.testing.assert_allclose(q.b, p.b)
    assert pickle.loads(pickle.dumps(p)) == p
    with pytest.raises(ValueError, match="keys"):
        Polytope.from_dict({"A": [[1]]})


def test_dimension_mismatch_errors():
    a = Polytope.from_bounds([0, 0], [1, 1])
    c = Polytope.from_bounds([0, 0, 0], [1, 1, 1])
    with pytest.raises(GeometryError, match="dimension"):
        a.distance_to(c)
    with pytest.raises(GeometryError, match="dimension"):
        a.contains([0, 0, 0])


@settings(max_examples=60, deadline=None)
@given(box_strategy(2), box_strategy(2))
def test_box_distance_matches_general_qp(b1, b2):
    p = Polytope.from_center_size(b1[0], b1[1])
    q = Polytope.from_center_size(b2[0], b2[1])
    # the same sets through the general (non-box) code path
    pg = Polytope(np.vstack([p.A, [[1, 1]] / np.sqrt(2)]),
                  np.concatenate([p.b, [np.sqrt(2) * 100]]))
    assert not pg.is_box
    assert p.distance_to(q) == pytest.approx(pg.distance_to(q), abs=1e-6)
    assert p.intersects(q) == pg.intersects(q)


@settings(max_examples=60, deadline=None)
@given(box_strategy(3), st.lists(coords, min_size=3, max_size=3))
def test_point_distance_properties(b, pt):
    p = Polytope.from_center_size(b[0], b[1])
    x = np.asarray(pt)
    d = p.distance_to_point(x)
    proj = p.project(x)
    assert p.contains(proj, tol=1e-9)
    assert d == pytest.approx(np.linalg.norm(x - proj), abs=1e-9)
    assert p.signed_distance_lower_bound(x) <= d + 1e-9
    assert (d == 0.0) == bool(p.contains(x))


@settings(max_examples=40, deadline=None)
@given(st.lists(coords, min_size=2, max_size=2), sizes, st.floats(0, np.pi),
       st.lists(coords, min_size=2, max_size=2))
def test_rotated_polytope_distance_properties(c, s, th, pt):
    p = rotated(c, s, th)
    x = np.asarray(pt)
    d = p.distance_to_point(x)
    V = p.vertices()
    # the distance never exceeds the distance to any vertex, and the lower bound holds
    assert d <= np.min(np.linalg.norm(V - x, axis=1)) + 1e-9
    assert p.signed_distance_lower_bound(x) <= d + 1e-7
    assert p.contains(V, tol=1e-7).all()


@settings(max_examples=40, deadline=None)
@given(box_strategy(2), st.lists(coords, min_size=2, max_size=2), st.floats(0.05, 1.0),
       st.floats(0.05, 1.0))
def test_homothety_monotone(b, ys, a1, a2):
    Y = Polytope.from_center_size(b[0], b[1])
    y_s = Y.project(np.asarray(ys))
    lo, hi = sorted((a1, a2))
    small, big = Y.homothety(y_s, lo), Y.homothety(y_s, hi)
    assert big.contains(small.vertices(), tol=1e-9).all()
    assert Y.contains(big.vertices(), tol=1e-9).all()
    assert small.contains(y_s, tol=1e-9)


def test_from_dict_round_trip_is_exact_and_still_normalises_other_rows():
    # rows already unit (a to_dict's) are kept as written: from_dict(to_dict(P)) has P's bits
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 4))
        th = rng.uniform(0, np.pi)
        R = np.eye(n)
        R[:2, :2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
        A = np.vstack([R.T, -R.T]) * rng.uniform(0.5, 3.0, size=(2 * n, 1))
        P = Polytope(A, rng.uniform(0.1, 2.0, size=2 * n))
        Q = Polytope.from_dict(json.loads(json.dumps(P.to_dict())))
        assert Q.A.tobytes() == P.A.tobytes() and Q.b.tobytes() == P.b.tobytes()
        assert pickle.loads(pickle.dumps(P)).A.tobytes() == P.A.tobytes()
    S = Polytope.from_dict({"A": [[2.0, 0.0], [-2.0, 0.0], [0.0, 3.0], [0.0, -3.0]],
                            "b": [2.0, 2.0, 3.0, 3.0]})
    np.testing.assert_array_equal(S.A, [[1, 0], [-1, 0], [0, 1], [0, -1]])
    np.testing.assert_array_equal(S.b, [1, 1, 1, 1])
