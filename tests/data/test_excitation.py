import numpy as np
import pytest

from safe_deepc_gym.data import (
    DataLengthError,
    ExcitationError,
    IOData,
    LagError,
    check_data,
    check_lag,
    check_length,
    check_persistency_of_excitation,
    estimate_order,
    hankel_blocks,
    required_length,
)


def lti(A, B, C, D, us, x0=None):
    x = np.zeros(A.shape[0]) if x0 is None else np.array(x0, float)
    ys = []
    for u in us:
        ys.append(C @ x + D @ u)
        x = A @ x + B @ u
    return np.array(ys)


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
