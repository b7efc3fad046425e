"""The tracker's QP in cvxpy's direct forms (decision variable ``g`` over all data columns).

:func:`cvxpy_direct` writes DeePC problem (11)/(12) with ``g``; :func:`cvxpy_direct_least_squares`
the least-squares predictor's problem as ``g = M^+ w``. Both take the tracker (its sets,
references, weights and model) and a log of :func:`.systems.closed_loop`, and give the first
inputs, solve times and statuses per logged state.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control import DeePCTracker

from .report import stats_ms
from .systems import Log, compare

#: cvxpy solver settings of the direct forms (tight on the direct side).
CVXPY_TIGHT: dict[str, dict[str, Any]] = {
    "OSQP": dict(eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True, warm_start=True),
    "CLARABEL": dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10),
}


#: Clarabel settings of the least-squares direct form, tightest first: a state is re-solved at
#: the next entry only if the previous one did not return "optimal" (the tolerance used is in
#: ``statuses``). 1e-10 left up to 3e-3 in the first input over 100 states, 1e-12 up to 7e-5
#: (velocity-loop quadcopter); the static KKT regularisation 1e-6 (default 1e-8, removed by the
#: iterative refinement) avoids NumericalError on the dense equality rows.
CVXPY_CLARABEL_LS: list[dict[str, Any]] = [
    dict(tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, tol_ktratio=min(1e-6, 100 * tol),
         max_iter=500, static_regularization_constant=1e-6)
    for tol in (1e-14, 1e-12, 1e-10)
]


def _step_values(tr: DeePCTracker, u_hist: FloatArray, y_hist: FloatArray, y: FloatArray,
                 active: int | None) -> tuple[FloatArray, ...]:
    """Per-step data of the direct forms, in the re-centred coordinates of the data.

    Returns ``u_ini``, ``y_ini`` (re-centred on the last sample of the relative components), the
    set reference ``y_r``, the ``Q``-term reference (``lookahead`` "carrot" on the segment from
    the measured position to ``y_r``, if the tracker has one) and ``F y_r``.
    """
    ny = tr.n_y
    oi = list(tr.output_indices)
    yh = y_hist[1:].copy()
    off = np.zeros(ny)
    for c in tr.model.relative_outputs:
        off[c] = yh[-1, c]
    yh -= off
    off_sel = off[oi]
    yr = tr.qp_references[active]
    yq = yr.copy()
    look = getattr(tr, "lookahead", None)
    if look is not None:
        p = np.asarray(y, dtype=np.float64)[oi]
        dist = float(np.linalg.norm(yr - p))
        if dist > look:
            yq = p + (look / dist) * (yr - p)
    F, _h = tr.tightened.qp_sets[active]
    return u_hist.ravel(), yh.ravel(), yr - off_sel, yq - off_sel, F @ (yr - off_sel)


def _other_terms(tr: DeePCTracker) -> tuple[tuple[int, ...], FloatArray, FloatArray]:
    """``Q_other`` term of the tracker (weights on non-position outputs), if it has one."""
    oo = tuple(getattr(tr, "other_outputs", ()) or ())
    Qo = np.asarray(tr.setup.Q_other if oo else np.zeros((0, 0)), dtype=np.float64)
    yo_ref = np.asarray(getattr(tr, "y_other_ref", np.zeros(len(oo))), dtype=np.float64)
    return oo, Qo, yo_ref


def _tracking_problem(cp: Any, tr: DeePCTracker, j: int, u: Any, y: Any, yo: Any, b: Any, yq: Any,
                      rhs: Any) -> tuple[Any, list[Any]]:
    """Objective and constraints shared by the direct forms (everything but the predictor).

    ``u`` (n_u N), ``y`` (n_pos N, re-centred) and ``yo`` (other outputs, or None) are cvxpy
    expressions of the predicted trajectory; ``b`` the full beta chain (N + 1); ``yq``, ``rhs``
    parameters (``Q``-term reference, ``F y_r``). Same sets (tightened), references, weights and
    beta regularisation as the tracker; the chain ``1 >= b_0 >= ... >= b_N >= 0`` with
    ``F y_k - b_k (h - F y_r) <= F y_r`` (the tracker keeps only ``b_N``, an exact elimination).
    """
    F, h = tr.tightened.qp_sets[j]
    d = h - F @ tr.qp_references[j]
    N, nu = tr.config.N, tr.n_u
    npos = len(tr.output_indices)
    oo, Qo, yo_ref = _other_terms(tr)
    cons = [b <= 1, b >= 0, b[1:] <= b[:-1]]
    obj = b[N] * tr.config.rho + tr.config.beta_reg * cp.square(b[N])
    for k in range(N):
        uk = u[k * nu:(k + 1) * nu]
        yk = y[k * npos:(k + 1) * npos]
        if tr.setup.Fu.shape[0]:
            cons.append(tr.setup.Fu @ uk <= tr.setup.fu)
        cons.append(F @ yk - b[k + 1] * d <= rhs)
        if np.any(tr.setup.Q):
            obj = obj + cp.quad_form(yk - yq, tr.setup.Q)
        if np.any(tr.setup.R):
            obj = obj + cp.quad_form(uk - tr.u_ref, tr.setup.R)
        if yo is not None and np.any(Qo):
            obj = obj + cp.quad_form(yo[k * len(oo):(k + 1) * len(oo)] - yo_ref, Qo)
    return obj, cons


def _solve(cp: Any, prob: Any, solver: str,
           options: dict[str, Any] | list[dict[str, Any]]) -> tuple[float, str]:
    """Solve; ``options`` a dict or a list of dicts tried in turn until one is "optimal"."""
    ladder = options if isinstance(options, list) else [options]
    t0 = time.perf_counter()
    for opts in ladder:
        try:
            prob.solve(solver=getattr(cp, solver), **opts)
            status = prob.status
        except Exception as e:  # noqa: BLE001
            status = f"error: {type(e).__name__}"
        if status == "optimal":
            if len(ladder) > 1:
                status = f"optimal (tol {opts.get('tol_gap_rel', opts.get('eps_abs'))})"
            break
    return time.perf_counter() - t0, status


def _problem(probs: dict[int, Any], build: Callable[[int], Any], active: int | None) -> Any:
    """The parametrised problem of the set ``active``, built on its first state."""
    if active is None:
        raise RuntimeError("a logged state without an active set")
    if active not in probs:
        probs[active] = build(active)
    return probs[active]


def _optimal(status: str) -> bool:
    """``status`` of :func:`_solve` is an optimal solution."""
    return status == "optimal" or status.startswith("optimal (tol")


def direct_blocks(tr: DeePCTracker) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``U_p, Y_p, U_f, Y_f`` (physical units) of the Hankel matrix the tracker's model uses.

    The data blocks themselves when the model keeps the numerical rank; with a rank truncation
    (``rank`` of the tracker, e.g. chosen by ``from_env``'s validation or cut after a stall) the
    rank-``r`` approximation of the RMS-scaled matrix (:func:`least_squares_direct_data`),
    scaled back: the reduced form works with ``L = U_r S_r`` and ``g = V_r gamma``; a component
    of ``g`` outside the span of ``V_r`` only adds to ``lambda_g ||g||^2`` (zero at the optimum
    for ``lambda_g > 0``, no effect for ``lambda_g = 0``), so it is the same problem.
    """
    m = tr.model
    B = m.blocks
    s = m.singular_values
    if m.rank >= int(np.sum(s > m.rank_rtol * s[0])):
        return B.Up, B.Yp, B.Uf, B.Yf
    D = least_squares_direct_data(tr)
    H = D["Hr"] * D["rs"][:, None]
    sl = m.block_slices
    return H[sl["up"]], H[sl["yp"]], H[sl["uf"]], H[sl["yf"]]


def cvxpy_direct(tr: DeePCTracker, log: Log, solver: str
                 ) -> tuple[FloatArray, list[float], list[str]]:
    """The tracker's DeePC QP in the direct formulation (variable g), parametrised cvxpy problem.

    Same sets (tightened), references, weights, re-centring and beta regularisation as the
    tracker (on the model's rank-truncated Hankel matrix if it has one, :func:`direct_blocks`);
    tolerances tight on the direct side (:data:`CVXPY_TIGHT`). Returns the first inputs (NaN
    where the solve did not return an optimal solution), times and statuses.
    """
    import cvxpy as cp

    Up, Yp, Uf, Yf = direct_blocks(tr)
    K, N, nu, ny, Ti = tr.model.blocks.n_cols, tr.config.N, tr.n_u, tr.n_y, tr.config.T_ini
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices])
    oo, _Qo, _ = _other_terms(tr)
    sel_o = np.array([k * ny + c for k in range(N) for c in oo], dtype=int)
    Ysel = Yf[sel]
    probs: dict[int, Any] = {}

    def build(j: int) -> Any:
        F = tr.tightened.qp_sets[j][0]
        g = cp.Variable(K)
        s = cp.Variable(ny * Ti)
        b = cp.Variable(N + 1)
        ui = cp.Parameter(nu * Ti)
        yi = cp.Parameter(ny * Ti)
        rhs = cp.Parameter(F.shape[0])  # F y_r in the (re-centred) coordinates
        yq = cp.Parameter(len(tr.output_indices))
        yo = Yf[sel_o] @ g if len(oo) else None
        obj, cons = _tracking_problem(cp, tr, j, Uf @ g, Ysel @ g, yo, b, yq, rhs)
        cons.append(Up @ g == ui)
        cons.append(Yp @ g == yi + s if tr.config.robust else Yp @ g == yi)
        obj = obj + tr.aff.lambda_g * cp.sum_squares(g)
        if tr.config.robust:
            obj = obj + tr.config.lambda_sigma * cp.sum_squares(s)
        return cp.Problem(cp.Minimize(obj), cons), (ui, yi, yq, rhs), g

    us: list[FloatArray] = []
    ts: list[float] = []
    sts: list[str] = []
    for u_hist, y_hist, y, active in log:
        prob, (ui, yi, yq, rhs), g = _problem(probs, build, active)
        ui.value, yi.value, _yr, yq.value, rhs.value = _step_values(tr, u_hist, y_hist, y, active)
        t, status = _solve(cp, prob, solver, CVXPY_TIGHT[solver])
        ts.append(t)
        sts.append(status)
        us.append((Uf @ g.value)[:nu] if _optimal(status) and g.value is not None
                  else np.full(nu, np.nan))
    return np.array(us), ts, sts


def least_squares_direct_data(tr: DeePCTracker) -> dict[str, Any]:
    """Data of the least-squares predictor's direct form, recomputed from the Hankel blocks.

    The library's reduced form
    (``safe_deepc_gym.control.deepc.least_squares.least_squares_parametrization``) works with
    ``L = U_r S_r`` of ``H_s = H / s`` (``H`` the Hankel blocks with the position components
    re-centred on the last ``y_ini`` sample of each column, ``s`` the per-channel RMS of the data,
    re-centred channels over their Hankel rows; numerical rank ``r``: singular values above
    ``rank_rtol`` times the largest) and ``W = [L_up; L_yp; L_uf]`` with the pseudo-inverse
    truncated the same way (rank ``rk``). Since ``g = V_r gamma``, ``W^+ = V_r^T M^+`` for the rows
    ``M = [U_p; Y_p; U_f]`` of the rank-``r`` approximation ``H_r = U_r S_r V_r^T`` of ``H_s``.
    """
    m = tr.model
    B = m.blocks
    nu, ny, Ti, N = tr.n_u, tr.n_y, tr.config.T_ini, tr.config.N
    su = np.sqrt(np.mean(m.data.u ** 2, axis=0))
    sy = np.sqrt(np.mean(m.data.y ** 2, axis=0))
    for c in m.relative_outputs:
        sy[c] = np.sqrt(np.mean(np.concatenate([B.Yp[c::ny].ravel(), B.Yf[c::ny].ravel()]) ** 2))
    su, sy = np.where(su > 0, su, 1.0), np.where(sy > 0, sy, 1.0)
    rs = np.concatenate([np.tile(su, Ti), np.tile(sy, Ti), np.tile(su, N), np.tile(sy, N)])
    U, s, Vt = np.linalg.svd(B.stacked() / rs[:, None], full_matrices=False)
    r = int(np.sum(s > m.rank_rtol * s[0]))
    if tr.rank is not None:
        r = min(r, int(tr.rank))
    Hr = (U[:, :r] * s[:r]) @ Vt[:r]
    n_w = (nu + ny) * Ti + nu * N
    M = Hr[:n_w]
    P, sw, Qt = np.linalg.svd(M, full_matrices=True)
    rk = int(np.sum(sw > m.rank_rtol * sw[0]))
    return {"rs": rs, "Hr": Hr, "M": M, "Pk": P[:, :rk], "Qperp": Qt[rk:].T, "r": r, "rk": rk,
            "n_w": n_w, "K": B.n_cols,
            "row_scale_matches_library": bool(np.allclose(rs, m._row_scale, rtol=1e-12, atol=0)),
            "rank_matches_library": bool(r == m.rank)}


def cvxpy_direct_least_squares(tr: DeePCTracker, log: Log, solver: str
                               ) -> tuple[FloatArray, list[float], list[str], dict[str, Any],
                                          float | None]:
    """The tracker's least-squares-predictor QP in a direct form with ``g`` over all columns.

    Variables ``g`` (K), ``u`` (n_u N), the beta chain; with ``w = [u_ini; y_ini; u] / s``
    (re-centred, scaled) the predictor is ``P_k^T (M g - w) = 0`` (normal equations of the rank-
    ``rk`` fit) and ``Q_perp^T g = 0`` (``g`` in the row space of ``M``: minimum norm), i.e.
    ``g = M^+ w``; ``y = s_yf Y_f g`` from the same rank-``r`` matrix; ``lambda_g ||g||^2``.
    Returns the first inputs (NaN where not optimal), times, statuses, the data of
    :func:`least_squares_direct_data` and the largest relative fit residual
    ``||M g - w|| / ||w||``.
    """
    import cvxpy as cp

    D = least_squares_direct_data(tr)
    nu, ny, Ti, N = tr.n_u, tr.n_y, tr.config.T_ini, tr.config.N
    n_th, n_w = (nu + ny) * Ti, D["n_w"]
    rs, Hr, M = D["rs"], D["Hr"], D["M"]
    oo, _Qo, _ = _other_terms(tr)
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices])
    sel_o = np.array([k * ny + c for k in range(N) for c in oo], dtype=int)
    Yf = Hr[n_w:] * rs[n_w:, None]  # physical units
    s_w = rs[:n_w]
    probs: dict[int, Any] = {}

    def build(j: int) -> Any:
        F = tr.tightened.qp_sets[j][0]
        g = cp.Variable(D["K"])
        u = cp.Variable(nu * N)
        b = cp.Variable(N + 1)
        th = cp.Parameter(n_th)  # [u_ini; y_ini], re-centred and scaled
        rhs = cp.Parameter(F.shape[0])
        yq = cp.Parameter(len(tr.output_indices))
        w = cp.hstack([th, cp.multiply(1.0 / s_w[n_th:], u)])
        yo = Yf[sel_o] @ g if len(oo) else None
        obj, cons = _tracking_problem(cp, tr, j, u, Yf[sel] @ g, yo, b, yq, rhs)
        cons += [D["Pk"].T @ (M @ g) == D["Pk"].T @ w, D["Qperp"].T @ g == 0]
        obj = obj + tr.aff.lambda_g * cp.sum_squares(g)
        return cp.Problem(cp.Minimize(obj), cons), (th, yq, rhs), g, u

    us: list[FloatArray] = []
    ts: list[float] = []
    sts: list[str] = []
    fit: list[float] = []
    for u_hist, y_hist, y, active in log:
        prob, (th, yq, rhs), g, u = _problem(probs, build, active)
        ui, yi, _yr, yq.value, rhs.value = _step_values(tr, u_hist, y_hist, y, active)
        th.value = np.concatenate([ui, yi]) / s_w[:n_th]
        opts = CVXPY_CLARABEL_LS if solver == "CLARABEL" else CVXPY_TIGHT[solver]
        t, status = _solve(cp, prob, solver, opts)
        ts.append(t)
        sts.append(status)
        if _optimal(status) and u.value is not None:
            us.append(u.value[:nu].copy())
            wv = np.concatenate([th.value, u.value / s_w[n_th:]])
            fit.append(float(np.linalg.norm(M @ g.value - wv) / np.linalg.norm(wv)))
        else:
            us.append(np.full(nu, np.nan))
    return np.array(us), ts, sts, D, (max(fit) if fit else None)


def cvxpy_entry(cu: FloatArray, ct: list[float], sts: list[str], ours_u: FloatArray,
                ours_t: list[float], ours_ok: np.ndarray, options: Any) -> dict[str, Any]:
    """JSON entry of a cvxpy comparison."""
    ok = np.all(np.isfinite(cu), axis=1)
    return {
        **stats_ms(ct[1:]),
        **compare(cu, ok, ours_u, ours_ok),
        "speedup_vs_ours_median": float(np.median(ct[1:]) / np.median(ours_t[1:])),
        "n_failed": int((~ok).sum()),
        "statuses": dict(Counter(sts)),
        "options": options,
    }
