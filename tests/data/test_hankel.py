import numpy as np
import pytest

from safe_deepc_gym.data import (
    DataLengthError,
    IOData,
    hankel_blocks,
    hankel_matrix,
    mosaic_hankel,
    page_matrix,
)


def test_hankel_layout():
    w = np.arange(10.0).reshape(5, 2)
    H = hankel_matrix(w, 3)
    assert H.shape == (6, 3)
    np.testing.assert_array_equal(H[:, 0], w[0:3].ravel())
    np.testing.assert_array_equal(H[:, 2], w[2:5].ravel())
    P = page_matrix(w, 2)
    assert P.shape == (4, 2)
    np.testing.assert_array_equal(P[:, 1], w[2:4].ravel())
    M = mosaic_hankel([w, w[:2], w], 3)
    assert M.shape == (6, 6)  # the short experiment gives no column
    with pytest.raises(DataLengthError):
        hankel_matrix(w, 6)


def test_blocks_split_and_shift():
    rng = np.random.default_rng(0)
    u = rng.standard_normal((30, 2))
    y = rng.standard_normal((30, 3))
    d = IOData(u, y, 0.1)
    b0 = hankel_blocks(d, 4, 3)
    assert b0.Up.shape == (8, 24) and b0.Yf.shape == (9, 24)
    np.testing.assert_array_equal(b0.Uf[:, 0], u[4:7].ravel())
    b1 = hankel_blocks(d, 4, 3, output_shift=1)
    # column 0: u_0..u_6, y_1..y_7
    np.testing.assert_array_equal(b1.Yp[:, 0], y[1:5].ravel())
    np.testing.assert_array_equal(b1.Yf[:, 0], y[5:8].ravel())
    assert b1.n_cols == 23
