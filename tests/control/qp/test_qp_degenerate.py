"""The dual active-set solvers on degenerate QPs, checked against Clarabel at tight tolerances."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from safe_deepc_gym.control.qp import INF, ActiveSetDenseQP, DaqpDenseQP, QpsolversQP, make_dense_qp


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


@pytest.mark.parametrize("seed", [0, 3])
def test_daqp_matches_clarabel_on_degenerate_qps(seed):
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
