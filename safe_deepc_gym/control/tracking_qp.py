"""Reference-tracking QP (10) over an affine predictor (the standard DeePC / MPC baseline).

    min  sum_k ||y_{k|t} - r_k||_Q^2 + ||u_{k|t}||_R^2 + reg(theta, omega)
    s.t. u_{k|t} in U,  optionally y_{k|t} in Y                                 (10)

over a predictor ``u_f = Au_theta theta + Au_omega omega``, ``y = Ay_theta theta + Ay_omega
omega`` (:mod:`safe_deepc_gym.control.deepc.predictor`), built once as a persistent ProxQP with a
fixed row count and updated per step (linear term and upper bounds).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc.predictor import AffinePredictor
from safe_deepc_gym.control.qp import INF, PersistentDenseQP, QPSolution
from safe_deepc_gym.control.weights import weight_matrix
from safe_deepc_gym.geometry import as_halfspaces

__all__ = ["TrackingQP"]


class TrackingQP:
    """Reference-tracking QP (10) over an affine predictor, on the persistent ProxQP core.

    Parameters
    ----------
    predictor : AffinePredictor
    Q, R : array_like
        Output and input weights (matrices or diagonals).
    input_set : polytope
        ``U = {u : F_u u <= f_u}`` for every ``u_{k|t}``.
    output_set : polytope, optional
        ``Y`` for every predicted output (the workspace). Omitted: no output constraint.
    eps_abs : float
        ProxQP tolerance.
    """

    def __init__(
        self,
        predictor: AffinePredictor,
        Q: ArrayLike,  # noqa: N803
        R: ArrayLike,  # noqa: N803
        input_set: Any,
        output_set: Any | None = None,
        *,
        eps_abs: float = 1e-7,
    ) -> None:
        p = predictor
        N, nu, ny = p.N, p.n_u, p.n_y
        self.p = p
        Qm, Rm = weight_matrix(Q, ny, "Q"), weight_matrix(R, nu, "R")
        self.Qbar = np.kron(np.eye(N), Qm)
        self.Rbar = np.kron(np.eye(N), Rm)
        Fu, fu = as_halfspaces(input_set, "input_set", allow_tuple=False)
        FU = np.kron(np.eye(N), Fu)
        self._fu = np.tile(fu, N)
        rows = [FU @ p.Au_omega]
        self._rows_u = (FU, p.Au_theta)
        self._fy: FloatArray | None = None
        if output_set is not None:
            Fy, fy = as_halfspaces(output_set, "output_set", allow_tuple=False)
            FY = np.kron(np.eye(N), Fy)
            rows.append(FY @ p.Ay_omega)
            self._rows_y = (FY, p.Ay_theta)
            self._fy = np.tile(fy, N)
        C = np.vstack(rows)
        H = 2.0 * (p.Ay_omega.T @ self.Qbar @ p.Ay_omega + p.Au_omega.T @ self.Rbar @ p.Au_omega
                   + p.H_omega)
        H = H + 1e-10 * np.eye(H.shape[0])
        self._Gy = 2.0 * p.Ay_omega.T @ self.Qbar
        self._Gu = 2.0 * p.Au_omega.T @ self.Rbar @ p.Au_theta + 2.0 * p.H_theta
        self._GyT = self._Gy @ p.Ay_theta
        self.qp = PersistentDenseQP(H, C, np.full(C.shape[0], -INF), np.full(C.shape[0], INF),
                                    eps_abs=eps_abs)
        self.last: QPSolution | None = None

    def solve(self, theta: ArrayLike, refs: ArrayLike) -> tuple[FloatArray | None, QPSolution]:
        """Solve for ``theta`` and references ``refs`` (N, n_y) of ``y_{1|t}..y_{N|t}``.

        Returns
        -------
        (u_f (N, n_u) or None, QPSolution)
        """
        th = np.asarray(theta, dtype=np.float64).ravel()
        r = np.asarray(refs, dtype=np.float64).reshape(-1)
        if r.size != self.p.N * self.p.n_y:
            raise ValueError(f"refs must have shape ({self.p.N}, {self.p.n_y}), got {r.size} "
                             "entries")
        g = self._GyT @ th - self._Gy @ r + self._Gu @ th
        FU, Aut = self._rows_u
        ub = [self._fu - FU @ (Aut @ th)]
        if self._fy is not None:
            FY, Ayt = self._rows_y
            ub.append(self._fy - FY @ (Ayt @ th))
        self.qp.update(g=g, u=np.concatenate(ub))
        sol = self.qp.solve()
        self.last = sol
        if sol.x is None:
            return None, sol
        u, _ = self.p.predict(th, sol.x)
        return u, sol
