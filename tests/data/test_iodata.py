import numpy as np
import pytest

from safe_deepc_gym.data import IOData, hankel_blocks


def test_mosaic_iodata_and_episodes():
    a = IOData(np.ones((10, 1)), np.zeros((10, 2)), 0.1)
    b = IOData(2 * np.ones((7, 1)), np.ones((7, 2)), 0.1)
    c = IOData.concatenate([a, b])
    assert c.starts == (0, 10) and c.lengths == (10, 7) and c.n_experiments == 2
    assert [e.T for e in c.episodes] == [10, 7]
    blk = hankel_blocks(c, 2, 2)
    assert blk.n_cols == (10 - 3) + (7 - 3)
    # no column straddles the experiments
    assert set(np.unique(blk.Up)) == {1.0, 2.0}
    assert not np.any((blk.Up[0] == 1.0) & (blk.Uf[-1] == 2.0))


def test_iodata_validation():
    with pytest.raises(ValueError, match="same number of samples"):
        IOData(np.zeros((3, 1)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="non-finite"):
        IOData(np.array([[np.nan]]), np.zeros((1, 1)))
    with pytest.raises(ValueError, match="starts"):
        IOData(np.zeros((3, 1)), np.zeros((3, 1)), starts=(0, 5))
    d = IOData(np.zeros((3, 1)), np.zeros((3, 1)))
    with pytest.raises(AttributeError):
        d.u = np.ones((3, 1))  # frozen
    assert d.u.dtype == np.float64 and not d.u.flags.writeable
