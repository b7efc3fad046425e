"""Exact reduced DeePC parametrisation (the ``predictor="deepc"`` form of OPT (11) / ROPT (12)).

Every cost of (11) / (12) and of the tracking terms depends on ``g`` only through ``H g``, except
``lambda_g ||g||^2``, which is minimised, for a given ``H g``, by the ``g`` in the row space of
``H``. With the thin SVD ``H_s = U_r S_r V_r^T`` of the channel-normalised data matrix,
``g = V_r gamma`` gives ``H_s g = L gamma`` with ``L = U_r S_r`` and ``||g|| = ||gamma||``. The
equality rows of the initial trajectory (``U_p g = u_ini``, and for OPT also ``Y_p g = y_ini``)
are eliminated as ``gamma = E^+ e + Z zeta`` (``Z`` a null-space basis of ``E``, so
``||gamma||^2 = ||E^+ e||^2 + ||zeta||^2``). Only the directions of ``zeta`` that move the
constrained/costed predicted signals (future inputs and selected output components) are kept as
decision variables ``omega``; the others are minimised out in closed form (Schur complement).
The result is an :class:`~safe_deepc_gym.control.deepc.predictor.AffineDeePC` with at most
``(n_u + n_sel) N`` decision variables whatever the number of data columns. Exact up to the
numerical rank threshold.
"""

from __future__ import annotations

import numpy as np

from safe_deepc_gym._linalg import pinv_and_null
from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc.basis import DataBasis
from safe_deepc_gym.control.deepc.predictor import AffineDeePC

__all__ = ["reduced_parametrization"]


def reduced_parametrization(model: DataBasis, comps: tuple[int, ...], robust: bool,
                            lam_g: float, lam_s: float, d_theta: FloatArray) -> AffineDeePC:
    """The exact reduced parametrisation of ``model`` (module docstring).

    Parameters
    ----------
    model : DataBasis
        The factorised data.
    comps : tuple of int
        Output components exposed in ``y_sel``.
    robust : bool
        ROPT (slack on ``y_ini``) or OPT (hard ``y_ini``).
    lam_g, lam_s : float
        Effective weights of ``||g||^2`` and ``||sigma||^2`` (``lam_s = 0`` for OPT).
    d_theta : ndarray
        ``theta`` (physical) to scaled initial trajectory (diagonal).

    Returns
    -------
    AffineDeePC
    """
    Ti, N_, nu, ny = model.T_ini, model.N, model.n_u, model.n_y
    n_theta = (nu + ny) * Ti
    rs = model.row_scale
    sl = model.block_slices
    Lup, Lyp, Luf, Lyf = (model.L_block(k) for k in ("up", "yp", "uf", "yf"))
    if robust:
        E = Lup
        P_e = np.zeros((nu * Ti, n_theta))
        P_e[:, : nu * Ti] = np.diag(d_theta[: nu * Ti])
    else:
        E = np.vstack([Lup, Lyp])
        P_e = np.diag(d_theta)
    E_pinv, Z, _ = pinv_and_null(E, model.rank_rtol)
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
        rM = int(np.sum(sM > model.rank_rtol * sM[0])) if sM[0] > 0 else 0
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
        lambda_g=lam_g, lambda_sigma=lam_s, kind="deepc",
        Au_theta=Au_theta, Au_omega=Au_omega, Ay_theta=Ay_theta, Ay_omega=Ay_omega,
        H_omega=0.5 * (H_omega + H_omega.T), H_theta=H_theta, C_theta=C_theta,
        ini_residual_map=ini_res,
        _gamma_theta=G_theta, _gamma_omega=T_om, _xi_theta=xi_theta, _xi_omega=xi_omega,
        _Z=Z, _ZM=ZM, _sigma_theta=sig_theta, _sigma_zeta=B, _V=model.data_basis,
    )

