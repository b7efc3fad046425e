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


def test_earliest_inside_matches_all_pairs() -> None:
    """The run-culled first point inside each box is box_contains' first point of all pairs."""
    from safe_deepc_gym.geometry.normal_form import box_contains, earliest_inside

    rng = np.random.default_rng(0)
    for _ in range(300):
        n, N, K = int(rng.integers(1, 4)), int(rng.integers(0, 90)), int(rng.integers(0, 40))
        if rng.random() < 0.5:
            Y = np.cumsum(rng.normal(size=(N, n)), axis=0)
        else:  # repeated coordinates: points on the boxes' faces
            Y = rng.integers(-3, 4, size=(N, n)).astype(float)
        c, w = 3 * rng.normal(size=(K, n)), rng.exponential(size=(K, n)) * rng.choice([0.1, 1, 5])
        lo, hi = c - w, c + w
        if N and K and rng.random() < 0.3:
            lo = Y[rng.integers(0, N, K)]
            hi = lo + rng.choice([0.0, 1.0], size=(K, n))
        if N and rng.random() < 0.2:  # NaN coordinates are in no box
            Y[rng.integers(0, N, 1 + N // 5), rng.integers(0, n)] = np.nan
        tol = float(rng.choice([-1e-12, 0.0, 1e-9]))
        got = earliest_inside(Y, lo, hi, tol, chunk=int(rng.integers(1, 20)),
                              block=int(rng.integers(1, 50)))
        want = np.full(K, -1)
        if N and K:
            inside = box_contains(Y, lo[:, None, :], hi[:, None, :], tol)
            j = inside.argmax(axis=1)
            want = np.where(inside[np.arange(K), j], j, -1)
        assert np.array_equal(got, want)
