import json

import numpy as np
import pytest

from safe_deepc_gym.data import DataFormatError, IOData, load_data, save_data


def test_save_load_roundtrip(tmp_path):
    rng = np.random.default_rng(0)
    d = IOData(rng.standard_normal((50, 2)), rng.standard_normal((50, 3)), 0.05, (0, 20),
               {"signal": "uniform", "arr": np.arange(3)})
    p = save_data(tmp_path / "d", d)
    assert p.suffix == ".npz"
    e = load_data(p)
    np.testing.assert_array_equal(e.u, d.u)
    np.testing.assert_array_equal(e.y, d.y)
    assert e.starts == (0, 20) and e.dt == 0.05 and e.metadata["arr"] == [0, 1, 2]


def test_load_errors(tmp_path):
    p = tmp_path / "bad.npz"
    p.write_bytes(b"not a zip file at all")
    with pytest.raises(DataFormatError, match="corrupted"):
        load_data(p)
    q = tmp_path / "other.npz"
    np.savez(q, a=np.zeros(3))
    with pytest.raises(DataFormatError, match="missing arrays"):
        load_data(q)
    d = IOData(np.zeros((5, 1)), np.zeros((5, 1)))
    r = save_data(tmp_path / "v.npz", d)
    z = dict(np.load(r))
    z["format_version"] = np.array(99)
    np.savez(r, **z)
    with pytest.raises(DataFormatError, match="version 99"):
        load_data(r)
    z["format_version"] = np.array(1)
    z["y"] = np.zeros((4, 1))
    np.savez(r, **z)
    with pytest.raises(DataFormatError, match="same number of rows"):
        load_data(r)
    z["y"] = np.zeros((5, 1))
    z["metadata_json"] = np.array("{broken")
    np.savez(r, **z)
    with pytest.raises(DataFormatError, match="JSON"):
        load_data(r)
    # object arrays would need pickle: refused
    z["metadata_json"] = np.array(json.dumps({}))
    z["u"] = np.array([object()] * 5, dtype=object).reshape(5, 1)
    np.savez(r, **z)
    with pytest.raises(DataFormatError):
        load_data(r)
    with pytest.raises(FileNotFoundError):
        load_data(tmp_path / "missing.npz")


def test_old_module_path_still_works():
    from safe_deepc_gym.data import io

    assert io.save_data is save_data and io.load_data is load_data
