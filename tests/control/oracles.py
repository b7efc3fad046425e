"""Cross-check oracle of the tracker: problem (11)/(12) in the *direct* formulation.

The decision variable is the data vector ``g`` itself (plus ``sigma`` for ROPT and the full chain
``beta_0..beta_N``), so the QP grows with the number of data columns; the tests check that it
gives the same first input as the reduced QP the tracker solves.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.qp import INF, QpsolversQP


def direct_qp(tracker: DeePCTracker, theta: ArrayLike | None = None,
              set_index: int | None = None, y_t: ArrayLike | None = None
              ) -> tuple[QpsolversQP, Callable[[FloatArray], FloatArray]]:
    """The same problem in the *direct* formulation (decision variable ``g``), for checks.

    Variables ``[g (K); sigma (n_y T_ini, ROPT only); beta (N + 1)]`` with ``u = U_f g`` and
    ``y = Y_f g`` substituted; equality rows enter as ``l = u`` rows. Its size grows with
    the number of data columns ``K``.

    Parameters
    ----------
    theta : array_like, optional
        Initial trajectory (default: the current history).
    set_index : int, optional
        Active set (default: the current one).
    y_t : array_like, optional
        Current output (default: the last of the history).

    Returns
    -------
    qp : QpsolversQP
        Solve with ``qp.solve()`` (backend "clarabel"; change ``qp.solver_name``).
    first_inputs : callable
        Maps the solution ``x`` to the predicted inputs (N, n_u).
    """
    tr = tracker
    th = tr.current_theta() if theta is None else np.asarray(theta, float).ravel()
    j = int(tr.active_set or 0) if set_index is None else int(set_index)
    assert tr.history.y is not None or y_t is not None
    yt = tr.history.y[-1] if y_t is None else np.asarray(y_t, float).ravel()
    p = yt[list(tr.output_indices)]
    B = tr.model.blocks
    K, N, nu, ny, Ti = B.n_cols, tr.N, tr.n_u, tr.n_y, tr.T_ini
    lam_g = tr.aff.lambda_g
    ns = ny * Ti if tr.robust else 0
    nb = N + 1
    n = K + ns + nb
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices], dtype=int)
    Uf, Ysel = B.Uf, B.Yf[sel]
    Rb = np.kron(np.eye(N), tr.setup.R)
    Qb = np.kron(np.eye(N), tr.setup.Q)
    F, h = tr.tightened.qp_sets[j]
    yr = tr.qp_references[j]
    yq = tr.q_reference(j, p)
    if tr.model.relative_outputs:
        # the data are re-centred: work in coordinates relative to the last y_ini sample
        off = np.zeros(ny)
        last = th[nu * Ti:].reshape(Ti, ny)[-1]
        for c in tr.model.relative_outputs:
            off[c] = last[c]
        th = th.copy()
        th[nu * Ti:] = (th[nu * Ti:].reshape(Ti, ny) - off).ravel()
        off_sel = off[list(tr.output_indices)]
        yr, h, p, yq = yr - off_sel, h - F @ off_sel, p - off_sel, yq - off_sel
    sel_o = np.array([k * ny + c for k in range(N) for c in tr.other_outputs], dtype=int)
    Yo = B.Yf[sel_o]
    Qob = np.kron(np.eye(N), tr.setup.Q_other)
    H = np.zeros((n, n))
    H[:K, :K] = 2.0 * (lam_g * np.eye(K) + Uf.T @ Rb @ Uf + Ysel.T @ Qb @ Ysel
                       + Yo.T @ Qob @ Yo)
    if ns:
        H[K:K + ns, K:K + ns] = 2.0 * tr.lambda_sigma * np.eye(ns)
    H[K + ns + N, K + ns + N] = 2.0 * tr.beta_reg  # beta_reg on beta_N only, as reduced
    g = np.zeros(n)
    g[:K] = -2.0 * (Uf.T @ Rb @ np.tile(tr.u_ref, N) + Ysel.T @ Qb @ np.tile(yq, N)
                    + Yo.T @ Qob @ np.tile(tr.y_other_ref, N))
    g[K + ns + N] = tr.rho
    rows_C, rows_l, rows_u = [], [], []
    u_ini, y_ini = th[: nu * Ti], th[nu * Ti:]
    Ceq = np.zeros((nu * Ti, n))
    Ceq[:, :K] = B.Up
    rows_C.append(Ceq)
    rows_l.append(u_ini)
    rows_u.append(u_ini)
    Ceq = np.zeros((ny * Ti, n))
    Ceq[:, :K] = B.Yp
    if ns:
        Ceq[:, K:K + ns] = -np.eye(ns)
    rows_C.append(Ceq)
    rows_l.append(y_ini)
    rows_u.append(y_ini)
    if tr.setup.Fu.shape[0]:
        Ci = np.zeros((N * tr.setup.Fu.shape[0], n))
        Ci[:, :K] = np.kron(np.eye(N), tr.setup.Fu) @ Uf
        rows_C.append(Ci)
        rows_l.append(np.full(Ci.shape[0], -INF))
        rows_u.append(np.tile(tr.setup.fu, N))
    nf = F.shape[0]
    d = h - F @ yr
    Cy = np.zeros((N * nf, n))
    Cy[:, :K] = np.kron(np.eye(N), F) @ Ysel
    for k in range(N):
        Cy[k * nf:(k + 1) * nf, K + ns + k + 1] = -d
    rows_C.append(Cy)
    rows_l.append(np.full(N * nf, -INF))
    rows_u.append(np.tile(F @ yr, N))
    Cb = np.zeros((nb, n))
    Cb[:, K + ns:] = np.eye(nb)
    viol = F @ p - F @ yr
    pos = d > 1e-12
    c0 = float(np.max(viol[pos] / d[pos])) if np.any(pos) else 0.0
    lb = np.zeros(nb)
    lb[0] = min(max(c0, 0.0), 1.0) if c0 <= 1.0 + 1e-9 else 0.0
    rows_C.append(Cb)
    rows_l.append(lb)
    rows_u.append(np.ones(nb))
    Cm = np.zeros((N, n))
    Cm[np.arange(N), K + ns + np.arange(N) + 1] = 1.0
    Cm[np.arange(N), K + ns + np.arange(N)] = -1.0
    rows_C.append(Cm)
    rows_l.append(np.full(N, -INF))
    rows_u.append(np.zeros(N))
    qp = QpsolversQP(H, np.vstack(rows_C), np.concatenate(rows_l), np.concatenate(rows_u),
                     g, solver="clarabel")

    def first_inputs(x: FloatArray) -> FloatArray:
        return (Uf @ x[:K]).reshape(N, nu)

    return qp, first_inputs
