"""A small dense QP used by the exact distance computations of :mod:`safe_deepc_gym.geometry`."""

from __future__ import annotations

import numpy as np

from .._typing import FloatArray
from .errors import GeometryError


def solve_small_qp(
    P: FloatArray, q: FloatArray, G: FloatArray, h: FloatArray
) -> FloatArray:
    """Solve ``min 1/2 x'Px + q'x  s.t.  G x <= h`` with proxsuite (dense, tight tolerances).

    Raises
    ------
    GeometryError
        When the solver does not report a solution.
    """
    import proxsuite

    n = P.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, 0, G.shape[0])
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.init(P, q, None, None, G, np.full(G.shape[0], -1e20), h)
    qp.solve()
    status = qp.results.info.status
    if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        raise GeometryError(f"distance QP not solved (proxsuite status {status})")
    x = np.array(qp.results.x, dtype=np.float64)
    return _polish(P, q, G, h, x)


def _polish(
    P: FloatArray,
    q: FloatArray,
    G: FloatArray,
    h: FloatArray,
    x: FloatArray,
) -> FloatArray:
    """Refine a first-order solution by solving the KKT system of its active set exactly.

    proxsuite stops at ~1e-6 accuracy on the degenerate distance QPs; the active set it finds is
    right, so one least-squares KKT solve recovers the solution to machine precision. The polished
    point is kept only if it is feasible and its multipliers are non-negative.
    """
    n = P.shape[0]
    slack = G @ x - h
    obj = 0.5 * x @ P @ x + q @ x
    for threshold in (1e-7, 1e-6, 1e-5, 1e-4):
        active = np.flatnonzero(slack > -threshold * (1.0 + np.abs(h)))
        k = active.size
        K = np.zeros((n + k, n + k))
        K[:n, :n] = P
        K[:n, n:] = G[active].T
        K[n:, :n] = G[active]
        # Solve for the minimum-norm step from x, so that a non-unique optimum stays near x.
        rhs = np.concatenate([-(P @ x + q), h[active] - G[active] @ x])
        sol = np.linalg.lstsq(K, rhs, rcond=1e-9)[0]
        xp, lam = x + sol[:n], sol[n:]
        obj_p = 0.5 * xp @ P @ xp + q @ xp
        if np.all(G @ xp <= h + 1e-10) and np.all(lam >= -1e-9) and obj_p <= obj + 1e-12:
            return xp
    return x
