"""The reduced contraction QP (11)/(12): rows, gauge and the stand-alone ContractionQP."""

import numpy as np
import pytest
from tracker_cases import DT, L1

from safe_deepc_gym.control.contraction import ContractionQP, ContractionRows, beta_chain, gauge
from safe_deepc_gym.control.deepc import predictor_from_state_space
from safe_deepc_gym.control.qp import INF
from safe_deepc_gym.geometry import Polytope

BOX = Polytope.from_bounds([-1.0, -1.0], [1.0, 1.0])
TRI = Polytope(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]]), np.array([1.0, 1.0, 1.0]))


def point_predictor(N=4):
    return predictor_from_state_space(np.eye(2), DT * np.eye(2), np.eye(2), N)


def test_rows_of_a_smaller_set_are_padded():
    pred = point_predictor()
    core = ContractionRows(pred, L1.A, L1.b, 4, rho=1.0, beta_reg=1e-3, Q=np.eye(2),
                           R=0.1 * np.eye(2))
    rows = core.set_rows(TRI.A, TRI.b, np.zeros(2))
    assert rows.C.shape == (core.n_con, core.n_var) == (4 * 4 + 4 * 4 + 1, 9)
    rhs = rows.rhs.reshape(4, 4)
    assert np.all(rhs[:, 3] == INF) and np.all(rhs[:3, :3] == TRI.b)
    np.testing.assert_array_equal(rhs[3, :3], TRI.A @ np.zeros(2))
    np.testing.assert_array_equal(rows.C[core.rows["y"]][-4:-1, -1], -rows.d)
    assert np.all(rows.C[core.rows["y"]][:-4, -1] == 0.0)
    assert 0.0 < core.obj_scale and np.allclose(core.H, core.H.T)


def test_fill_writes_the_sums_of_the_products_also_after_a_copy():
    import copy

    pred = point_predictor()
    core = ContractionRows(pred, L1.A, L1.b, 4, rho=1.0, beta_reg=1e-3, Q=np.eye(2),
                           R=0.1 * np.eye(2))
    rows = core.set_rows(TRI.A, TRI.b, np.array([0.1, -0.2]))
    rng = np.random.default_rng(0)
    for _ in range(5):
        theta = rng.normal(size=core.G_theta.shape[1])
        g, u = core.g.copy(), core.u.copy()  # the three separate sums
        g[: core.n_omega] = core.G_theta.dot(theta) + rows.g0
        u[core.rows["u"]] = core.fu_tile - core.Cu_theta.dot(theta)
        u[core.rows["y"]] = rows.rhs - rows.Cy_theta.dot(theta)
        core.fill(rows, theta, core.g, core.u)
        assert core.g.tobytes() == g.tobytes() and core.u.tobytes() == u.tobytes()
        twin = copy.deepcopy(core)
        twin.fill(rows, 2.0 * theta, twin.g, twin.u)
        core.fill(rows, 2.0 * theta, core.g, core.u)
        assert twin.g.tobytes() == core.g.tobytes() and twin.u.tobytes() == core.u.tobytes()


def test_gauge_and_beta_chain():
    pred = point_predictor()
    core = ContractionRows(pred, L1.A, L1.b, 4, rho=1.0, beta_reg=0.0, Q=np.zeros((2, 2)),
                           R=np.zeros((2, 2)))
    rows = core.set_rows(BOX.A, BOX.b, np.zeros(2))
    np.testing.assert_allclose(gauge(rows, np.array([[0.5, 0.0], [0.0, -0.25], [2, 0]])),
                               [0.5, 0.25, 2.0])
    ys = np.array([[0.4, 0.0], [0.6, 0.0], [0.2, 0.0], [0.1, 0.0]])
    b = beta_chain(rows, ys, 0.05, np.array([0.5, 0.0]))
    np.testing.assert_allclose(b, [0.6, 0.6, 0.6, 0.2, 0.1])
    assert np.all(np.diff(b) <= 0)


def test_contraction_qp_contracts_towards_the_reference():
    pred = point_predictor(N=6)
    qp = ContractionQP(pred, L1, 4, rho=1.0, Q=np.eye(2), R=0.01 * np.eye(2))
    with pytest.raises(ValueError, match="set_active"):
        qp.solve(np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="n_faces"):
        qp.set_active(Polytope.from_vertices(np.array([[0, 0], [1, 0], [1, 1], [0.5, 1.5],
                                                       [0, 1.0]])), [0.5, 0.5])
    with pytest.raises(ValueError, match="not in the safe set"):
        qp.set_active(BOX, [2.0, 0.0])
    qp.set_active(BOX, [0.5, 0.5])
    x = np.array([-0.8, -0.8])
    for _ in range(30):
        uf, sol = qp.solve(x, x)
        assert uf is not None and sol.found and not qp.outside
        assert -1e-6 <= sol.extras["beta_N"] <= 1.0 + 1e-6
        assert np.all(L1.A @ uf[0] <= L1.b + 1e-6)
        x = x + DT * uf[0]
    assert np.linalg.norm(x - 0.5) < 0.05
    qp.solve(np.array([3.0, 0.0]), np.array([3.0, 0.0]))
    assert qp.outside
