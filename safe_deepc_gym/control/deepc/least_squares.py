"""Least-squares prediction (``predictor="least_squares"``): subspace predictive control.

The future outputs are the least-squares (minimum-norm ``g``) prediction from
``[u_ini; y_ini; u]``: ``g = M^+ w`` with ``M`` the scaled, rank-truncated rows
``[U_p; Y_p; U_f]`` and ``w`` the data vector (gamma-DDPC with the innovation part set to zero).
Where ``w`` lies in the range of ``M`` this is the limit of DeePC with the projection regulariser
``||(I - Pi) g||^2`` of infinite weight. ``omega`` is the future input sequence (``n_u N``
variables); the fit residual on ``y_ini`` plays the role of ``sigma``.
"""

from __future__ import annotations

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc.basis import DataBasis
from safe_deepc_gym.control.deepc.predictor import AffineDeePC

__all__ = ["least_squares_parametrization"]


def least_squares_parametrization(model: DataBasis, comps: tuple[int, ...], lam_g: float,
                                  d_theta: FloatArray) -> AffineDeePC:
    """``predictor="least_squares"``: ``omega = u_f``, ``gamma = W^+ [theta; u]``."""
    Ti, N_, nu, ny = model.T_ini, model.N, model.n_u, model.n_y
    n_theta = (nu + ny) * Ti
    rs, sl = model.row_scale, model.block_slices
    Lup, Lyp, Luf, Lyf = (model.L_block(k) for k in ("up", "yp", "uf", "yf"))
    W = np.vstack([Lup, Lyp, Luf])
    U, s, Vt = np.linalg.svd(W, full_matrices=False)
    rk = int(np.sum(s > model.rank_rtol * s[0])) if s.size and s[0] > 0 else 0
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
        lambda_g=lam_g, lambda_sigma=0.0, kind="deepc",
        Au_theta=np.zeros((n_om, n_theta)), Au_omega=np.eye(n_om),
        Ay_theta=Ay_theta, Ay_omega=Ay_omega,
        H_omega=0.5 * (H_omega + H_omega.T), H_theta=H_theta,
        C_theta=0.5 * (C_theta + C_theta.T), ini_residual_map=ini_res,
        _gamma_theta=G_theta, _gamma_omega=G_u, _xi_theta=np.zeros((0, n_theta)),
        _xi_omega=np.zeros((0, n_om)), _Z=np.eye(r), _ZM=np.zeros((r, 0)),
        _sigma_theta=sig_theta, _sigma_zeta=s_yp[:, None] * Lyp, _V=model.data_basis,
    )

