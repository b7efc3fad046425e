"""Solver regressions met by the tracker (ProxQP cold first solve, NaN warm start, active set)."""

import numpy as np

from safe_deepc_gym.control import PersistentDenseQP, QpsolversQP
from safe_deepc_gym.control.qp import INF


def test_proxsuite_first_solve_cold_regression():
    rng = np.random.default_rng(0)
    n, m = 6, 9
    M = rng.standard_normal((n, n))
    H = M @ M.T + np.eye(n)
    C = rng.standard_normal((m, n))
    g = rng.standard_normal(n)
    qp = PersistentDenseQP(H, C, np.full(m, -INF), np.ones(m), g)
    s1 = qp.solve()
    assert s1.found and not s1.warm_started and np.all(np.isfinite(s1.x))
    ref = QpsolversQP(H, C, np.full(m, -INF), np.ones(m), g, solver="clarabel").solve()
    np.testing.assert_allclose(s1.x, ref.x, atol=1e-5)
    qp.update(g=1.1 * g)
    s2 = qp.solve()
    assert s2.found and s2.warm_started and s2.primal_residual < 1e-6


def test_proxsuite_nan_warm_start_is_resolved_cold(monkeypatch):
    rng = np.random.default_rng(1)
    n, m = 4, 6
    H = np.eye(n)
    C = rng.standard_normal((m, n))
    qp = PersistentDenseQP(H, C, np.full(m, -INF), np.ones(m), rng.standard_normal(n))
    assert qp.solve().found
    orig = qp._run

    def poisoned(warm):
        orig(warm)
        if warm:
            qp._qp.results.x[:] = np.nan

    monkeypatch.setattr(qp, "_run", poisoned)
    s = qp.solve()
    assert s.found and not s.warm_started and qp.n_cold_resolves == 1

def test_active_set_qp_matches_clarabel_and_warm_starts():
    from safe_deepc_gym.control import ActiveSetDenseQP

    rng = np.random.default_rng(4)
    n, m = 8, 14
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    C = rng.standard_normal((m, n))
    lo = np.where(rng.random(m) < 0.3, -1.0, -INF)
    up = np.ones(m)
    qp = ActiveSetDenseQP(H, C, lo, up, rng.standard_normal(n))
    for k in range(6):
        g = 3.0 * rng.standard_normal(n)
        qp.update(g=g)
        s = qp.solve()
        ref = QpsolversQP(H, C, lo, up, g, solver="clarabel", tol_gap_abs=1e-12,
                          tol_gap_rel=1e-12, tol_feas=1e-12).solve()
        assert s.found and s.solver == "active_set", s.status
        np.testing.assert_allclose(s.x, ref.x, atol=1e-6)
        assert s.primal_residual <= 1e-6
        if k:
            assert s.warm_started or not qp.active_set
    assert qp.n_fallbacks == 0
    qp.shift_warm_start(np.arange(m)[::-1])
    assert qp.solve().found


def test_active_set_qp_falls_back_to_proxsuite_on_singular_hessian():
    from safe_deepc_gym.control import ActiveSetDenseQP

    H = np.diag([1.0, 0.0])  # LP-like direction: not strictly convex
    C = np.array([[0.0, 1.0], [0.0, -1.0]])
    qp = ActiveSetDenseQP(H, C, np.full(2, -INF), np.ones(2), np.array([1.0, 1.0]))
    s = qp.solve()
    assert s.found and s.solver == "proxsuite" and qp.n_fallbacks == 1
    np.testing.assert_allclose(s.x, [-1.0, -1.0], atol=1e-5)
