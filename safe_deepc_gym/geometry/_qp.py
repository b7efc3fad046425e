"""A small dense QP used by the exact distance computations of :mod:`safe_deepc_gym.geometry`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .polytope import GeometryError


def solve_small_qp(
    P: NDArray[np.float64], q: NDArray[np.float64], G: NDArray[np.float64], h: NDArray[np.float64]
) -> NDArray[np.float64]:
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
    return np.array(qp.results.x, dtype=np.float64)
