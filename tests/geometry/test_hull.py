import numpy as np
import pytest

from safe_deepc_gym.geometry import GeometryError
from safe_deepc_gym.geometry.hull import box_corners, halfspace_vertices, hull_halfspaces


def test_hull_and_vertices_round_trip_2d():
    V = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0], [1.0, 0.5]])
    A, b = hull_halfspaces(V)
    assert A.shape == (4, 2)
    np.testing.assert_allclose(np.linalg.norm(A, axis=1), 1.0)
    W = halfspace_vertices(A, b, np.array([1.0, 0.5]))
    assert W.shape == (4, 2)
    ang = np.arctan2(W[:, 1] - 0.5, W[:, 0] - 1.0)
    assert np.all(np.diff(ang) > 0)  # counter-clockwise
    np.testing.assert_allclose(sorted(map(tuple, W)), sorted(map(tuple, V[:4])), atol=1e-12)


def test_coplanar_facets_of_a_cube_are_merged():
    V = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij"), float).reshape(3, -1).T
    A, _ = hull_halfspaces(V)
    assert A.shape == (6, 3)


def test_hull_errors():
    with pytest.raises(GeometryError, match="at least 3"):
        hull_halfspaces(np.zeros((2, 2)))
    with pytest.raises(GeometryError, match="degenerate"):
        hull_halfspaces(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))


def test_box_corners_ccw_in_2d():
    c = box_corners(np.array([0.0, 0.0]), np.array([2.0, 1.0]))
    np.testing.assert_array_equal(c, [[0, 0], [2, 0], [2, 1], [0, 1]])
    assert box_corners(np.zeros(3), np.ones(3)).shape == (8, 3)
