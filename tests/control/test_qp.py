"""Dense QP solvers on degenerate problems, checked against Clarabel at tight tolerances."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from safe_deepc_gym.control import ActiveSetDenseQP
from safe_deepc_gym.control.qp import INF, QpsolversQP, make_dense_qp


def degenerate_qps(seed: int, count: int):
    """Random strictly convex QPs with parallel (scaled duplicate) rows and a vertex ``x_star``
    where ~60 % of the rows are tight: the warm-started dual iteration meets linearly dependent
    candidate rows and degenerate vertices, as a safety filter pinned at a wall does."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(2, 12))
        m = int(rng.integers(n, 4 * n))
        M = rng.standard_normal((n, n))
        H = M @ M.T + 1e-2 * np.eye(n)
        C = rng.standard_normal((m, n))
        k = m // 3
        C[:k] = C[rng.integers(k, m, k)] * rng.uniform(0.5, 2.0, (k, 1))
        x_star = rng.standard_normal(n)
        up = C @ x_star + np.where(rng.random(m) < 0.6, 0.0, rng.random(m))
        lo = np.where(rng.random(m) < 0.3, up - 1.0, -INF)
        gs = [-H @ (x_star + 2.0 * rng.standard_normal(n)) for _ in range(4)]
        yield H, C, lo, up, gs


@pytest.mark.parametrize("seed", [0, 1])
def test_active_set_handles_dependent_rows_without_fallback(seed):
    warnings.filterwarnings("ignore")
    checked = 0
    for H, C, lo, up, gs in degenerate_qps(seed, 60):
        qp = ActiveSetDenseQP(H, C, lo, up, gs[0])
        for g in gs:  # warm-started sequence
            qp.update(g=g)
            s = qp.solve()
            ref = QpsolversQP(H, C, lo, up, g, solver="clarabel", tol_gap_abs=1e-12,
                              tol_gap_rel=1e-12, tol_feas=1e-12).solve()
            assert s.found and s.solver == "active_set", s.status
            assert s.primal_residual <= 1e-6
            if ref.found:
                # same optimal value; the minimiser is unique (H > 0)
                assert s.objective <= ref.objective + 1e-7 * max(1.0, abs(ref.objective))
                np.testing.assert_allclose(s.x, ref.x, atol=1e-5)
                checked += 1
        assert qp.n_fallbacks == 0
    assert checked >= 200


def test_active_set_detects_infeasible_dependent_rows():
    # x <= -1 and -x <= -1 (x >= 1): the second row depends on the first, no room: infeasible
    qp = ActiveSetDenseQP(np.eye(1), np.array([[1.0], [-1.0]]), np.full(2, -INF),
                          np.array([-1.0, -1.0]), np.zeros(1))
    s = qp.solve()
    assert qp.n_fallbacks == 1 and s.solver == "proxsuite"
    assert not s.found


@pytest.mark.parametrize("seed", [0, 3])
def test_daqp_matches_clarabel_on_degenerate_qps(seed):
    from safe_deepc_gym.control import DaqpDenseQP

    warnings.filterwarnings("ignore")
    checked = 0
    for H, C, lo, up, gs in degenerate_qps(seed, 60):
        qp = make_dense_qp(H, C, lo, up, gs[0], solver="daqp")
        assert isinstance(qp, DaqpDenseQP)
        for g in gs:
            qp.update(g=g)
            s = qp.solve()
            ref = QpsolversQP(H, C, lo, up, g, solver="clarabel", tol_gap_abs=1e-12,
                              tol_gap_rel=1e-12, tol_feas=1e-12).solve()
            assert s.found, s.status
            assert s.primal_residual <= 1e-6
            if ref.found:
                np.testing.assert_allclose(s.x, ref.x, atol=1e-5)
                checked += 1
    assert checked >= 200


def test_daqp_updates_bounds_and_matrices_and_warm_starts():
    from safe_deepc_gym.control import DaqpDenseQP

    rng = np.random.default_rng(7)
    n, m = 6, 10
    M = rng.standard_normal((n, n))
    H = M @ M.T + np.eye(n)
    C = rng.standard_normal((m, n))
    up = np.ones(m)
    qp = DaqpDenseQP(H, C, np.full(m, -INF), up)
    for k in range(5):
        g = 4.0 * rng.standard_normal(n)
        C2 = C + 0.1 * k * rng.standard_normal((m, n))
        up2 = up + 0.1 * k
        qp.update(g=g, C=C2, u=up2)
        s = qp.solve()
        ref = QpsolversQP(H, C2, np.full(m, -INF), up2, g, solver="clarabel",
                          tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12).solve()
        assert s.found and s.solver == "daqp" and s.warm_started == (k > 0)
        np.testing.assert_allclose(s.x, ref.x, atol=1e-6)
        # the multipliers satisfy stationarity (checked by the adapter, re-checked here)
        np.testing.assert_allclose(H @ s.x + g + C2.T @ s.z, 0.0, atol=1e-6)
    qp.reset_warm_start()
    s = qp.solve()
    assert s.found and not s.warm_started
    assert qp.n_fallbacks == 0


def test_daqp_infeasible_goes_to_counted_proxsuite_fallback():
    from safe_deepc_gym.control import DaqpDenseQP

    qp = DaqpDenseQP(np.eye(1), np.array([[1.0], [-1.0]]), np.full(2, -INF),
                     np.array([-1.0, -1.0]), np.zeros(1), max_iter=50)
    s = qp.solve()
    assert qp.n_fallbacks == 1 and s.solver == "proxsuite" and not s.found
    assert s.extras["active_set_fallback"]
    # feasible again: DAQP takes over
    qp.update(u=np.array([1.0, 1.0]))
    s = qp.solve()
    assert s.found and s.solver == "daqp"
    np.testing.assert_allclose(s.x, [0.0], atol=1e-12)


@pytest.mark.parametrize("kw", [{"primal_tol": 0.0}, {"stat_tol": float("nan")},
                                {"iter_limit": 0}])
def test_daqp_rejects_bad_settings(kw):
    from safe_deepc_gym.control import DaqpDenseQP
    from safe_deepc_gym.control.qp import QPError

    with pytest.raises(QPError, match=next(iter(kw))):
        DaqpDenseQP(np.eye(2), np.eye(2), -np.ones(2), np.ones(2), **kw)


def test_daqp_rejects_unknown_settings_and_solves_singular_hessian():
    from safe_deepc_gym.control import DaqpDenseQP
    from safe_deepc_gym.control.qp import QPError

    with pytest.raises(QPError, match="unknown DAQP settings"):
        DaqpDenseQP(np.eye(2), np.eye(2), -np.ones(2), np.ones(2), daqp_settings={"tol": 1.0})
    # LP-like direction (H singular) with a bounded optimum: DAQP's proximal iterations
    H = np.diag([1.0, 0.0])
    C = np.array([[0.0, 1.0], [0.0, -1.0]])
    qp = DaqpDenseQP(H, C, np.full(2, -INF), np.ones(2), np.array([1.0, 1.0]))
    s = qp.solve()
    assert s.found and s.solver == "daqp" and qp.n_fallbacks == 0
    np.testing.assert_allclose(s.x, [-1.0, -1.0], atol=1e-6)


def test_round_off_channel_adds_no_rank():
    # an output channel of pure round-off (a quadcopter's yaw that never moves) must not be
    # blown up to unit size by the RMS normalisation
    from safe_deepc_gym.control import BehavioralModel
    from safe_deepc_gym.data import IOData

    rng = np.random.default_rng(0)
    A = np.array([[1.0, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [0.1]])
    x = np.zeros(2)
    us, ys = rng.uniform(-1, 1, (120, 1)), []
    for u in us:
        ys.append(x.copy())
        x = A @ x + B @ u
    y = np.array(ys)
    y_off = np.hstack([y, 1e-17 * rng.standard_normal((120, 1))])
    ref = BehavioralModel(IOData(us, y, 0.1), 3, 4)
    m = BehavioralModel(IOData(us, y_off, 0.1), 3, 4)
    assert m.rank == ref.rank
    assert m.y_scale[2] == 1.0
