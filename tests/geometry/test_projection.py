import numpy as np

from safe_deepc_gym.geometry.normal_form import box_rows
from safe_deepc_gym.geometry.projection import (
    box_gap_distance,
    box_point_distance,
    polytope_distance,
    project_onto,
)


def test_projection_onto_a_general_polytope():
    A = np.array([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]) / np.array([[np.sqrt(2)], [1], [1]])
    b = np.array([1.0 / np.sqrt(2), 0.0, 0.0])  # the triangle x, y >= 0, x + y <= 1
    np.testing.assert_allclose(project_onto(A, b, np.array([1.0, 1.0])), [0.5, 0.5], atol=1e-9)
    p = np.array([0.2, 0.2])
    q = project_onto(A, b, p)
    assert q is not p and np.array_equal(q, p)


def test_box_distances_in_closed_form():
    lo, hi = np.zeros(2), np.ones(2)
    assert box_point_distance(lo, hi, np.array([4.0, 5.0])) == 5.0
    np.testing.assert_array_equal(box_point_distance(lo, hi, np.array([[0.5, 0.5], [-1, 0]])),
                                  [0.0, 1.0])
    shift = np.array([4.0, 5.0])
    assert box_gap_distance(lo, hi, lo + shift, hi + shift) == 5.0
    assert box_gap_distance(lo, hi, lo + 0.5, hi + 0.5) == 0.0


def test_polytope_distance_matches_boxes():
    A = box_rows(2)
    b1 = np.array([1.0, 1.0, 0.0, 0.0])
    b2 = np.array([5.0, 6.0, -4.0, -5.0])
    assert abs(polytope_distance(A, b1, A, b2) - 5.0) < 1e-7
    assert polytope_distance(A, b1, A, b1) == 0.0
