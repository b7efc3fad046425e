"""The reduced set-contraction QP of OPT (11) / ROPT (12) over an affine predictor.

With the active safe set ``Y_i = {y : F y <= h}``, its reference ``y_r`` (in ``Y_i``) and a
predictor ``u_f = Au_theta theta + Au_omega omega``, ``y = Ay_theta theta + Ay_omega omega``
(:mod:`safe_deepc_gym.control.deepc.predictor`), problems (11)/(12) read

    min  rho beta_N + beta_reg beta_N^2 + reg(theta, omega)
         + sum_k ||y_{k|t} - y_r||_Q^2 + ||u_{k|t} - u_ref||_R^2          (Remark 5.2)
         + sum_k ||y^o_{k|t} - y^o_ref||_{Q_o}^2               (other outputs, optional)
    s.t. F_u u_{k|t} <= f_u                                          k = 0..N-1
         F y_{k|t} - beta_k (h - F y_r) <= F y_r                     k = 0..N
         1 >= beta_0 >= beta_1 >= ... >= beta_N >= 0

(``reg`` the DeePC regularisation ``lambda_g ||g||^2 + lambda_sigma ||sigma||^2``, the robust
slack ``sigma`` of ROPT (12) included; zero for a model). The sets ``(1 - beta) y_r + beta Y_i``
are nested and only ``beta_N`` is costed, so any feasible ``(y, beta_N)`` extends to a monotone
chain (``beta_k = 1`` for ``k < N``): the QP keeps the variables ``[omega; beta_N]``, the rows
``y_{1..N-1|t} in Y_i``, ``F y_N - beta_N (h - F y_r) <= F y_r`` and ``0 <= beta_N <= 1``; the
``k = 0`` row on the measured output is the test ``y_t in Y_i``. :func:`beta_chain` recovers the
tightest monotone chain ``beta_k = max_{j >= k} phi(y_j)`` (gauge ``phi``) for diagnostics.

:class:`ContractionRows` assembles this QP once (Hessian, ``theta`` maps, rows of every set with
a fixed row count ``n_faces``: smaller sets are padded with zero rows and ``+INF`` bounds) and
fills the per-step vectors; the caller owns the solver. :class:`ContractionQP` is the
stand-alone form on a persistent ProxQP (the subspace baseline).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc.predictor import AffinePredictor
from safe_deepc_gym.control.qp import INF, PersistentDenseQP, QPSolution
from safe_deepc_gym.control.weights import weight_matrix
from safe_deepc_gym.geometry import as_halfspaces

__all__ = ["ContractionQP", "ContractionRows", "OtherOutputs", "SetRows", "beta_chain", "gauge"]


@dataclass(frozen=True)
class OtherOutputs:
    """The ``Q_o`` term: maps of the non-position outputs, their weight and reference."""

    Ay_theta: FloatArray
    Ay_omega: FloatArray
    Q: FloatArray
    y_ref: FloatArray


@dataclass(frozen=True)
class SetRows:
    """Rows and vectors of one safe set (see :meth:`ContractionRows.set_rows`)."""

    C: FloatArray
    Fb: FloatArray
    Cy_theta: FloatArray | None
    rhs: FloatArray
    g0: FloatArray
    F: FloatArray
    h: FloatArray
    yr: FloatArray
    d: FloatArray
    Fyr: FloatArray
    inv_d: FloatArray
    rhs_uy: FloatArray | None = None  # [tile(fu, N); rhs]: the bounds of the rows u and y


class ContractionRows:
    """Assembly of the reduced (11)/(12) QP over ``[omega; beta_N]`` (module docstring).

    Parameters
    ----------
    pred : AffinePredictor
        The predictor (its output rows are the constrained components).
    Fu, fu : ndarray
        Input set ``U = {u : Fu u <= fu}`` (zero rows: unconstrained).
    n_faces : int
        Row count reserved per predicted output (the largest set).
    rho, beta_reg : float
        Weights of ``beta_N`` and ``beta_N^2``.
    Q, R : ndarray
        Remark 5.2 weights (square, of the predicted output and of the input).
    u_ref : ndarray, optional
        Input reference of ``R``; with ``other``, the term ``-2 k (Au^T R u_ref + ...)`` enters
        every set's linear term. ``None`` and no ``other``: no such term.
    other : OtherOutputs, optional
        The ``Q_o`` term.
    scale_objective : bool
        Divide the objective by its largest curvature (``obj_scale``, same minimisers) and
        symmetrise the Hessian.
    jitter : float
        Added to the ``omega`` block of the Hessian.
    fold_theta : bool
        Precompute ``F Ay_theta`` (one product per step); otherwise ``F (Ay_theta theta)``.
    """

    def __init__(self, pred: AffinePredictor, Fu: FloatArray, fu: FloatArray, n_faces: int, *,
                 rho: float, beta_reg: float, Q: FloatArray, R: FloatArray,  # noqa: N803
                 u_ref: FloatArray | None = None, other: OtherOutputs | None = None,
                 scale_objective: bool = True, jitter: float = 0.0,
                 fold_theta: bool = True) -> None:
        self.pred = pred
        N, no = pred.N, pred.n_omega
        self.N, self.n_omega, self.n_faces = N, no, int(n_faces)
        self.fold_theta = bool(fold_theta)
        self.n_var = no + 1
        self.Rb = Rb = np.kron(np.eye(N), R)
        self.Qb = Qb = np.kron(np.eye(N), Q)
        Au, Ay = pred.Au_omega, pred.Ay_omega
        H = np.zeros((self.n_var, self.n_var))
        Hw = pred.H_omega + Au.T @ Rb @ Au + Ay.T @ Qb @ Ay
        Gt = pred.H_theta + Au.T @ Rb @ pred.Au_theta + Ay.T @ Qb @ pred.Ay_theta
        if other is not None:
            Qob = np.kron(np.eye(N), other.Q)
            Hw = Hw + other.Ay_omega.T @ Qob @ other.Ay_omega
            Gt = Gt + other.Ay_omega.T @ Qob @ other.Ay_theta
        H[:no, :no] = 2.0 * Hw
        if jitter:
            H[:no, :no] += jitter * np.eye(no)
        H[no, no] = 2.0 * beta_reg
        k = 1.0
        if scale_objective:
            # the solver sees cost / obj_scale_inv: the largest curvature or the beta weight is 1
            # (a stiff lambda_sigma otherwise makes ProxQP stall on the nearly linear objective)
            k = 1.0 / max(float(np.max(np.abs(H))), abs(rho), 1e-12)
            H = k * H
            H = 0.5 * (H + H.T)
        self.obj_scale = k
        self.H = H
        self.G_theta = 2.0 * k * Gt
        # linear term of the Q part per unit shift of its reference (lookahead)
        self.Mq = -2.0 * k * Ay.T @ Qb @ np.kron(np.ones((N, 1)), np.eye(Q.shape[0]))
        self.g_u: FloatArray | None = None
        if u_ref is not None or other is not None:
            lin = Au.T @ Rb @ np.tile(np.zeros(pred.n_u) if u_ref is None else u_ref, N)
            if other is not None:
                lin = lin + other.Ay_omega.T @ np.kron(np.eye(N), other.Q) @ np.tile(
                    other.y_ref, N)
            self.g_u = -2.0 * k * lin
        nfu = Fu.shape[0]
        nF = self.n_faces
        self.rows = {"u": slice(0, nfu * N), "y": slice(nfu * N, nfu * N + nF * N),
                     "b": slice(nfu * N + nF * N, nfu * N + nF * N + 1)}
        self.n_con = nfu * N + nF * N + 1
        self.Fu_b = np.kron(np.eye(N), Fu)
        self.Cu_theta = self.Fu_b @ pred.Au_theta if self.fold_theta else None
        self.fu_tile = np.tile(fu, N)
        self.C_common = np.zeros((self.n_con, self.n_var))
        self.C_common[self.rows["u"], :no] = self.Fu_b @ Au
        self.C_common[self.rows["b"].start, no] = 1.0
        self.l = np.full(self.n_con, -INF)
        self.u = np.full(self.n_con, INF)
        self.l[self.rows["b"]] = 0.0
        self.u[self.rows["b"]] = 1.0
        self.g = np.zeros(self.n_var)
        self.g[no] = k * rho
        # the products' buffers of a step's fill: the input rows' and the output rows' products
        # side by side in one buffer (the bounds of both are one subtraction); the views of a
        # step's vectors are kept with their bases (a copy of the object rebuilds them)
        self._nuy = nuy = nfu * N + nF * N
        self._buf_uy = np.empty(nuy)
        self._bufs = (np.empty(no), self._buf_uy[: nfu * N], self._buf_uy[nfu * N:])
        self._views: tuple[FloatArray, ...] = ()

    def set_rows(self, F: FloatArray, h: FloatArray, yr: FloatArray) -> SetRows:  # noqa: N803
        """Constraint matrix and vectors of the set ``{y : F y <= h}`` with reference ``yr``."""
        N, no, nF = self.N, self.n_omega, self.n_faces
        p = self.pred
        nf = F.shape[0]
        Fp = np.zeros((nF, F.shape[1]))
        Fp[:nf] = F
        Fb = np.asarray(np.kron(np.eye(N), Fp), dtype=np.float64)
        C = self.C_common.copy()
        C[self.rows["y"], :no] = Fb @ p.Ay_omega
        d = h - F @ yr
        # terminal contraction F y_N - beta_N (h - F y_r) <= F y_r
        y0 = self.rows["y"].start
        C[y0 + (N - 1) * nF: y0 + (N - 1) * nF + nf, no] = -d
        rhs = np.full((N, nF), INF)
        rhs[: N - 1, :nf] = h  # y_{1..N-1} in the set (beta_k = 1 is optimal-feasible)
        rhs[N - 1, :nf] = F @ yr
        g0 = -2.0 * self.obj_scale * p.Ay_omega.T @ self.Qb @ np.tile(yr, N)
        if self.g_u is not None:
            g0 = g0 + self.g_u
        return SetRows(
            C=C, Fb=Fb, Cy_theta=Fb @ p.Ay_theta if self.fold_theta else None, rhs=rhs.ravel(),
            g0=g0, F=F, h=h, yr=yr, d=d, Fyr=F @ yr,
            # rows with y_r on the facet (d = 0) act as hard bounds: gauge inf if violated
            inv_d=np.where(d > 1e-12, 1.0 / np.maximum(d, 1e-12), 1e12),
            rhs_uy=np.concatenate([self.fu_tile, rhs.ravel()]),
        )

    def _step_views(self, g: FloatArray, u: FloatArray) -> tuple[FloatArray, ...]:
        """``(bg, bu, by, buy, g[:n_omega], u[:n_u_rows + n_y_rows])`` for ``g, u``.

        ``bu``, ``by``: views of ``buy``. The views are kept while they are views of this
        object's buffer and of ``g``, ``u`` (a copy of the object or other vectors rebuild them).
        """
        v, buy = self._views, self._buf_uy
        if v and v[1].base is buy and v[4].base is g and v[5].base is u:
            return v
        bg, bu, _by = self._bufs
        nu = bu.shape[0]
        self._bufs = (bg, buy[:nu], buy[nu:])
        v = self._views = (*self._bufs, buy, g[: self.n_omega], u[: self._nuy])
        return v

    def fill(self, rows: SetRows, theta: FloatArray, g: FloatArray, u: FloatArray,
             shift: FloatArray | None = None) -> None:
        """Write the linear term ``g[:n_omega]`` and the upper bounds ``u`` for ``theta``.

        ``g`` and ``u`` are float64 vectors of the QP's sizes; the products go to preallocated
        buffers and the sums straight into ``g`` and ``u`` (no temporaries). ``shift``: the
        ``Q`` term's reference moved by ``shift`` from the set's (``lookahead``), i.e.
        ``g[:n_omega] += Mq shift`` after the sum.
        """
        if self.Cu_theta is not None and rows.Cy_theta is not None and rows.rhs_uy is not None:
            # rows u and y are adjacent at the start of u: their bounds in one subtraction
            bg, bu, by, buy, gw, uw = self._step_views(g, u)
            np.add(self.G_theta.dot(theta, out=bg), rows.g0, gw)
            if shift is not None:
                np.add(gw, self.Mq.dot(shift), gw)
            self.Cu_theta.dot(theta, out=bu)
            rows.Cy_theta.dot(theta, out=by)
            np.subtract(rows.rhs_uy, buy, uw)
        else:
            g[: self.n_omega] = self.G_theta.dot(theta) + rows.g0
            if shift is not None:
                g[: self.n_omega] += self.Mq.dot(shift)
            u[self.rows["u"]] = self.fu_tile - self.Fu_b @ (self.pred.Au_theta @ theta)
            u[self.rows["y"]] = rows.rhs - rows.Fb @ (self.pred.Ay_theta @ theta)


def gauge(rows: SetRows, P: FloatArray) -> FloatArray:  # noqa: N803
    """Smallest beta with ``y in (1 - beta) y_r + beta Y`` for rows of ``P`` (inf if none)."""
    viol = P @ rows.F.T - rows.Fyr
    return np.maximum((viol * rows.inv_d).max(axis=1), 0.0)


def beta_chain(rows: SetRows, yseq: FloatArray, beta_N: float,  # noqa: N803
               p: FloatArray) -> FloatArray:
    """Tightest monotone betas ``beta_k = max_{j>=k} phi(y_j)`` of a solution (diagnostics)."""
    phi = np.concatenate([gauge(rows, p[None]), gauge(rows, yseq)])
    phi[-1] = max(phi[-1], beta_N)
    return np.minimum(np.maximum.accumulate(phi[::-1])[::-1], 1.0)


class ContractionQP:
    """Problem (11) (Remark 5.2 objective) over an affine predictor on a persistent ProxQP.

    ``beta_0`` (measured output) is implied: ``y_t`` in the set gives ``beta(y_t) <= 1 =
    beta_0``; :attr:`outside` tells when it is not.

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
        self.p = p
        self.n_faces = int(n_faces)
        self.nw = p.n_omega
        Qm = weight_matrix(np.zeros(p.n_y) if Q is None else Q, p.n_y, "Q")
        Rm = weight_matrix(np.zeros(p.n_u) if R is None else R, p.n_u, "R")
        Fu, fu = as_halfspaces(input_set, "input_set", allow_tuple=False)
        self.rho = float(rho)
        self.core = ContractionRows(p, Fu, fu, self.n_faces, rho=self.rho, beta_reg=beta_reg,
                                    Q=Qm, R=Rm, scale_objective=False, jitter=1e-10,
                                    fold_theta=False)
        self.Qbar, self.Rbar = self.core.Qb, self.core.Rb
        self.qp = PersistentDenseQP(self.core.H, self.core.C_common, self.core.l, self.core.u,
                                    eps_abs=eps_abs)
        self._rows: SetRows | None = None
        self.outside = False
        self.last: QPSolution | None = None

    def set_active(self, safe_set: Any, y_r: ArrayLike) -> None:
        """Install the active safe set ``{y : F y <= h}`` and reference ``y_r``."""
        F, h = as_halfspaces(safe_set, "safe_set", allow_tuple=False)
        if F.shape[0] > self.n_faces:
            raise ValueError(
                f"the safe set has {F.shape[0]} faces but the QP was built for n_faces="
                f"{self.n_faces}; build it with a larger n_faces"
            )
        yr = np.asarray(y_r, dtype=np.float64).ravel()
        if np.any(F @ yr > h + 1e-9):
            raise ValueError(f"the reference {yr.tolist()} is not in the safe set: pick y_r in it")
        self._rows = self.core.set_rows(F, h, yr)
        self.qp.update(C=self._rows.C)
        self.qp.reset_warm_start()

    def solve(self, theta: ArrayLike, y_t: ArrayLike) -> tuple[FloatArray | None, QPSolution]:
        """Solve (11) for the parameter ``theta`` and measured output ``y_t``.

        Returns
        -------
        (u_f (N, n_u) or None, QPSolution); ``QPSolution.extras["beta_N"]`` holds ``beta_N``.
        """
        rows = self._rows
        if rows is None:
            raise ValueError("no active safe set: call set_active(safe_set, y_r) before solve")
        th = np.asarray(theta, dtype=np.float64).ravel()
        yt = np.asarray(y_t, dtype=np.float64).ravel()
        self.outside = bool(np.any(rows.F @ yt > rows.h + 1e-9))
        g = self.core.g.copy()
        u = self.core.u.copy()
        self.core.fill(rows, th, g, u)
        self.qp.update(g=g, u=u)
        sol = self.qp.solve()
        self.last = sol
        if sol.x is None:
            return None, sol
        sol.extras["beta_N"] = float(sol.x[self.nw])
        uf, _ = self.p.predict(th, sol.x[: self.nw])
        return uf, sol
