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
def test_kkt_verdict_and_values_are_the_plain_tests(g_size):
    rng = np.random.default_rng(3)
    n, m = 5, 12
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
