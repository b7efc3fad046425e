import numpy as np
import pytest

from safe_deepc_gym.geometry import GeometryError
from safe_deepc_gym.geometry.normal_form import box_bounds, box_rows, check_bounded, unit_rows


def test_unit_rows_scale_rows_and_rhs():
    A, b = unit_rows([[2.0, 0.0], [0.0, -3.0]], [4.0, 3.0])
    np.testing.assert_allclose(A, [[1.0, 0.0], [0.0, -1.0]])
    np.testing.assert_allclose(b, [2.0, 1.0])


@pytest.mark.parametrize("A, b, pattern", [
    ([[1.0, 0.0]], [1.0, 2.0], "rows but b has"),
    ([[0.0, 0.0]], [1.0], "are zero"),
    ([[np.inf, 0.0]], [1.0], "non-finite"),
    ([1.0, 0.0], [1.0], "2-D array"),
])
def test_unit_rows_errors(A, b, pattern):
    with pytest.raises(GeometryError, match=pattern):
        unit_rows(A, b)


def test_box_bounds_recognises_permuted_rows():
    A = box_rows(2)[[3, 0, 2, 1]]
    b = np.array([1.0, 2.0, 3.0, 4.0])  # -y <= 1, x <= 2, -x <= 3, y <= 4
    lo, hi = box_bounds(A, b)
    np.testing.assert_array_equal(lo, [-3.0, -1.0])
    np.testing.assert_array_equal(hi, [2.0, 4.0])
    assert box_bounds(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.6, -0.8]]), b) is None


def test_check_bounded():
    check_bounded(box_rows(3))
    with pytest.raises(GeometryError, match="span fewer"):
        check_bounded(np.array([[1.0, 0.0], [-1.0, 0.0]]))
    with pytest.raises(GeometryError, match="unbounded"):
        check_bounded(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]))
