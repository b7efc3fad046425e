"""Behavioural model from data and its exact reduced (size-independent) parametrisation.

Behavioural model (Sec. 2.1, 5.1): with the Hankel blocks ``H = [U_p; Y_p; U_f; Y_f]`` of the
data, ``(u_ini, y_ini, u, y)`` is a trajectory iff ``H g = [u_ini; y_ini; u; y]`` for some ``g``.

Prediction indexing (``output_shift``, see :mod:`safe_deepc_gym.data.hankel`): the default
``output_shift=1`` uses ``u_ini = [u_{t-T_ini}, ..., u_{t-1}]`` and
``y_ini = [y_{t-T_ini+1}, ..., y_t]`` -- *the measured current output y_t is part of the initial
trajectory* -- and predicts ``y = [y_{1|t}, ..., y_{N|t}]`` after ``u = [u_{0|t}, ..., u_{N-1|t}]``.
This needs a strictly proper system (``D = 0``, true for position outputs of robots). With
``output_shift=0`` (the paper's literal indexing, any ``D``) ``y_ini`` ends at ``y_{t-1}`` and
``y = [y_{0|t}, ..., y_{N-1|t}]``.

Exact reduction. Every cost of OPT (11) / ROPT (12) and of the tracking terms depends on ``g``
only through ``H g``, except ``lambda_g ||g||^2``, which is minimised, for a given ``H g``, by the
``g`` in the row space of ``H``. With the thin SVD ``H_s = U_r S_r V_r^T`` of the channel-normalised
matrix (rank ``r <= (n_u + n_y)(T_ini + N)``), ``g = V_r gamma`` gives ``H_s g = L gamma`` with
``L = U_r S_r`` and ``||g|| = ||gamma||``. The equality rows for the initial trajectory
(``U_p g = u_ini``, and for OPT also ``Y_p g = y_ini``) are eliminated as
``gamma = E^+ e + Z zeta`` (``Z`` a null-space basis of ``E``, so ``||gamma||^2 = ||E^+ e||^2 +
||zeta||^2``). Finally only the directions of ``zeta`` that move the constrained/costed predicted
signals (the future inputs and the selected output components) are kept as decision variables
``omega``; the others are minimised out in closed form (Schur complement). Result: an affine map

    u_f   = Au_theta @ theta + Au_omega @ omega              (n_u N)
    y_sel = Ay_theta @ theta + Ay_omega @ omega              (n_sel N, time-major)
    reg   = omega^T H_omega omega + 2 (H_theta theta)^T omega + theta^T C_theta theta

with ``theta = [u_ini; y_ini]`` in physical units and ``reg = lambda_g ||g||^2 + lambda_sigma
||sigma||^2`` at the optimal eliminated variables. ``omega`` has at most ``(n_u + n_sel) N``
entries whatever the number of data columns; the per-step cost is a few small matrix-vector
products. Everything is exact (no approximation beyond the numerical rank threshold).

Scaling. Data are normalised per channel (RMS) before the SVD so that long or badly excited data
sets stay well conditioned; all maps above are returned in physical units. ``||g||^2`` does not
depend on this row scaling. It does depend on the number of columns ``K``: for a fixed
trajectory the minimum-norm ``g`` shrinks like ``1/K`` in ``||g||^2`` (``H H^T`` grows like
``K``). ``lambda_g_scaling="columns"`` therefore multiplies ``lambda_g`` by ``K`` so that one value
of ``lambda_g`` ("per column") has the same effect for any data length; the default ``"none"`` is
the paper's literal ``lambda_g ||g||^2``.

Reuse API (for a DeePC safety filter or any other DeePC QP)::

    model = BehavioralModel(data, T_ini, N)                 # once
    aff = model.parametrize(robust=True, lambda_g=..., lambda_sigma=...,
                            output_components=range(n_y))  # once; picks the outputs you need
    # per step: theta = aff.theta(u_ini, y_ini)
    #   u_f   = aff.Au_theta @ theta + aff.Au_omega @ omega
    #   y_sel = aff.Ay_theta @ theta + aff.Ay_omega @ omega
    #   cost  = omega' aff.H_omega omega + 2 (aff.H_theta @ theta)' omega + your terms
    # build H, C once, solve with control.qp.PersistentDenseQP, update g/l/u each step;
    # aff.recover(omega, theta) returns gamma, g (if stored), sigma for diagnostics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym._linalg import pinv_and_null
from safe_deepc_gym.data.excitation import (
    channel_scale,
    check_lag,
    check_length,
    check_persistency_of_excitation,
    estimate_order,
)
from safe_deepc_gym.data.hankel import HankelBlocks, hankel_blocks
from safe_deepc_gym.data.iodata import DataError, IOData

FloatArray = NDArray[np.float64]

__all__ = ["AffineDeePC", "BehavioralModel"]


def _svd_wide(Hs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Thin SVD of a (possibly very wide) matrix: ``Hs = U diag(s) V^T``; V only if affordable."""
    m, K = Hs.shape
    if K > 2 * m:
        # QR of the tall transpose keeps full accuracy at O(K m^2)
        Q, R = np.linalg.qr(Hs.T, mode="reduced")  # Hs^T = Q R, Hs = R^T Q^T
        U, s, Wt = np.linalg.svd(R.T, full_matrices=False)
        V = Q @ Wt.T if K * m <= 20_000_000 else None
        return U, s, V
    U, s, Vt = np.linalg.svd(Hs, full_matrices=False)
    return U, s, Vt.T


@dataclass(frozen=True)
class AffineDeePC:
    """Exact reduced DeePC parametrisation (see the module docstring).

    Attributes
    ----------
    T_ini, N, n_u, n_y : int
    output_components : tuple of int
        Output components present in ``y_sel`` (for every predicted step).
    robust : bool
        ROPT (slack ``sigma`` on ``y_ini``) or OPT (hard ``y_ini``).
    lambda_g, lambda_sigma : float
        Effective weights (``lambda_g`` after the optional column scaling).
    n_omega : int
        Number of decision variables ``omega``.
    Au_theta, Au_omega : ndarray
        ``u_f = Au_theta theta + Au_omega omega`` (physical units, time-major).
    Ay_theta, Ay_omega : ndarray
        ``y_sel = Ay_theta theta + Ay_omega omega``.
    H_omega, H_theta, C_theta : ndarray
        Regularisation ``omega^T H_omega omega + 2 (H_theta theta)^T omega + theta^T C_theta
        theta`` (equals ``lambda_g ||g||^2 + lambda_sigma ||sigma||^2``).
    ini_residual_map : ndarray
        ``E gamma - e`` at ``omega``-independent part (scaled units): nonzero for OPT when the
        initial trajectory is not consistent with the data (noise); zero otherwise.
    """

    T_ini: int
    N: int
    n_u: int
    n_y: int
    output_components: tuple[int, ...]
    robust: bool
    lambda_g: float
    lambda_sigma: float
    n_omega: int
    Au_theta: FloatArray
    Au_omega: FloatArray
    Ay_theta: FloatArray
    Ay_omega: FloatArray
    H_omega: FloatArray
    H_theta: FloatArray
    C_theta: FloatArray
    ini_residual_map: FloatArray
    # recovery maps
    _gamma_theta: FloatArray
    _gamma_omega: FloatArray
    _xi_theta: FloatArray
    _xi_omega: FloatArray
    _Z: FloatArray
    _ZM: FloatArray
    _sigma_theta: FloatArray
    _sigma_zeta: FloatArray
    _V: FloatArray | None

    @property
    def n_theta(self) -> int:
        """Length of ``theta = [u_ini; y_ini]``."""
        return (self.n_u + self.n_y) * self.T_ini

    def theta(self, u_ini: ArrayLike, y_ini: ArrayLike) -> FloatArray:
        """Stack the initial trajectory into ``theta``.

        Parameters
        ----------
        u_ini : array_like, shape (T_ini, n_u) or (n_u T_ini,)
            Oldest first.
        y_ini : array_like, shape (T_ini, n_y) or (n_y T_ini,)
            Oldest first (with ``output_shift=1`` the last row is the current ``y_t``).

        Returns
        -------
        ndarray, shape (n_theta,)
        """
        u = np.asarray(u_ini, dtype=np.float64).ravel()
        y = np.asarray(y_ini, dtype=np.float64).ravel()
        if u.size != self.n_u * self.T_ini or y.size != self.n_y * self.T_ini:
            raise DataError(
                f"u_ini/y_ini must have {self.T_ini} samples of {self.n_u}/{self.n_y} entries, "
                f"got sizes {u.size} and {y.size}"
            )
        return np.concatenate([u, y])

    def predict(self, theta: FloatArray, omega: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Predicted ``u_f`` (N, n_u) and ``y_sel`` (N, n_sel) for ``omega``."""
        u = self.Au_theta @ theta + self.Au_omega @ omega
        y = self.Ay_theta @ theta + self.Ay_omega @ omega
        return u.reshape(self.N, self.n_u), y.reshape(self.N, len(self.output_components))

    def regularization(self, theta: FloatArray, omega: FloatArray) -> float:
        """``lambda_g ||g||^2 + lambda_sigma ||sigma||^2`` at the optimal eliminated variables."""
        return float(
            omega @ self.H_omega @ omega
            + 2.0 * (self.H_theta @ theta) @ omega
            + theta @ self.C_theta @ theta
        )

    def recover(self, theta: FloatArray, omega: FloatArray) -> dict[str, FloatArray | None]:
        """Recover ``gamma``, ``g`` (if the data basis is stored) and ``sigma`` (ROPT).

        Returns
        -------
        dict
            ``gamma`` (r,), ``g`` (K,) or None, ``sigma`` (n_y T_ini,) (zeros for OPT).
        """
        xi = self._xi_theta @ theta + self._xi_omega @ omega
        zeta = self._gamma_omega @ omega + self._ZM @ xi
        gamma = self._gamma_theta @ theta + self._Z @ zeta
        sigma = self._sigma_theta @ theta + self._sigma_zeta @ zeta
        g = None if self._V is None else self._V @ gamma
        return {"gamma": gamma, "g": g, "sigma": sigma, "zeta": zeta}


class BehavioralModel:
    """Data-driven behavioural model ``H g = [u_ini; y_ini; u; y]`` with an SVD factorisation.

    Parameters
    ----------
    data : IOData
        Input-output data (several experiments give a mosaic Hankel matrix).
    T_ini : int
        Initial-trajectory length (at least the lag of the system).
    N : int
        Prediction horizon.
    n_x : int, optional
        Upper bound of the state dimension used by the data checks; estimated from exact data if
        omitted (0 for noisy data, where no estimate is possible).
    output_shift : {1, 0}
        Prediction indexing (module docstring). 1 (default) includes the current output in
        ``y_ini``.
    kind : {"hankel", "page"}
        Data matrix type.
    normalize : bool
        Per-channel RMS normalisation before the factorisation (a zero or round-off channel,
        see :func:`safe_deepc_gym.data.excitation.channel_scale`, is left unscaled).
    rank_rtol : float
        Relative singular-value threshold of the numerical rank (on normalised data).
    check : bool
        Run the length, persistency-of-excitation and lag checks (raise ``ValueError``
        subclasses from :mod:`safe_deepc_gym.data`).
    rank : int, optional
        Truncate the factorisation to this rank (low-rank approximation of noisy data: an LTI
        system with ``n_x`` states has rank ``n_u (T_ini + N) + n_x``; the discarded directions
        are noise). ``None``: the numerical rank.

    Attributes
    ----------
    blocks : HankelBlocks
    rank : int
    n_cols : int
    u_scale, y_scale : ndarray
    singular_values : ndarray
    """

    def __init__(
        self,
        data: IOData,
        T_ini: int,  # noqa: N803
        N: int,  # noqa: N803
        *,
        n_x: int | None = None,
        output_shift: int = 1,
        kind: Literal["hankel", "page"] = "hankel",
        normalize: bool = True,
        rank_rtol: float = 1e-9,
        check: bool = True,
        rank: int | None = None,
        relative_outputs: Sequence[int] | None = None,
    ) -> None:
        if not isinstance(data, IOData):
            raise DataError(f"data must be an IOData, got {type(data).__name__}")
        self.data = data
        self.T_ini, self.N = int(T_ini), int(N)
        self.n_u, self.n_y = data.n_u, data.n_y
        self.output_shift = int(output_shift)
        if check:
            if n_x is None:
                n_x_est = estimate_order(data, self.T_ini + self.N)
                n_x = 0 if n_x_est is None else n_x_est
            if n_x < 0:
                raise DataError(f"n_x must be >= 0, got {n_x}")
            check_length(data, self.T_ini, self.N + self.output_shift, int(n_x))
            check_persistency_of_excitation(data, self.T_ini + self.N + int(n_x))
        self.n_x = n_x
        self.blocks: HankelBlocks = hankel_blocks(
            data, self.T_ini, self.N, kind=kind, output_shift=self.output_shift
        )
        if check:
            check_lag(self.blocks)
        rel = () if relative_outputs is None else tuple(int(c) for c in relative_outputs)
        if any(not 0 <= c < self.n_y for c in rel) or len(set(rel)) != len(rel):
            raise DataError(
                f"relative_outputs {rel} must be distinct output indices in [0, {self.n_y})"
            )
        self.relative_outputs = rel
        if rel:
            Yp, Yf = self.blocks.Yp.copy(), self.blocks.Yf.copy()
            ny = self.n_y
            for c in rel:
                ref = Yp[(self.T_ini - 1) * ny + c].copy()
                Yp[c::ny] -= ref
                Yf[c::ny] -= ref
            self.blocks = replace(self.blocks, Yp=Yp, Yf=Yf)
        if normalize:
            su = np.sqrt(np.mean(data.u**2, axis=0))
            sy = np.sqrt(np.mean(data.y**2, axis=0))
            for c in rel:
                rows = np.concatenate([self.blocks.Yp[c::self.n_y].ravel(),
                                       self.blocks.Yf[c::self.n_y].ravel()])
                sy[c] = np.sqrt(np.mean(rows**2))
            # zero or round-off channels stay unscaled (no spurious ranks)
            self.u_scale = channel_scale(su)
            self.y_scale = channel_scale(sy)
        else:
            self.u_scale = np.ones(self.n_u)
            self.y_scale = np.ones(self.n_y)
        Ti, N_ = self.T_ini, self.N
        self._row_scale = np.concatenate(
            [np.tile(self.u_scale, Ti), np.tile(self.y_scale, Ti),
             np.tile(self.u_scale, N_), np.tile(self.y_scale, N_)]
        )
        Hs = self.blocks.stacked() / self._row_scale[:, None]
        U, s, V = _svd_wide(Hs)
        self.singular_values = s
        self.rank_rtol = float(rank_rtol)
        r = int(np.sum(s > rank_rtol * s[0])) if s.size and s[0] > 0 else 0
        if r == 0:
            raise DataError("the data Hankel matrix is zero: the data carry no information")
        if rank is not None:
            if int(rank) < 1:
                raise DataError(f"rank must be >= 1, got {rank}")
            r = min(r, int(rank))
        self.rank = r
        self.n_cols = self.blocks.n_cols
        self._L = U[:, :r] * s[:r]  # scaled units, H_s g = L gamma with g = V_r gamma
        self._V = None if V is None else V[:, :r]
        i0 = 0
        self._slices = {}
        for name, size in (("up", self.n_u * Ti), ("yp", self.n_y * Ti),
                           ("uf", self.n_u * N_), ("yf", self.n_y * N_)):
            self._slices[name] = slice(i0, i0 + size)
            i0 += size

    # ----------------------------------------------------------------- access
    def L_block(self, name: str) -> FloatArray:  # noqa: N802
        """Block ``"up" | "yp" | "uf" | "yf"`` of ``L`` (normalised units)."""
        return self._L[self._slices[name]]

    def predict_outputs(self, u_ini: ArrayLike, y_ini: ArrayLike, u: ArrayLike) -> FloatArray:
        """Predict ``y`` for future inputs ``u`` (least squares through the data; exact on LTI).

        Parameters
        ----------
        u_ini : (T_ini, n_u), y_ini : (T_ini, n_y), u : (N, n_u)

        Returns
        -------
        ndarray, shape (N, n_y)
        """
        rs = self._row_scale
        sl = self._slices
        y_ini = np.array(y_ini, dtype=float).reshape(self.T_ini, self.n_y)
        off = np.zeros(self.n_y)
        for c in self.relative_outputs:
            off[c] = y_ini[-1, c]
        y_ini = y_ini - off
        w = np.concatenate([
            np.asarray(u_ini, float).ravel() / rs[sl["up"]],
            y_ini.ravel() / rs[sl["yp"]],
            np.asarray(u, float).ravel() / rs[sl["uf"]],
        ])
        E = np.vstack([self.L_block("up"), self.L_block("yp"), self.L_block("uf")])
        gamma = np.linalg.lstsq(E, w, rcond=None)[0]
        y = (self.L_block("yf") @ gamma) * rs[sl["yf"]]
        return y.reshape(self.N, self.n_y) + off

    # ------------------------------------------------------------ parametrize
    def parametrize(
        self,
        *,
        robust: bool = True,
        lambda_g: float = 0.0,
        lambda_sigma: float = 1e3,
        output_components: Sequence[int] | None = None,
        lambda_g_scaling: Literal["none", "columns"] = "none",
        predictor: Literal["deepc", "least_squares"] = "deepc",
    ) -> AffineDeePC:
        """Build the exact reduced parametrisation for given regularisation weights.

        The options are documented in :meth:`_parametrize`. With ``relative_outputs`` the maps
        are composed with the re-centring, so that ``theta`` stays the absolute initial
        trajectory.

        Returns
        -------
        AffineDeePC
        """
        aff = self._parametrize(
            robust=robust, lambda_g=lambda_g, lambda_sigma=lambda_sigma,
            output_components=output_components, lambda_g_scaling=lambda_g_scaling,
            predictor=predictor,
        )
        if not self.relative_outputs:
            return aff
        Ti, nu, ny, N_ = self.T_ini, self.n_u, self.n_y, self.N
        n_theta = (nu + ny) * Ti
        T = np.eye(n_theta)
        comps = aff.output_components
        S = np.zeros((N_ * len(comps), n_theta))
        for c in self.relative_outputs:
            last = nu * Ti + (Ti - 1) * ny + c
            for k in range(Ti):
                T[nu * Ti + k * ny + c, last] -= 1.0
            if c in comps:
                j = comps.index(c)
                S[np.arange(N_) * len(comps) + j, last] = 1.0
        return replace(
            aff,
            Au_theta=aff.Au_theta @ T, Ay_theta=aff.Ay_theta @ T + S,
            H_theta=aff.H_theta @ T, C_theta=T.T @ aff.C_theta @ T,
            ini_residual_map=aff.ini_residual_map @ T,
            _gamma_theta=aff._gamma_theta @ T, _xi_theta=aff._xi_theta @ T,
            _sigma_theta=aff._sigma_theta @ T,
        )

    def _parametrize(
        self,
        *,
        robust: bool = True,
        lambda_g: float = 0.0,
        lambda_sigma: float = 1e3,
        output_components: Sequence[int] | None = None,
        lambda_g_scaling: Literal["none", "columns"] = "none",
        predictor: Literal["deepc", "least_squares"] = "deepc",
    ) -> AffineDeePC:
        """Build the exact reduced parametrisation for given regularisation weights.

        Parameters
        ----------
        robust : bool
            ROPT (12): ``y_ini + sigma = Y_p g`` with ``lambda_sigma ||sigma||^2``; OPT (11): hard
            ``Y_p g = y_ini`` (then ``lambda_sigma`` is ignored).
        lambda_g : float
            Weight of ``||g||^2`` (>= 0).
        lambda_sigma : float
            Weight of ``||sigma||^2`` (> 0 for ROPT).
        output_components : sequence of int, optional
            Output components exposed in ``y_sel`` (all by default).
        lambda_g_scaling : {"none", "columns"}
            "columns" multiplies ``lambda_g`` by the number of data columns.
        predictor : {"deepc", "least_squares"}
            "deepc" (default): (11)/(12) as written, every ``g`` consistent with the data.
            "least_squares": the future outputs are the least-squares (minimum-norm ``g``)
            prediction from ``[u_ini; y_ini; u]``: ``g = M^+ w`` with ``M`` the (scaled,
            rank-truncated) rows ``[U_p; Y_p; U_f]`` and ``w`` the data vector (gamma-DDPC with
            the innovation part set to zero, i.e. subspace predictive control). Where ``w`` lies
            in the range of ``M`` (``M`` of full row rank, or exact data) this is the limit of
            DeePC with the projection regulariser ``||(I - Pi) g||^2`` of infinite weight;
            otherwise the fit also leaves a residual on the input rows, and the applied input is
            ``u`` itself. On exact LTI data it is the same predictor as "deepc"; on noisy data
            it removes the noise directions of the Hankel matrix that the optimiser otherwise
            exploits to "predict" motion without input.
            ``omega`` is then the future input sequence (``n_u N`` variables), ``robust`` and
            ``lambda_sigma`` have no effect (the fit residual plays the role of ``sigma``).

        Returns
        -------
        AffineDeePC
        """
        if lambda_g < 0 or not np.isfinite(lambda_g):
            raise DataError(f"lambda_g must be finite and >= 0, got {lambda_g}")
        if robust and (lambda_sigma <= 0 or not np.isfinite(lambda_sigma)):
            raise DataError(f"lambda_sigma must be finite and > 0 for ROPT, got {lambda_sigma}")
        if lambda_g_scaling not in ("none", "columns"):
            raise DataError(f"lambda_g_scaling must be 'none' or 'columns', got {lambda_g_scaling}")
        comps = tuple(range(self.n_y)) if output_components is None else tuple(
            int(c) for c in output_components
        )
        if any(not 0 <= c < self.n_y for c in comps) or len(set(comps)) != len(comps):
            raise DataError(
                f"output_components {comps} must be distinct indices in [0, {self.n_y})"
            )
        if predictor not in ("deepc", "least_squares"):
            raise DataError(f"predictor must be 'deepc' or 'least_squares', got {predictor!r}")
        lam_g = float(lambda_g) * (self.n_cols if lambda_g_scaling == "columns" else 1.0)
        lam_s = float(lambda_sigma) if robust else 0.0
        Ti, N_, nu, ny = self.T_ini, self.N, self.n_u, self.n_y
        n_theta = (nu + ny) * Ti
        rs = self._row_scale
        sl = self._slices
        Lup, Lyp, Luf, Lyf = (self.L_block(k) for k in ("up", "yp", "uf", "yf"))
        # theta (physical) -> scaled initial trajectory
        d_theta = 1.0 / np.concatenate([rs[sl["up"]], rs[sl["yp"]]])
        if predictor == "least_squares":
            return self._least_squares_parametrization(comps, lam_g, d_theta)
        if robust:
            E = Lup
            P_e = np.zeros((nu * Ti, n_theta))
            P_e[:, : nu * Ti] = np.diag(d_theta[: nu * Ti])
        else:
            E = np.vstack([Lup, Lyp])
            P_e = np.diag(d_theta)
        E_pinv, Z, _ = pinv_and_null(E, self.rank_rtol)
        G_theta = E_pinv @ P_e  # gamma = G_theta theta + Z zeta
        ini_res = E @ G_theta - P_e
        # selected future rows (scaled)
        sel_rows = np.array([k * ny + c for k in range(N_) for c in comps], dtype=int)
        Lysel = Lyf[sel_rows]
        s_uf = rs[sl["uf"]]
        s_ysel = rs[sl["yf"]][sel_rows]
        M = np.vstack([Luf @ Z, Lysel @ Z])
        nz = Z.shape[1]
        if nz > 0 and M.size:
            UM, sM, VMt = np.linalg.svd(M, full_matrices=True)
            rM = int(np.sum(sM > self.rank_rtol * sM[0])) if sM[0] > 0 else 0
        else:
            UM, sM, VMt, rM = np.zeros((M.shape[0], 0)), np.zeros(0), np.zeros((nz, nz)), 0
        T_om = VMt[:rM].T / sM[:rM]  # zeta = T_om omega + ZM xi
        ZM = VMt[rM:].T
        UMr = UM[:, :rM]
        # affine maps, physical units
        Au_theta = s_uf[:, None] * (Luf @ G_theta)
        Au_omega = s_uf[:, None] * UMr[: nu * N_]
        Ay_theta = s_ysel[:, None] * (Lysel @ G_theta)
        Ay_omega = s_ysel[:, None] * UMr[nu * N_ :]
        # regularisation in zeta: zeta' P zeta + 2 (P_th theta)' zeta + theta' C0 theta
        s_yp = rs[sl["yp"]]
        P_y = np.zeros((ny * Ti, n_theta))
        P_y[:, nu * Ti :] = np.eye(ny * Ti)
        if robust:
            sig_theta = s_yp[:, None] * (Lyp @ G_theta) - P_y  # sigma = sig_theta th + B zeta
            B = s_yp[:, None] * (Lyp @ Z)
        else:
            sig_theta = np.zeros((ny * Ti, n_theta))
            B = np.zeros((ny * Ti, nz))
        P = lam_g * np.eye(nz) + lam_s * (B.T @ B)
        P_th = lam_s * (B.T @ sig_theta)
        C0 = lam_g * (G_theta.T @ G_theta) + lam_s * (sig_theta.T @ sig_theta)
        # eliminate xi
        if ZM.shape[1] > 0:
            Pxx = ZM.T @ P @ ZM
            Kx = np.linalg.pinv(Pxx, rcond=1e-12, hermitian=True)
            xi_omega = -Kx @ (ZM.T @ P @ T_om)
            xi_theta = -Kx @ (ZM.T @ P_th)
        else:
            xi_omega = np.zeros((0, rM))
            xi_theta = np.zeros((0, n_theta))
        # zeta = Zo omega + Zt theta
        Zo = T_om + ZM @ xi_omega
        Zt = ZM @ xi_theta
        H_omega = Zo.T @ P @ Zo
        H_theta = Zo.T @ (P @ Zt + P_th)
        C_theta = Zt.T @ P @ Zt + 2.0 * Zt.T @ P_th + C0
        C_theta = 0.5 * (C_theta + C_theta.T)
        return AffineDeePC(
            T_ini=Ti, N=N_, n_u=nu, n_y=ny, output_components=comps, robust=bool(robust),
            lambda_g=lam_g, lambda_sigma=lam_s, n_omega=rM,
            Au_theta=Au_theta, Au_omega=Au_omega, Ay_theta=Ay_theta, Ay_omega=Ay_omega,
            H_omega=0.5 * (H_omega + H_omega.T), H_theta=H_theta, C_theta=C_theta,
            ini_residual_map=ini_res,
            _gamma_theta=G_theta, _gamma_omega=T_om, _xi_theta=xi_theta, _xi_omega=xi_omega,
            _Z=Z, _ZM=ZM, _sigma_theta=sig_theta, _sigma_zeta=B, _V=self._V,
        )

    def _least_squares_parametrization(self, comps: tuple[int, ...], lam_g: float,
                                       d_theta: FloatArray) -> AffineDeePC:
        """``predictor="least_squares"``: ``omega = u_f``, ``gamma = W^+ [theta; u]``."""
        Ti, N_, nu, ny = self.T_ini, self.N, self.n_u, self.n_y
        n_theta = (nu + ny) * Ti
        rs, sl = self._row_scale, self._slices
        Lup, Lyp, Luf, Lyf = (self.L_block(k) for k in ("up", "yp", "uf", "yf"))
        W = np.vstack([Lup, Lyp, Luf])
        U, s, Vt = np.linalg.svd(W, full_matrices=False)
        rk = int(np.sum(s > self.rank_rtol * s[0])) if s.size and s[0] > 0 else 0
        W_pinv = Vt[:rk].T @ (U[:, :rk].T / s[:rk, None])  # (r, n_w)
        d_u = 1.0 / rs[sl["uf"]]
        G_theta = W_pinv[:, :n_theta] * d_theta  # gamma = G_theta theta + G_u u (physical)
        G_u = W_pinv[:, n_theta:] * d_u
        sel_rows = np.array([k * ny + c for k in range(N_) for c in comps], dtype=int)
        s_ysel = rs[sl["yf"]][sel_rows]
        Lysel = Lyf[sel_rows]
        n_om = nu * N_
        Ay_theta = s_ysel[:, None] * (Lysel @ G_theta)
        Ay_omega = s_ysel[:, None] * (Lysel @ G_u)
        H_omega = lam_g * (G_u.T @ G_u)
        H_theta = lam_g * (G_u.T @ G_theta)
        C_theta = lam_g * (G_theta.T @ G_theta)
        P_y = np.zeros((ny * Ti, n_theta))
        P_y[:, nu * Ti:] = np.eye(ny * Ti)
        s_yp = rs[sl["yp"]]
        sig_theta = s_yp[:, None] * (Lyp @ G_theta) - P_y
        E = np.vstack([Lup, Lyp])
        ini_res = E @ W_pinv[:, :n_theta] @ np.diag(d_theta) - np.diag(d_theta)
        r = W.shape[1]
        return AffineDeePC(
            T_ini=Ti, N=N_, n_u=nu, n_y=ny, output_components=comps, robust=True,
            lambda_g=lam_g, lambda_sigma=0.0, n_omega=n_om,
            Au_theta=np.zeros((n_om, n_theta)), Au_omega=np.eye(n_om),
            Ay_theta=Ay_theta, Ay_omega=Ay_omega,
            H_omega=0.5 * (H_omega + H_omega.T), H_theta=H_theta,
            C_theta=0.5 * (C_theta + C_theta.T), ini_residual_map=ini_res,
            _gamma_theta=G_theta, _gamma_omega=G_u, _xi_theta=np.zeros((0, n_theta)),
            _xi_omega=np.zeros((0, n_om)), _Z=np.eye(r), _ZM=np.zeros((r, 0)),
            _sigma_theta=sig_theta, _sigma_zeta=s_yp[:, None] * Lyp, _V=self._V,
        )
