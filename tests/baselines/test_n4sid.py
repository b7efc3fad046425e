"""Tests of the PO-MOESP subspace identification (safe_deepc_gym.baselines.n4sid)."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.baselines import IdentificationError, StateSpaceModel, n4sid


def _random_system(seed: int = 0) -> StateSpaceModel:
    rng = np.random.default_rng(seed)
    A = np.array([[0.9, 0.2, 0.0], [-0.2, 0.9, 0.0], [0.0, 0.0, 0.5]])
    return StateSpaceModel(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2)))


def test_n4sid_recovers_markov_parameters_and_eigenvalues() -> None:
    true = _random_system()
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 1, size=(300, 2))
    y, _ = true.simulate(u, rng.normal(size=3))
    model = n4sid(u, y)
    assert model.n_x == 3
    np.testing.assert_allclose(
        np.sort_complex(model.eigenvalues()), np.sort_complex(true.eigenvalues()), atol=1e-8
    )
    np.testing.assert_allclose(model.markov_parameters(12), true.markov_parameters(12),
                               atol=1e-8)


def test_n4sid_with_feedthrough_and_state_estimate() -> None:
    rng = np.random.default_rng(2)
    true = StateSpaceModel(np.array([[0.7]]), np.array([[1.0, 0.5]]), np.array([[2.0]]),
                           np.array([[0.3, -0.1]]))
    u = rng.normal(size=(120, 2))
    y, x = true.simulate(u, [1.0])
    model = n4sid(u, y, block_rows=4)
    np.testing.assert_allclose(model.markov_parameters(6), true.markov_parameters(6), atol=1e-8)
    # the estimated state reproduces the future outputs
    xe = model.estimate_state(u[:10], y[:10])
    y_next, _ = model.simulate(u[10:20], xe)
    np.testing.assert_allclose(y_next, y[10:20], atol=1e-8)


def test_n4sid_point_robot_multi_experiment_iodata() -> None:
    from safe_deepc_gym.data import IOData

    rng = np.random.default_rng(3)
    us, ys, starts = [], [], []
    for e in range(3):
        u = rng.uniform(-0.5, 0.5, size=(60, 2))
        x = rng.uniform(0, 1, size=2)
        yy = []
        for ut in u:
            yy.append(x.copy())
            x = x + 0.1 * ut
        starts.append(60 * e)
        us.append(u)
        ys.append(np.array(yy))
    data = IOData(np.vstack(us), np.vstack(ys), dt=0.1, starts=tuple(starts))
    model = n4sid(data, feedthrough=False)
    assert model.n_x == 2
    np.testing.assert_allclose(model.eigenvalues().real, [1.0, 1.0], atol=1e-8)
    np.testing.assert_allclose(model.markov_parameters(3)[1:], [0.1 * np.eye(2)] * 2,
                               atol=1e-10)
    xe = model.estimate_current_state(us[0][:3], ys[0][:4])
    np.testing.assert_allclose(model.C @ xe, ys[0][3], atol=1e-10)


def test_n4sid_errors() -> None:
    with pytest.raises(IdentificationError, match="block_rows"):
        n4sid(np.zeros((10, 1)), np.zeros((10, 1)), block_rows=8)
    with pytest.raises(IdentificationError, match="order"):
        n4sid(np.random.default_rng(0).normal(size=(50, 1)), np.zeros((50, 1)), order=40,
              block_rows=5)
