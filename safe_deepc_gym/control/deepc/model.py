"""Behavioural model from data: Hankel blocks, channel normalisation, SVD factorisation.

Behavioural model (Sec. 2.1, 5.1): with the Hankel blocks ``H = [U_p; Y_p; U_f; Y_f]`` of the
data, ``(u_ini, y_ini, u, y)`` is a trajectory iff ``H g = [u_ini; y_ini; u; y]`` for some ``g``.

Prediction indexing (``output_shift``, see :mod:`safe_deepc_gym.data.hankel`): the default
``output_shift=1`` uses ``u_ini = [u_{t-T_ini}, ..., u_{t-1}]`` and
``y_ini = [y_{t-T_ini+1}, ..., y_t]`` -- *the measured current output y_t is part of the initial
trajectory* -- and predicts ``y = [y_{1|t}, ..., y_{N|t}]`` after ``u = [u_{0|t}, ..., u_{N-1|t}]``.
This needs a strictly proper system (``D = 0``, true for position outputs of robots). With
``output_shift=0`` (the paper's literal indexing, any ``D``) ``y_ini`` ends at ``y_{t-1}`` and
``y = [y_{0|t}, ..., y_{N-1|t}]``.

Scaling. Data are normalised per channel (RMS) before the SVD so that long or badly excited data
sets stay well conditioned; every map built from the factorisation is in physical units.
``||g||^2`` does not depend on this row scaling. It does depend on the number of columns ``K``:
for a fixed trajectory the minimum-norm ``g`` shrinks like ``1/K`` in ``||g||^2`` (``H H^T``
grows like ``K``). ``lambda_g_scaling="columns"`` therefore multiplies ``lambda_g`` by ``K`` so
that one value of ``lambda_g`` ("per column") has the same effect for any data length; the
default ``"none"`` is the paper's literal ``lambda_g ||g||^2``.

:meth:`BehavioralModel.parametrize` returns the exact reduced parametrisation
(:mod:`~safe_deepc_gym.control.deepc.reduction`) or the least-squares one
(:mod:`~safe_deepc_gym.control.deepc.least_squares`) as an
:class:`~safe_deepc_gym.control.deepc.predictor.AffineDeePC`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc.least_squares import least_squares_parametrization
from safe_deepc_gym.control.deepc.predictor import AffineDeePC
from safe_deepc_gym.control.deepc.reduction import reduced_parametrization
from safe_deepc_gym.data.excitation import (
    channel_scale,
    check_lag,
    check_length,
    check_persistency_of_excitation,
    estimate_order,
)
from safe_deepc_gym.data.hankel import HankelBlocks, hankel_blocks
from safe_deepc_gym.data.iodata import DataError, IOData

__all__ = ["BehavioralModel"]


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

    @property
    def row_scale(self) -> FloatArray:
        """Per-row scale of ``[U_p; Y_p; U_f; Y_f]`` (the channel RMS values, tiled)."""
        return self._row_scale

    @property
    def block_slices(self) -> dict[str, slice]:
        """Rows of the blocks ``"up" | "yp" | "uf" | "yf"`` in the stacked data matrix."""
        return self._slices

    @property
    def data_basis(self) -> FloatArray | None:
        """``V_r`` (``g = V_r gamma``), ``None`` when too large to store."""
        return self._V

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
        """Build the affine parametrisation for given regularisation weights.

        With ``relative_outputs`` the maps are composed with the re-centring, so that ``theta``
        stays the absolute initial trajectory.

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
        rs, sl = self._row_scale, self._slices
        # theta (physical) -> scaled initial trajectory
        d_theta = 1.0 / np.concatenate([rs[sl["up"]], rs[sl["yp"]]])
        if predictor == "least_squares":
            aff = least_squares_parametrization(self, comps, lam_g, d_theta)
        else:
            aff = reduced_parametrization(self, comps, robust, lam_g, lam_s, d_theta)
        return self._recentred(aff) if self.relative_outputs else aff

    def _recentred(self, aff: AffineDeePC) -> AffineDeePC:
        """Compose the maps with the re-centring of ``relative_outputs`` (absolute ``theta``)."""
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

