"""Affine predictors and the two QPs the baselines solve on the control room's ProxQP core.

Every predictor used by the baselines is *affine* in a parameter ``theta`` (what is measured)
and a decision vector ``omega``:

    u_f = Au_theta theta + Au_omega omega        (N n_u, time-major: u_{0|t}, ..., u_{N-1|t})
    y   = Ay_theta theta + Ay_omega omega        (N n_y: y_{1|t}, ..., y_{N|t})
    reg = omega^T H_omega omega + 2 (H_theta theta)^T omega   (regularisation, 0 for models)

* :func:`predictor_from_deepc` wraps the exact reduced behavioural parametrisation
  :class:`safe_deepc_gym.control.deepc.AffineDeePC` (``theta = [u_ini; y_ini]`` with the current
  output ``y_t`` last; no second Hankel code here);
* :func:`predictor_from_state_space` condenses a state-space model (the true point robot, or the
  N4SID model) with ``theta = x_t`` and ``omega = u_f``.

On top of such a predictor:

* :class:`TrackingQP` is the standard DeePC / MPC tracking problem (10):
  ``sum_k ||y_{k|t} - r_k||_Q^2 + ||u_{k|t}||_R^2 + reg``, ``u_{k|t} in U``, optional
  ``y_{k|t} in Y``;
* :class:`ContractionQP` is problem (11) with the Remark 5.2 objective:
  ``rho beta_N + sum_k ||y_{k|t} - y_r||_Q^2 + ||u_{k|t}||_R^2 + reg`` subject to ``u_{k|t} in U``,
  ``F y_{k|t} - beta_k (h - F y_r) <= F y_r`` for ``k = 0..N`` (``y_{0|t} = y_t`` measured, so
  the ``k = 0`` row is a lower bound on ``beta_0``) and ``1 >= beta_0 >= ... >= beta_N >= 0``:
  the same indexing as :class:`safe_deepc_gym.control.DeePCTracker` (``N + 1`` betas on the
  measured output and the ``N`` predicted ones).

Both are built once as a :class:`safe_deepc_gym.control.qp.PersistentDenseQP` with a fixed row
count and updated per step (linear term and bounds; the contraction rows' matrix changes only
when the active set switches).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym.control.qp import INF, PersistentDenseQP, QPSolution

FloatArray = NDArray[np.float64]

__all__ = [
    "AffinePredictor",
    "ContractionQP",
    "TrackingQP",
    "predictor_from_deepc",
    "predictor_from_state_space",
]


@dataclass(frozen=True)
class AffinePredictor:
    """``u_f``, ``y`` affine in ``(theta, omega)``; see the module docstring.

    Attributes
    ----------
    N, n_u, n_y : int
        Horizon and signal sizes.
    Au_theta, Au_omega, Ay_theta, Ay_omega : ndarray
        The affine maps.
    H_omega, H_theta : ndarray
        Regularisation (zeros for a model).
    kind : str
        "deepc" or "state_space".
    """

    N: int
    n_u: int
    n_y: int
    Au_theta: FloatArray
    Au_omega: FloatArray
    Ay_theta: FloatArray
    Ay_omega: FloatArray
    H_omega: FloatArray
    H_theta: FloatArray
    kind: str

    @property
    def n_omega(self) -> int:
        """Number of decision variables."""
        return int(self.Au_omega.shape[1])

    def predict(self, theta: FloatArray, omega: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(u_f (N, n_u), y (N, n_y))``."""
        u = self.Au_theta @ theta + self.Au_omega @ omega
        y = self.Ay_theta @ theta + self.Ay_omega @ omega
        return u.reshape(self.N, self.n_u), y.reshape(self.N, self.n_y)


def predictor_from_deepc(aff: Any) -> AffinePredictor:
    """Wrap an :class:`~safe_deepc_gym.control.deepc.AffineDeePC` (all output components).

    Raises
    ------
    ValueError
        If ``aff`` does not expose every output component.
    """
    comps = tuple(aff.output_components)
    if comps != tuple(range(aff.n_y)):
        raise ValueError(
            f"the DeePC parametrisation exposes outputs {comps}; build it with "
            f"output_components=range({aff.n_y})"
        )
    return AffinePredictor(
        N=int(aff.N), n_u=int(aff.n_u), n_y=int(aff.n_y),
        Au_theta=np.asarray(aff.Au_theta), Au_omega=np.asarray(aff.Au_omega),
        Ay_theta=np.asarray(aff.Ay_theta), Ay_omega=np.asarray(aff.Ay_omega),
        H_omega=np.asarray(aff.H_omega), H_theta=np.asarray(aff.H_theta), kind="deepc",
    )


def predictor_from_state_space(
    A: ArrayLike,  # noqa: N803
    B: ArrayLike,  # noqa: N803
    C: ArrayLike,  # noqa: N803
    N: int,  # noqa: N803
) -> AffinePredictor:
    """Condense ``x+ = A x + B u``, ``y = C x`` over ``N`` steps (``theta = x_t``, ``omega = u``).

    ``y_{k|t} = C A^k x_t + sum_{j<k} C A^{k-1-j} B u_{j|t}`` for ``k = 1..N`` (strictly proper).
    """
    A_, B_, C_ = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in (A, B, C))
    n, m = B_.shape
    p = C_.shape[0]
    N = int(N)
    if A_.shape != (n, n) or C_.shape[1] != n or N < 1:
        raise ValueError(
            f"need A (n, n), B (n, m), C (p, n) and N >= 1, got {A_.shape}, {B_.shape}, "
            f"{C_.shape}, N={N}"
        )
    Ay_theta = np.zeros((N * p, n))
    Ay_omega = np.zeros((N * p, N * m))
    Ak = np.eye(n)
    pows = [np.eye(n)]
    for _ in range(N):
        Ak = A_ @ Ak
        pows.append(Ak)
    for k in range(1, N + 1):
        Ay_theta[(k - 1) * p : k * p] = C_ @ pows[k]
        for j in range(k):
            Ay_omega[(k - 1) * p : k * p, j * m : (j + 1) * m] = C_ @ pows[k - 1 - j] @ B_
    return AffinePredictor(
        N=N, n_u=m, n_y=p,
        Au_theta=np.zeros((N * m, n)), Au_omega=np.eye(N * m),
        Ay_theta=Ay_theta, Ay_omega=Ay_omega,
        H_omega=np.zeros((N * m, N * m)), H_theta=np.zeros((N * m, n)), kind="state_space",
    )


def _ab(poly: Any, name: str) -> tuple[FloatArray, FloatArray]:
    try:
        return np.asarray(poly.A, dtype=np.float64), np.asarray(poly.b, dtype=np.float64)
    except AttributeError:
        raise ValueError(
            f"{name} must be a polytope with .A and .b, got {type(poly).__name__}"
        ) from None


def _weight(W: ArrayLike, n: int, name: str) -> FloatArray:  # noqa: N803
    M = np.asarray(W, dtype=np.float64)
    M = np.diag(M) if M.ndim == 1 else M
    if M.shape != (n, n) or not np.all(np.isfinite(M)):
        raise ValueError(f"{name} must be a finite ({n}, {n}) matrix or {n} weights, got {M.shape}")
    return M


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
        Qm, Rm = _weight(Q, ny, "Q"), _weight(R, nu, "R")
        self.Qbar = np.kron(np.eye(N), Qm)
        self.Rbar = np.kron(np.eye(N), Rm)
        Fu, fu = _ab(input_set, "input_set")
        FU = np.kron(np.eye(N), Fu)
        self._fu = np.tile(fu, N)
        rows = [FU @ p.Au_omega]
        self._rows_u = (FU, p.Au_theta)
        self._fy: FloatArray | None = None
        if output_set is not None:
            Fy, fy = _ab(output_set, "output_set")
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


class ContractionQP:
    """Problem (11) (Remark 5.2 objective) over an affine predictor; see the module docstring.

    Only ``beta_N`` enters the objective and the betas are monotone with ``beta_k <= 1``, so
    ``beta_1 = ... = beta_{N-1} = 1`` is optimal-feasible: the intermediate contraction
    constraints reduce exactly to ``y_{k|t}`` in the active set (``k < N``) and the decision
    vector is ``[omega; beta_N]`` (the elimination :class:`~safe_deepc_gym.control.DeePCTracker`
    uses too). ``beta_0`` (measured output) is implied: ``y_t`` in the set gives
    ``beta(y_t) <= 1 = beta_0``.

    Parameters
    ----------
    predictor : AffinePredictor
    input_set : polytope
        ``U``.
    n_faces : int
        Maximum number of rows ``F`` of a safe set (unused rows are padded).
    rho : float
        Weight of ``beta_N``.
    Q, R : array_like
        Weights of ``||y_{k|t} - y_r||^2`` and ``||u_{k|t}||^2`` (Remark 5.2); zeros give the
        pure objective ``beta_N`` of (11).
    beta_reg : float
        Tiny quadratic weight on ``beta_N`` keeping the Hessian positive definite.
    eps_abs : float
        ProxQP tolerance.
    """

    def __init__(
        self,
        predictor: AffinePredictor,
        input_set: Any,
        n_faces: int,
        *,
        rho: float = 1.0,
        Q: ArrayLike | None = None,  # noqa: N803
        R: ArrayLike | None = None,  # noqa: N803
        beta_reg: float = 1e-9,
        eps_abs: float = 1e-7,
    ) -> None:
        p = predictor
        N, nu, ny = p.N, p.n_u, p.n_y
        self.p = p
        self.n_faces = int(n_faces)
        nw = p.n_omega
        self.nw = nw
        Qm = _weight(np.zeros(ny) if Q is None else Q, ny, "Q")
        Rm = _weight(np.zeros(nu) if R is None else R, nu, "R")
        self.Qbar = np.kron(np.eye(N), Qm)
        self.Rbar = np.kron(np.eye(N), Rm)
        Fu, fu = _ab(input_set, "input_set")
        self._FU = np.kron(np.eye(N), Fu)
        self._fu = np.tile(fu, N)
        n_u_rows = self._FU.shape[0]
        n_y_rows = N * self.n_faces
        self._n_u_rows, self._n_y_rows = n_u_rows, n_y_rows
        n = nw + 1
        C = np.zeros((n_u_rows + n_y_rows + 1, n))
        C[:n_u_rows, :nw] = self._FU @ p.Au_omega
        C[-1, nw] = 1.0  # 0 <= beta_N <= 1
        self._C = C
        H = np.zeros((n, n))
        H[:nw, :nw] = 2.0 * (p.Ay_omega.T @ self.Qbar @ p.Ay_omega
                             + p.Au_omega.T @ self.Rbar @ p.Au_omega + p.H_omega)
        H[:nw, :nw] += 1e-10 * np.eye(nw)
        H[nw, nw] = 2.0 * beta_reg
        self._H = H
        self._Gth = 2.0 * (p.Ay_omega.T @ self.Qbar @ p.Ay_theta
                           + p.Au_omega.T @ self.Rbar @ p.Au_theta + p.H_theta)
        self.rho = float(rho)
        self._l = np.full(C.shape[0], -INF)
        self._u = np.full(C.shape[0], INF)
        self._l[-1], self._u[-1] = 0.0, 1.0
        self.qp = PersistentDenseQP(H, C, self._l, self._u, eps_abs=eps_abs)
        self._rhs = np.full(n_y_rows, INF)
        self._g0 = np.zeros(nw)
        self._Fb: FloatArray = np.zeros((n_y_rows, N * ny))
        self._yr = np.zeros(ny)
        self._F = np.zeros((0, ny))
        self._h = np.zeros(0)
        self.outside = False
        self.last: QPSolution | None = None

    def set_active(self, safe_set: Any, y_r: ArrayLike) -> None:
        """Install the active safe set ``{y : F y <= h}`` and reference ``y_r``."""
        F, h = _ab(safe_set, "safe_set")
        if F.shape[0] > self.n_faces:
            raise ValueError(
                f"the safe set has {F.shape[0]} faces but the QP was built for n_faces="
                f"{self.n_faces}; build it with a larger n_faces"
            )
        yr = np.asarray(y_r, dtype=np.float64).ravel()
        if np.any(F @ yr > h + 1e-9):
            raise ValueError(f"the reference {yr.tolist()} is not in the safe set: pick y_r in it")
        p, N, nw, nF = self.p, self.p.N, self.nw, self.n_faces
        nf = F.shape[0]
        Fp = np.zeros((nF, p.n_y))
        Fp[:nf] = F
        Fb = np.asarray(np.kron(np.eye(N), Fp), dtype=np.float64)
        C = self._C
        r = self._n_u_rows
        C[r : r + self._n_y_rows] = 0.0
        C[r : r + self._n_y_rows, :nw] = Fb @ p.Ay_omega
        d = h - F @ yr
        last = r + (N - 1) * nF
        C[last : last + nf, nw] = -d  # F y_N - beta_N (h - F y_r) <= F y_r
        rhs = np.full((N, nF), INF)
        rhs[: N - 1, :nf] = h
        rhs[N - 1, :nf] = F @ yr
        self._rhs = rhs.ravel()
        self._Fb = Fb
        self._g0 = -2.0 * p.Ay_omega.T @ self.Qbar @ np.tile(yr, N)
        self._F, self._h, self._yr = F, h, yr
        self.qp.update(C=C)
        self.qp.reset_warm_start()

    def solve(self, theta: ArrayLike, y_t: ArrayLike) -> tuple[FloatArray | None, QPSolution]:
        """Solve (11) for the parameter ``theta`` and measured output ``y_t``.

        Returns
        -------
        (u_f (N, n_u) or None, QPSolution); ``QPSolution.extras["beta_N"]`` holds ``beta_N``.
        """
        p, nw = self.p, self.nw
        th = np.asarray(theta, dtype=np.float64).ravel()
        yt = np.asarray(y_t, dtype=np.float64).ravel()
        self.outside = bool(np.any(self._F @ yt > self._h + 1e-9))
        g = np.zeros(nw + 1)
        g[:nw] = self._Gth @ th + self._g0
        g[nw] = self.rho
        u = self._u.copy()
        r = self._n_u_rows
        u[:r] = self._fu - self._FU @ (p.Au_theta @ th)
        u[r : r + self._n_y_rows] = self._rhs - self._Fb @ (p.Ay_theta @ th)
        self.qp.update(g=g, u=u)
        sol = self.qp.solve()
        self.last = sol
        if sol.x is None:
            return None, sol
        sol.extras["beta_N"] = float(sol.x[nw])
        uf, _ = p.predict(th, sol.x[:nw])
        return uf, sol
