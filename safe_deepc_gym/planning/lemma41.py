"""Lemma 4.1: the dual certificate that a homothety keeps ``d_min`` from an obstacle.

For ``Ybar(y_s, alpha) = {y : F y <= h}`` (eq. (5), ``h = alpha f + (1 - alpha) F y_s``) and an
obstacle ``O_i = {x : O x <= o}``, Lemma 4.1 asks for ``(lambda_i, mu_i, z_i)`` with (system (7))

    O^T mu_i = z_i,   F^T lambda_i = -z_i,   ||z_i|| <= 1,   lambda_i, mu_i >= 0,
    -o^T mu_i - h^T lambda_i >= d_min.

The system is the Lagrange dual of the distance problem ``min ||y - x|| s.t. F y <= h, O x <= o``
(strong duality holds for polytopes), so it is feasible iff ``dist(Ybar, O_i) >= d_min``;
:func:`distance_qp` solves the primal and :func:`lemma41_certificate` turns its multipliers into
an explicit point of (7).

Reading used here: ``lambda`` and ``z`` are *per obstacle*; one shared pair would demand a single
direction separating the set from all obstacles at once, which is stronger than (6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry import Polytope
from ..geometry.sets import homothety_offsets
from ._errors import PlanningError

__all__ = ["Lemma41Certificate", "distance_qp", "lemma41_certificate"]


def distance_qp(
    F: FloatArray, h: FloatArray, Oa: FloatArray, ob: FloatArray
) -> tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``min 1/2 ||y - x||^2  s.t.  F y <= h, Oa x <= ob`` (proxsuite).

    Returns
    -------
    dist, y, x, nu, eta : the distance, the closest points and the multipliers of both blocks.
    """
    import proxsuite

    n = F.shape[1]
    eye = np.eye(n)
    P = np.block([[eye, -eye], [-eye, eye]]) + 1e-12 * np.eye(2 * n)
    G = np.zeros((F.shape[0] + Oa.shape[0], 2 * n))
    G[: F.shape[0], :n] = F
    G[F.shape[0] :, n:] = Oa
    u = np.concatenate([h, ob])
    qp = proxsuite.proxqp.dense.QP(2 * n, 0, G.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.init(P, np.zeros(2 * n), None, None, G, np.full(G.shape[0], -1e20), u)
    qp.solve()
    if qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        z = np.array(qp.results.x)
        mult = np.array(qp.results.z)
    else:
        # proxsuite occasionally reports false infeasibility on these tiny QPs: retry with Clarabel
        import qpsolvers
        from scipy import sparse

        prob = qpsolvers.Problem(sparse.csc_matrix(P), np.zeros(2 * n), sparse.csc_matrix(G), u)
        sol = qpsolvers.solve_problem(prob, solver="clarabel")
        if not sol.found:
            raise PlanningError(
                f"distance QP not solved (proxsuite status {qp.results.info.status}, clarabel "
                "failed too)"
            )
        z = np.asarray(sol.x, dtype=float)
        mult = np.asarray(sol.z, dtype=float)
    yv, xv = z[:n], z[n:]
    return float(np.linalg.norm(yv - xv)), yv, xv, mult[: F.shape[0]], mult[F.shape[0] :]


@dataclass(frozen=True)
class Lemma41Certificate:
    """A point ``(lambda, mu, z)`` of the Lemma 4.1 system (7) for one obstacle."""

    lam: FloatArray
    mu: FloatArray
    z: FloatArray
    value: float  # -o^T mu - h^T lambda (= the distance at the optimum)

    def residuals(self, F: FloatArray, h: FloatArray, Oa: FloatArray, ob: FloatArray
                  ) -> dict[str, float]:
        """Violations of each line of (7) (all ~0 for a valid certificate) and the value."""
        return {
            "O^T mu - z": float(np.max(np.abs(Oa.T @ self.mu - self.z))),
            "F^T lambda + z": float(np.max(np.abs(F.T @ self.lam + self.z))),
            "||z|| - 1": float(max(0.0, np.linalg.norm(self.z) - 1.0)),
            "-min(lambda, mu)": float(max(0.0, -min(self.lam.min(), self.mu.min()))),
            "value": float(-ob @ self.mu - h @ self.lam),
        }


def lemma41_certificate(
    workspace: Polytope, y_s: ArrayLike, alpha: float, obstacle: Polytope
) -> Lemma41Certificate:
    """Explicit Lemma 4.1 multipliers from the distance QP (``lambda = nu/D``, ``mu = eta/D``).

    The KKT conditions of the QP give ``F^T nu = x - y`` and ``O^T eta = y - x``; dividing by the
    distance ``D`` yields ``z = (y - x)/D`` with ``||z|| = 1`` and value
    ``-o^T mu - h^T lambda = D``.
    """
    y = np.asarray(y_s, dtype=float)
    F = workspace.A
    h = homothety_offsets(F, workspace.b, y, alpha)
    D, yv, xv, nu, eta = distance_qp(F, h, obstacle.A, obstacle.b)
    if D <= 0:
        raise PlanningError("the set meets the obstacle: no Lemma 4.1 certificate exists")
    lam = np.maximum(nu, 0.0) / D
    mu = np.maximum(eta, 0.0) / D
    z = (yv - xv) / D
    return Lemma41Certificate(lam, mu, z, float(-obstacle.b @ mu - h @ lam))
