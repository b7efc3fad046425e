"""Algorithm 1: bisection on ``alpha`` over the convex feasibility problem ``Pi(alpha)``.

Problem (8) maximises ``alpha`` subject to the Lemma 4.1 system (7); for a fixed ``alpha`` the
set ``Pi(alpha)`` of its multipliers is convex, so Algorithm 1 bisects ``[0, 1]`` and keeps
``alpha_lower`` feasible. After ``ceil(log2(1/eps))`` steps ``alpha* - alpha_hat* <= eps``
(Proposition 4.2).

``Pi(alpha)`` is checked either through the distance QP (``feasibility="distance"``, default) or
by solving the Lemma 4.1 SOCP itself with Clarabel (``feasibility="socp"``). The two agree: per
obstacle, (7) is the Lagrange dual of the distance problem (see :mod:`.lemma41`), so
``Pi(alpha)`` is non-empty iff every distance is ``>= d_min``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry.sets import homothety_offsets
from ._errors import PlanningError
from .scene_geometry import SceneGeometry, check_samples

__all__ = ["alpha_bisection", "lemma41_values_socp", "pi_nonempty"]


def pi_nonempty(
    geom: SceneGeometry,
    y_s: FloatArray,
    alpha: float,
    feasibility: Literal["distance", "socp"] = "distance",
) -> bool:
    """Return whether ``Pi(alpha)`` (the Lemma 4.1 system, all obstacles) is non-empty.

    Parameters
    ----------
    geom : SceneGeometry
        The scene's arrays (``d_safe`` is the bound of (7)).
    y_s : (n,) array
        Center of the homothety.
    alpha : float
        Its scale.
    feasibility : {"distance", "socp"}
        Decide through the distance QP (the primal) or the SOCP (7) itself.
    """
    if geom.n_obs == 0:
        return True
    if feasibility == "distance":
        return bool(np.all(geom.set_distances(y_s, alpha) >= geom.d_safe))
    if feasibility == "socp":
        return bool(np.all(lemma41_values_socp(geom, y_s, alpha) >= geom.d_safe))
    raise PlanningError(f"feasibility must be 'distance' or 'socp', got {feasibility!r}")


def lemma41_values_socp(geom: SceneGeometry, y_s: FloatArray, alpha: float) -> FloatArray:
    """Solve ``max -o_i^T mu_i - h^T lambda_i`` over the Lemma 4.1 constraints with Clarabel.

    One block per obstacle in a single SOCP; the optimal values are the distances.
    """
    import clarabel
    from scipy import sparse

    F = geom.ws.A
    mF, n = F.shape
    h = homothety_offsets(F, geom.ws.b, y_s, alpha)
    blocks_A = []
    q_parts = []
    sizes = []
    for o in geom.scene.obstacles:
        mO = o.n_constraints
        nv = mF + mO + n
        sizes.append(nv)
        q_parts.append(np.concatenate([h, o.b, np.zeros(n)]))
        I_n = np.eye(n)
        eq = np.block([[np.zeros((n, mF)), o.A.T, -I_n], [F.T, np.zeros((n, mO)), I_n]])  # = 0
        nn = -np.eye(mF + mO, nv)  # -lambda, -mu <= 0
        soc = np.zeros((n + 1, nv))
        soc[1:, mF + mO :] = -I_n
        blocks_A.append((eq, nn, soc))
    total = sum(sizes)
    rows_eq, rows_nn, rows_soc = [], [], []
    off = 0
    for (eq, nn, soc), nv in zip(blocks_A, sizes, strict=True):
        pad = (off, total - off - nv)
        rows_eq.append(np.pad(eq, ((0, 0), pad)))
        rows_nn.append(np.pad(nn, ((0, 0), pad)))
        rows_soc.append(np.pad(soc, ((0, 0), pad)))
        off += nv
    A = np.vstack(rows_eq + rows_nn + rows_soc)
    b = np.concatenate(
        [np.zeros(sum(r.shape[0] for r in rows_eq)), np.zeros(sum(r.shape[0] for r in rows_nn))]
        + [np.r_[1.0, np.zeros(n)] for _ in rows_soc]
    )
    cones = [
        clarabel.ZeroConeT(sum(r.shape[0] for r in rows_eq)),
        clarabel.NonnegativeConeT(sum(r.shape[0] for r in rows_nn)),
    ] + [clarabel.SecondOrderConeT(n + 1) for _ in rows_soc]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = 1e-10
    settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((total, total)),
        np.concatenate(q_parts),
        sparse.csc_matrix(A),
        b,
        cones,
        settings,
    )
    sol = solver.solve()
    x = np.array(sol.x)
    vals = []
    off = 0
    for qv, nv in zip(q_parts, sizes, strict=True):
        vals.append(-float(qv @ x[off : off + nv]))
        off += nv
    return np.array(vals)


def alpha_bisection(
    geom: SceneGeometry,
    y_s: ArrayLike,
    eps: float = 1e-3,
    feasibility: Literal["distance", "socp"] = "distance",
) -> float:
    """Algorithm 1: bisection on ``alpha`` with the ``Pi(alpha)`` feasibility check.

    Parameters
    ----------
    geom : SceneGeometry
        The scene's arrays.
    y_s : array_like, shape (n,)
        Center of the homothety; must have clearance ``> d_min``.
    eps : float
        Tolerance in ``(0, 1)``.
    feasibility : {"distance", "socp"}
        How ``Pi(alpha)`` is checked (:func:`pi_nonempty`).

    Returns
    -------
    float
        The paper's ``alpha_hat* = alpha_lower`` after ``ceil(log2(1/eps))`` steps
        (``alpha* - alpha_hat* <= eps``; like the paper, ``alpha = 1`` itself is never tested).
    """
    y = np.asarray(y_s, dtype=float)
    check_samples(geom, np.atleast_2d(y))
    if not 0 < eps < 1:
        raise PlanningError(f"eps must be in (0, 1), got {eps}")
    lo, hi, mid = 0.0, 1.0, 0.5
    while hi - lo > eps:
        if pi_nonempty(geom, y, mid, feasibility):
            lo = mid
        else:
            hi = mid
        mid = 0.5 * (lo + hi)
    return lo
