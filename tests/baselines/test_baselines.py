"""Tests of the Sec. 6.2 baselines: N4SID, the MILP path, model MPC and the contraction QP."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.control.baselines import (
    ContractionQP,
    IdentificationError,
    MIPPathError,
    ModelMPC,
    StateSpaceModel,
    n4sid,
    plan_mip_path,
    predictor_from_state_space,
    timed_reference,
)
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import get_scene

DIAMOND = Polytope(np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]), np.ones(4))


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


def test_mip_path_waypoints_avoid_inflated_obstacles() -> None:
    sc = get_scene("two_obstacles")
    path = plan_mip_path(sc, K=34)
    P = path.points
    np.testing.assert_allclose(P[0], sc.start)
    assert sc.target.contains(P[-1], tol=1e-7)
    assert np.all(np.abs(np.diff(P, axis=0)).sum(axis=1) <= 0.1 + 1e-7)
    assert np.all(sc.workspace.contains(P, tol=1e-7))
    assert path.waypoint_clearance(sc).min() >= sc.d_min - 1e-7
    assert path.n_binaries == 34 * 8


def test_mip_path_infeasible_raises() -> None:
    with pytest.raises(MIPPathError, match="raise K"):
        plan_mip_path("two_obstacles", K=5)
    with pytest.raises(MIPPathError, match="objective"):
        plan_mip_path("two_obstacles", objective="fast")  # type: ignore[arg-type]


def test_timed_reference_spacing() -> None:
    r = timed_reference([[0.0, 0.0], [1.0, 0.0], [1.0, 0.55]], 0.1)
    steps = np.abs(np.diff(r, axis=0)).sum(axis=1)
    assert np.all(steps <= 0.1 + 1e-12)
    np.testing.assert_allclose(r[-1], [1.0, 0.55])
    assert r.shape[0] == 17


def test_model_mpc_point_robot_reaches_reference() -> None:
    dt = 0.1
    goal = np.array([0.8, 0.3])
    ref = timed_reference([[0.0, 0.0], goal], dt)
    mpc = ModelMPC(np.eye(2), dt * np.eye(2), np.eye(2), ref, N=10, Q=np.diag([30.0, 30.0]),
                   R=np.diag([0.5, 0.5]), input_set=DIAMOND)
    y = np.zeros(2)
    mpc.reset(y)
    for _ in range(40):
        u = mpc.control(y)
        assert abs(u).sum() <= 1.0 + 1e-6
        y = y + dt * u
        mpc.observe(u)
    np.testing.assert_allclose(y, goal, atol=1e-3)
    assert mpc.n_fallbacks == 0


def test_contraction_qp_keeps_predictions_in_set() -> None:
    pred = predictor_from_state_space(np.eye(2), 0.1 * np.eye(2), np.eye(2), 8)
    box = Polytope.from_bounds([0.0, 0.0], [1.0, 0.5])
    qp = ContractionQP(pred, DIAMOND, n_faces=4, Q=np.eye(2), R=0.01 * np.eye(2))
    y_r = np.array([0.9, 0.4])
    qp.set_active(box, y_r)
    y = np.array([0.1, 0.1])
    for _ in range(60):
        uf, sol = qp.solve(y, y)
        assert uf is not None and sol.found
        assert -1e-7 <= sol.extras["beta_N"] <= 1 + 1e-7
        traj = y + 0.1 * np.cumsum(uf, axis=0)
        assert np.all(box.contains(traj, tol=1e-6))
        y = y + 0.1 * uf[0]
    assert np.linalg.norm(y - y_r) < 1e-2
