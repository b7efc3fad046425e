"""The certified solvers' KKT check: its verdict is the one of the plain test on every input."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.control.qp import INF, DaqpDenseQP


def plain_kkt(qp: DaqpDenseQP, x: np.ndarray, z: np.ndarray, primal_tol: float,
              stat_tol: float, gap: bool) -> tuple[float, float] | None:
    """The test as written in the module docstring (every norm formed, NaN fails)."""
    cx = qp.C @ x
    su, sl = qp.u - cx, cx - qp.l
    res = max(0.0, -min(float(su.min()), float(sl.min())))
    g_scale = max(1.0, float(np.abs(qp.g).max()))
    stat = float(np.abs(qp.H @ x + qp.g + z @ qp.C).max()) / g_scale
    if not (res <= primal_tol and stat <= stat_tol):
        return None
    if gap:
        zp = np.maximum(z, 0.0)
        dgap = float(zp @ su - (z - zp) @ sl)
        if not dgap <= stat_tol * g_scale * max(1.0, float(np.abs(x).max())):
            return None
    return res, 0.5 * float(x @ (qp.H @ x)) + float(qp.g @ x)


@pytest.mark.parametrize("g_size", [0.1, 30.0])  # max(1, ||g||) = 1 and > 1
@pytest.mark.parametrize("m", [12, 30])  # few rows with a lower bound (a loop) and many (a ufunc)
def test_kkt_verdict_and_values_are_the_plain_tests(g_size, m):
    rng = np.random.default_rng(3)
    n = 5
    M = rng.standard_normal((n, n))
    H = M @ M.T + np.eye(n)
    C = rng.standard_normal((m, n))
    lo = np.where(rng.random(m) < 0.5, -INF, -0.3)
    qp = DaqpDenseQP(H, C, lo, np.full(m, 0.3), g_size * rng.standard_normal(n))
    s = qp.solve()
    assert s.found and s.solver == "daqp" and s.z is not None
    x0, z0 = s.x, s.z
    tol = 1e-7
    verdicts = set()
    for k in range(400):
        x, z = x0.copy(), z0.copy()
        scale = tol * 10.0 ** rng.uniform(-3, 3)  # around both tolerances
        x += scale * rng.standard_normal(n) * (rng.random() < 0.7)
        z += scale * rng.standard_normal(m) * (rng.random() < 0.7)
        if k % 3 == 0:
            z = np.abs(z)  # no lower-bound multiplier (the gap without the lower slacks)
        if k % 50 == 0:
            x *= 10.0  # ||x||_inf > 1 scales the gap's bound
        if k % 97 == 0:
            (x if k % 2 else z)[k % n] = np.nan
        for gap in (True, False):
            for ptol in (tol, 1e-3):
                got = qp._kkt_check(x, z, ptol, tol, gap=gap)
                want = plain_kkt(qp, x, z, ptol, tol, gap)
                assert got == want  # the same verdict and the same floats
                verdicts.add(got is None)
    assert verdicts == {True, False}


def test_kkt_stationarity_at_the_tolerance():
    # r = H x + g + C^T z with ||r||_inf just above / below stat_tol but ||r||_2 above it:
    # the sum of squares cannot decide, the infinity norm does
    qp = DaqpDenseQP(np.eye(3), np.zeros((1, 3)), np.full(1, -INF), np.full(1, INF),
                     np.zeros(3))
    z = np.zeros(1)
    for v, ok in ((0.99e-7, True), (1.01e-7, False)):
        x = np.full(3, v)
        assert (qp._kkt_check(x, z, 1e-7, 1e-7, gap=True) is not None) == ok
        assert (plain_kkt(qp, x, z, 1e-7, 1e-7, True) is not None) == ok


def test_kkt_gap_with_a_nan_lower_bound_fails_as_the_plain_test():
    # x = 0.5 inside the box, z = 0: only the NaN in C x - l fails the gap (0 NaN = NaN)
    qp = DaqpDenseQP(np.eye(2), np.eye(2), np.full(2, -1.0), np.full(2, 1.0), np.full(2, -0.5))
    s = qp.solve()
    assert s.found and s.z is not None and not s.z.any()
    assert qp._kkt_check(s.x, s.z, 1e-7, 1e-7, gap=True) is not None
    qp.update(l=np.array([np.nan, -1.0]))  # update does not reject it: the check must
    assert qp._kkt_check(s.x, s.z, 1e-7, 1e-7, gap=True) is None
    assert plain_kkt(qp, s.x, s.z, 1e-7, 1e-7, True) is None


@pytest.mark.parametrize("bad", ["u", "l", "x"])
def test_kkt_primal_residual_with_nans_and_infs_is_the_plain_tests(bad):
    # the residual's argmins: the plain test's values and verdicts with a NaN or an infinity
    # in u, l or x (Python's min keeps min(u - C x) over a NaN of C x - l)
    rng = np.random.default_rng(5)
    n, m = 4, 9
    M = rng.standard_normal((n, n))
    C = rng.standard_normal((m, n))
    qp = DaqpDenseQP(M @ M.T + np.eye(n), C, np.full(m, -0.4), np.full(m, 0.4),
                     rng.standard_normal(n))
    s = qp.solve()
    assert s.found and s.z is not None
    for k in range(60):
        x, z = s.x.copy(), s.z.copy()
        u, lo = np.full(m, 0.4), np.full(m, -0.4)
        v = (np.nan, np.inf, -np.inf)[k % 3]
        if bad == "x":
            x[k % n] = v
        else:
            (u if bad == "u" else lo)[k % m] = v
        x += 1e-4 * rng.standard_normal(n) * (k % 2)  # a primal violation or none
        qp.update(l=lo, u=u)
        for ptol in (1e-7, 1e-2):
            for gap in (True, False):
                assert qp._kkt_check(x, z, ptol, 1e-7, gap=gap) == plain_kkt(qp, x, z, ptol,
                                                                             1e-7, gap)


def test_update_vectors_and_the_objective_opt_out():
    # update_vectors(g, u) = update(g=g, u=u) (u clipped, a copy); without the objective the
    # same solution, residual and verdict, objective nan
    rng = np.random.default_rng(2)
    n, m = 4, 7
    M = rng.standard_normal((n, n))
    H, C = M @ M.T + np.eye(n), rng.standard_normal((m, n))
    a, b = (DaqpDenseQP(H, C, np.full(m, -INF), np.full(m, 1.0)) for _ in range(2))
    b.compute_objective = False
    for _ in range(5):
        g, u = rng.standard_normal(n), rng.uniform(0.1, 1.0, m)
        u[0] = 1e30  # clipped to INF
        a.update(g=g, u=u)
        b.update_vectors(g, u)
        assert b.g is g and b.u is not u and b.u[0] == INF and np.array_equal(a.u, b.u)
        sa, sb = a.solve(), b.solve()
        assert sa.found and sb.found and sa.x is not None and sb.x is not None
        assert sa.x.tobytes() == sb.x.tobytes() and sa.primal_residual == sb.primal_residual
        assert np.isfinite(sa.objective) and np.isnan(sb.objective)
    assert a.n_fallbacks == b.n_fallbacks == 0
