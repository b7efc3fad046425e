import json

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.data import (
    DataFormatError,
    DataLengthError,
    ExcitationError,
    InputSampler,
    IOData,
    LagError,
    check_data,
    check_lag,
    check_length,
    check_persistency_of_excitation,
    collect_data,
    estimate_order,
    excitation_signal,
    hankel_blocks,
    hankel_matrix,
    load_data,
    mosaic_hankel,
    page_matrix,
    required_length,
    save_data,
)
from safe_deepc_gym.geometry import Polytope

L1 = Polytope(np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]), np.ones(4))


def lti(A, B, C, D, us, x0=None):
    x = np.zeros(A.shape[0]) if x0 is None else np.array(x0, float)
    ys = []
    for u in us:
        ys.append(C @ x + D @ u)
        x = A @ x + B @ u
    return np.array(ys)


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


def test_length_condition_and_pe():
    assert required_length(2, 20, 10, 2) == 3 * 32 - 1
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 1, (95, 2))
    d = IOData(u, np.cumsum(u, 0))
    with pytest.raises(DataLengthError, match=r"T >= \(n_u\+1\)\(T_ini\+N\+n_x\)-1 = 95"):
        check_length(IOData(u[:94], np.cumsum(u[:94], 0)), 20, 10, 2)
    check_data(d, 20, 10, 2)
    # constant input: not persistently exciting
    bad = IOData(np.ones((200, 2)), np.zeros((200, 2)))
    with pytest.raises(ExcitationError, match="rank H_L"):
        check_persistency_of_excitation(bad, 10)
    assert issubclass(ExcitationError, ValueError)


def test_lag_detection_and_order_estimate():
    # 3-state chain observed through one output: lag 3
    A = np.array([[0.9, 1, 0], [0, 0.8, 1], [0, 0, 0.7]])
    B = np.array([[0.0], [0.0], [1.0]])
    C = np.array([[1.0, 0, 0]])
    D = np.zeros((1, 1))
    u = np.random.default_rng(2).uniform(-1, 1, (300, 1))
    d = IOData(u, lti(A, B, C, D, u))
    assert estimate_order(d, 8) == 3
    assert check_lag(hankel_blocks(d, 3, 5)) is True
    with pytest.raises(LagError, match="below the lag"):
        check_lag(hankel_blocks(d, 1, 5))
    noise = 1e-3 * np.random.default_rng(3).standard_normal((300, 1))
    noisy = IOData(u, lti(A, B, C, D, u) + noise)
    assert check_lag(hankel_blocks(noisy, 1, 5)) is False  # cannot tell on noisy data


def test_signals_inside_U():
    rng = np.random.default_rng(0)
    for sig in ("uniform", "prbs", "multisine"):
        u = excitation_signal(L1, 500, sig, seed=rng.integers(1 << 30))
        assert u.shape == (500, 2)
        assert np.all(L1.contains(u, 1e-9))
        check_persistency_of_excitation(u, 10)
    s = InputSampler(L1.A, L1.b)
    np.testing.assert_allclose(s.center, 0, atol=1e-9)
    out = s.pull_inside(np.array([3.0, 0.0]))
    assert L1.contains(out) and out[0] > 0.99


class _PointEnv(gym.Env):
    """Tiny duck-typed env: x+ = x + dt u, ends when |x| leaves a box."""

    def __init__(self, limit=np.inf):
        self.action_space = gym.spaces.Box(-1, 1, (2,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.input_set = L1
        self.output_indices = (0, 1)
        self.dt = 0.1
        self.limit = limit

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = np.zeros(2)
        return self.x.copy(), {"output": self.x.copy()}

    def step(self, u):
        self.x = self.x + self.dt * np.asarray(u, float)
        term = bool(np.any(np.abs(self.x) > self.limit))
        return self.x.copy(), 0.0, term, False, {"output": self.x.copy()}


def test_collect_data_open_loop_alignment():
    env = _PointEnv()
    d = collect_data(env, 120, signal="uniform", seed=3)
    assert d.u.shape == (120, 2) and d.y.shape == (120, 2) and d.dt == 0.1
    assert np.all(L1.contains(d.u, 1e-6))
    np.testing.assert_allclose(d.y[1:], d.y[:-1] + 0.1 * d.u[:-1], atol=1e-12)
    assert d.metadata["output_indices"] == [0, 1]
    d2 = collect_data(_PointEnv(), 120, signal="uniform", seed=3)
    np.testing.assert_array_equal(d.u, d2.u)


def test_collect_data_terminations_split_experiments():
    env = _PointEnv(limit=0.3)
    d = collect_data(env, 200, signal="prbs", seed=0, prbs_hold=20, episodes=2)
    assert d.n_experiments > 2 and d.T == 400
    assert d.metadata["terminations"] == d.n_experiments - 2
    for u, y in d.segments():
        np.testing.assert_allclose(y[1:], y[:-1] + 0.1 * u[:-1], atol=1e-12)


def test_collect_closed_loop_records_applied_input():
    env = _PointEnv()
    d = collect_data(env, 100, seed=1, pre_controller=lambda y: -5.0 * y, dither=0.5)
    assert d.metadata["closed_loop"]
    assert np.all(L1.contains(d.u, 1e-6))
    np.testing.assert_allclose(d.y[1:], d.y[:-1] + 0.1 * d.u[:-1], atol=1e-6)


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
