"""The certified solvers: updates, warm starts, settings and the counted ProxQP fallback."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.control.qp import INF, ActiveSetDenseQP, DaqpDenseQP, QPError, QpsolversQP


def test_active_set_detects_infeasible_dependent_rows():
    # x <= -1 and -x <= -1 (x >= 1): the second row depends on the first, no room: infeasible
    qp = ActiveSetDenseQP(np.eye(1), np.array([[1.0], [-1.0]]), np.full(2, -INF),
                          np.array([-1.0, -1.0]), np.zeros(1))
    s = qp.solve()
    assert qp.n_fallbacks == 1 and s.solver == "proxsuite"
    assert not s.found


def test_daqp_updates_bounds_and_matrices_and_warm_starts():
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
    with pytest.raises(QPError, match=next(iter(kw))):
        DaqpDenseQP(np.eye(2), np.eye(2), -np.ones(2), np.ones(2), **kw)


def test_daqp_rejects_unknown_settings_and_solves_singular_hessian():
    with pytest.raises(QPError, match="unknown DAQP settings"):
        DaqpDenseQP(np.eye(2), np.eye(2), -np.ones(2), np.ones(2), daqp_settings={"tol": 1.0})
    # LP-like direction (H singular) with a bounded optimum: DAQP's proximal iterations
    H = np.diag([1.0, 0.0])
    C = np.array([[0.0, 1.0], [0.0, -1.0]])
    qp = DaqpDenseQP(H, C, np.full(2, -INF), np.ones(2), np.array([1.0, 1.0]))
    s = qp.solve()
    assert s.found and s.solver == "daqp" and qp.n_fallbacks == 0
    np.testing.assert_allclose(s.x, [-1.0, -1.0], atol=1e-6)


@pytest.mark.parametrize("cls", [ActiveSetDenseQP, DaqpDenseQP])
def test_fallback_is_one_counted_mechanism_with_lazy_updates(cls):
    # min 1/2 |x|^2 - 4 x_0 s.t. x <= 1: the upper bound of row 0 is active at x = (1, 0)
    qp = cls(np.eye(2), np.eye(2), np.full(2, -INF), np.ones(2), np.array([-4.0, 0.0]))
    s = qp.solve()
    assert s.found and s.solver == cls.solver_name and qp.n_fallbacks == 0
    np.testing.assert_allclose(s.x, [1.0, 0.0], atol=1e-9)
    assert not s.extras.get("active_set_fallback", False)
    # 1 <= x_0 <= -1: infeasible; the fallback receives the new bounds only now
    qp.update(l=np.array([1.0, -INF]), u=np.array([-1.0, 1.0]))
    s = qp.solve()
    assert not s.found and s.solver == "proxsuite" and s.extras["active_set_fallback"]
    assert qp.n_fallbacks == qp.fallback.n_calls == 1
    np.testing.assert_array_equal(qp.fallback.solver.u, [-1.0, 1.0])
    # feasible again: the backend takes over, the fallback is not touched (still stale)
    qp.update(l=np.full(2, -INF), u=np.ones(2))
    s = qp.solve()
    assert s.found and s.solver == cls.solver_name and qp.n_fallbacks == 1
    np.testing.assert_array_equal(qp.fallback.solver.u, [-1.0, 1.0])
    qp.reset_warm_start()
    s = qp.solve()
    assert s.found and not s.warm_started


def test_active_set_property_reports_the_warm_start_rows():
    qp = ActiveSetDenseQP(np.eye(2), np.eye(2), np.full(2, -INF), np.ones(2),
                          np.array([-4.0, 0.0]))
    assert qp.active_set == ()
    assert qp.solve().found
    assert qp.active_set == (0,)  # upper bound of row 0
    qp.shift_warm_start(np.array([1, 0]))
    assert qp.active_set == (1,)
    qp.reset_warm_start()
    assert qp.active_set == ()


def test_daqp_confirms_infeasibility_by_a_cold_solve_not_proxqp():
    # feasible first (warm start), then x <= -1 and x >= 1: infeasible
    C, lo = np.array([[1.0], [-1.0]]), np.full(2, -INF)
    for confirm in (False, True):
        qp = DaqpDenseQP(np.eye(1), C, lo, np.array([1.0, 1.0]), np.ones(1),
                         confirm_infeasible=confirm)
        assert qp.solve().found
        qp.update(u=np.array([-1.0, -1.0]))
        s = qp.solve()
        assert not s.found
        if confirm:  # one cold DAQP solve confirms: no ProxQP
            assert s.status == "primal_infeasible" and s.solver == "daqp"
            assert qp.n_fallbacks == 0 and qp.n_verdicts == 1 and qp.n_cold_confirmations == 1
        else:
            assert qp.n_fallbacks == 1 and s.solver == "proxsuite"
        qp.update(u=np.array([1.0, 1.0]))  # feasible again: solved by DAQP
        assert qp.solve().found


def test_daqp_limits_without_budget_go_to_proxqp_with_budget_are_final():
    rng = np.random.default_rng(3)
    n, m = 8, 20
    C = rng.standard_normal((m, n))
    args = (np.eye(n), C, np.full(m, -INF), np.full(m, 0.1), 10.0 * rng.standard_normal(n))
    free = DaqpDenseQP(*args, iter_limit=1)
    s = free.solve()
    assert s.found and free.n_fallbacks == 1  # ProxQP finished the solve
    capped = DaqpDenseQP(*args, iter_limit=1, time_limit=1.0)
    s = capped.solve()
    assert s.status == "max_iter" and s.extras["over_budget"] and s.x is None
    assert capped.n_fallbacks == 0 and capped.n_over_budget == 1
    with pytest.raises(QPError, match="time budget"):
        DaqpDenseQP(*args, time_limit=-1.0)
