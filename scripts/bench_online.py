"""Online per-step timing of the DeePC tracker (OPT/ROPT) and cross-checks; prints JSON.

Per-step time = QP data update + solve (``setup_time + solve_time`` of the diagnostics), and the
whole ``predict`` call (``total``). Configurations (synthetic LTI systems of the paper's sizes, with
output noise so that the Hankel matrices have full rank, the worst case for the reduced size):

* mecanum-like: n_u=2, n_y=2, T_ini=20, N=10, T=200, U = {|v_x| + |v_y| <= 1};
* quadcopter-like: n_u=4, n_y=12, T_ini=10, N=10, T=246, thrust deviations from hover in
  U = [-2.4525, 2.4525]^4, 3 position outputs.

Real env configurations (data collected through the env, plan and tracker options as
``safe-deepc demo`` does, :data:`~safe_deepc_gym.experiments.demo.DEMO_SETTINGS`): ``env_mecanum``
(SafeDeePC-Mecanum-v0, 5 mm noise, box sets, ROPT) and ``env_quadcopter``
(SafeDeePC-Quadcopter-v0 linear, OPT with ``predictor="least_squares"``, and the demo's
``Q``/``R``/``u_ref``/``Q_other``/``lookahead`` terms); per-step times of the
closed loop with the persistent ProxQP solver (``solver="proxsuite"``), the warm-started
active-set solver (:class:`~safe_deepc_gym.control.ActiveSetDenseQP`) and the persistent DAQP
model (:class:`~safe_deepc_gym.control.DaqpDenseQP`, the tracker's default) measured side by side
in the same run (``*_daqp`` rows; ``*_daqp_replay`` / ``replay_daqp``: DAQP on the active set's
logged states, first-input difference), and the scaling of the reduced form's per-step time with
the number of data columns (mosaic data).

Cross-checks. Each one solves the SAME optimisation problem written two ways, on the SAME states:
a closed loop is logged (history, current output, active set), and every solver is *replayed* on
the logged states (``replay``), so no solver's trajectory depends on its own earlier answers. The
replayed trackers keep their model (:data:`FIXED_MODEL`: no stall detection, whose rank cut
would change the problem in the middle of a replay), and the direct forms use that model. Each
replayed step starts without the tracker's fallback state (``tracker.fallback``), and a step on
which the
tracker did not accept the backend's solution (not solved, primal residual > ``primal_tol``, input
outside ``U``: the tracker would apply a fallback input) is counted in ``n_not_solved`` and left
out of ``max_first_input_diff``. ``max_first_input_diff`` is the largest ``|u_0 - u_0^ours|``
(first optimal input) over the compared states, against our active-set solution (KKT-certified);
``agrees`` means every state solved and ``max_first_input_diff <= 1e-4`` (:data:`AGREE_TOL`).

* ``cvxpy_OSQP`` / ``cvxpy_CLARABEL`` (synthetic ROPT, ``env_mecanum``): the tracker's DeePC
  problem (11)/(12) in the *direct* formulation, decision variable ``g`` over all data columns
  (``U_p g = u_ini``, ``Y_p g = y_ini (+ sigma)``, ``u = U_f g``, ``y = Y_f g``,
  ``lambda_g ||g||^2``, the full monotone beta chain), as a parametrised cvxpy problem, versus the
  exact reduced QP of :mod:`safe_deepc_gym.control.deepc` (``cvxpy_direct``, :data:`CVXPY_TIGHT`).
* ``env_quadcopter`` ``cvxpy_OSQP`` / ``cvxpy_CLARABEL``: the tracker uses
  ``predictor="least_squares"``, whose reduced form is ``u_f = omega`` and
  ``gamma = W^+ [theta; u_f]`` with ``W = [L_up; L_yp; L_uf]`` (``L = U_r S_r`` of the RMS-scaled,
  re-centred Hankel matrix truncated at its numerical rank ``r``; ``W^+`` truncated at ``rk``),
  ``y_f = s_y L_yf gamma`` and ``lambda_g ||gamma||^2``. With ``g = V_r gamma`` this is exactly
  ``g = M^+ w``: the *minimum-norm least-squares* solution of ``M g = w`` with ``M`` the rows
  ``[U_p; Y_p; U_f]`` of the scaled rank-``r`` Hankel matrix and ``w = [u_ini; y_ini; u_f]`` scaled
  and re-centred. The direct form (``cvxpy_direct_least_squares``) keeps ``g`` (all data columns)
  and ``u_f`` as variables with ``P_k^T (M g - w) = 0`` (normal equations: the fit residual is
  orthogonal to the range of ``M``, ``P_k`` its ``rk`` left singular vectors) and
  ``Q_perp^T g = 0`` (``g`` in the row space of ``M``, i.e. minimum norm), ``y_f = Y_f g``,
  ``lambda_g ||g||^2``. The data scaling, rank truncation and re-centring are recomputed in the
  script (``least_squares_direct_data``; scaling and rank are checked against the library's).
  Clarabel runs at 1e-14 (:data:`CVXPY_CLARABEL_LS`, looser only where it cannot reach it, counted
  in ``statuses``), OSQP as in :data:`CVXPY_TIGHT`. Here ``M`` does not have full row rank
  (``rank_M`` < ``rows_M``), so the equality ``[U_p; Y_p; U_f] g = w`` (plus minimum norm) is the
  same problem only where ``w`` lies in the range of ``M``; on the linear env's logged states it
  does (``max_rel_fit_residual`` ~1e-13), on noisy data it need not. The earlier comparison of
  this config through ``predictor="deepc"`` ROPT (a different problem, on both sides) is kept as
  ``cvxpy_deepc_ROPT_*`` on the first 30 states.
* ``qpsolvers_reduced``: every installed qpsolvers backend on the tracker's reduced QP (synthetic
  ROPT; always through the qpsolvers slow path ``QpsolversQP``, also for a name the library
  handles itself such as ``"daqp"``), with tight settings appropriate to each backend
  (:data:`QPSOLVERS_TIGHT`, reasons in :data:`QPSOLVERS_NOTES`); the default tolerances are kept
  as ``default_tolerances`` for the record. The reduced QP of the pure objective is nearly flat
  (``reduced_qp_hessian``: smallest eigenvalue ~1e-7 relative to the largest), so a residual
  ``eps`` moves the first input by up to ``~eps / eig_min``: default tolerances (and HiGHS'
  default ``qp_regularization_value = 1e-7``, ProxQP's default proximal ``rho = 1e-6``, OSQP's
  default polishing ``delta = 1e-6``) differ by 0.03-1 in the first input.
* ``replay_proxsuite_eps1e-10`` (env configs): the persistent ProxQP solver of the tracker at
  ``eps_abs = 1e-10`` versus the active set, same states.

``predict`` (what a user calls, through the public API; ``--predict`` runs only this section,
the full run ends with it): ``env = gym.make(env_id)`` with the env's defaults (mecanum: 5 mm
measurement noise; quadcopter: noise-free), ``policy = DeePCTracker.from_env(env, seed=0)`` with
its defaults (mecanum T_ini 20, N 10, ROPT; quadcopter T_ini 10, N 10; DAQP), closed-loop
episodes ``env.reset(seed=k)`` / ``policy.reset()`` / ``policy.predict(obs,
output=info["output"])`` / ``env.step`` / ``policy.observe(info["applied_action"],
info["output"])`` until the episode terminates, truncates or succeeds. Per config: count,
median, p95, p99 and max (ms) of the ``predict`` wall time (``time.perf_counter`` around the
call only: every call, also the first of an episode and the calls that rebuilt the model after a
stall, reported separately too, and ``steady_calls``: the others), of the QP solve inside it
(``solve_time``) and of the QP data update + solve (``setup_time + solve_time``) from
``policy.last_diagnostics``, and ``ratio_predict_median_over_qp_solve_median``; then the same
problem as a parametrised cvxpy direct form (the cross-checks' :func:`cvxpy_direct` /
:func:`cvxpy_direct_least_squares`, on the tracker as it was for each call, rank-truncated blocks
where the model is) on the first logged states: its times, agreement with the first input
``predict`` returned and ``ratio_cvxpy_median_over_predict_median``. ``cvxpy_yardstick``
(:func:`cvxpy_yardstick`): a fixed cvxpy DeePC step measured in the same run, to scale absolute
times on a slower or loaded machine (``predict_median_over_yardstick``). ``planning_yardstick``:
the yardstick of ``scripts/bench_planning.py`` (:func:`bench_planning.yardstick`, cvxpy Algorithm
1 per set on six_obstacles, about 13 ms on a quiet reference machine), measured after the
section, and per config ``planning_yardstick_during``: the same yardstick sampled once every
:data:`YARDSTICK_EVERY` ``predict`` calls between the calls (:class:`bench_planning.Yardstick`;
this machine's speed drifts by up to 2x within minutes, so a yardstick taken before or after
can miss the speed the calls ran at), and ``scaled``: the ``predict`` median and p99, the solve
and the update + solve medians times ``13 ms / planning_yardstick_during`` (the issue's
scaling), with the issue's bar and
whether it is met (``bar``: ``predict`` median and p99 and, where the cvxpy step was measured,
``cvxpy OSQP median / predict median``). ``load_average``: ``os.getloadavg()`` before and after
the section (other processes share the 2 cores). ``--skip-cvxpy`` leaves out the cvxpy
comparisons and the cvxpy yardstick (quick iterations; a results file keeps them).
``--baseline TREE``: ``baseline``, the same configs with the ``DeePCTracker`` of another source
tree (e.g. the main branch, imported beside this one, :func:`baseline_policies`) and this
tree's in lockstep in one process, both ``predict`` calls of a step timed in alternating order
(:func:`predict_lockstep`): their medians, p99, ratios and whether every action was identical.

BLAS threads are limited to 1 before numpy is imported (the QPs are tiny; with 2 cores the
default thread pool adds milliseconds to the p95).

Usage: ``python scripts/bench_online.py [--steps 200] [--quick] [--predict] [--skip-cvxpy]
[--baseline TREE] [--out PATH]``.
The JSON goes to stdout; a full run (neither ``--quick`` nor ``--predict``) also writes it to
``docs/results/bench_online.json``, other runs only to ``--out PATH``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections import Counter  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from safe_deepc_gym._typing import FloatArray  # noqa: E402
from safe_deepc_gym.control import DeePCTracker  # noqa: E402
from safe_deepc_gym.data import IOData, excitation_signal  # noqa: E402
from safe_deepc_gym.geometry import Polytope  # noqa: E402

warnings.filterwarnings("ignore")

#: Largest first-input difference for two solutions of the same problem to "agree".
AGREE_TOL = 1e-4

#: Tight settings per qpsolvers backend for the reduced QP (names as qpsolvers forwards them).
QPSOLVERS_TIGHT: dict[str, dict] = {
    # interior point: gap/feasibility 1e-14, and a static KKT regularisation (default 1e-8) far
    # below the Hessian's smallest eigenvalue, removed by tight iterative refinement
    "clarabel": dict(tol_gap_abs=1e-14, tol_gap_rel=1e-14, tol_feas=1e-14, tol_ktratio=1e-12,
                     max_iter=500, static_regularization_constant=1e-13,
                     iterative_refinement_reltol=1e-16, iterative_refinement_abstol=1e-16,
                     iterative_refinement_max_iter=50),
    # proximal ALM: absolute residuals 1e-12 and a proximal weight rho (default 1e-6) below the
    # Hessian's smallest eigenvalue
    "proxqp": dict(eps_abs=1e-12, eps_rel=0.0, rho=1e-9, max_iter=100000),
    # ADMM + polishing: 1e-10 absolute, then the polishing KKT solve with a small regularisation
    # delta (default 1e-6) and enough refinement steps (default 3) to remove it
    "osqp": dict(eps_abs=1e-10, eps_rel=0.0, polishing=True, delta=1e-10, polish_refine_iter=200,
                 max_iter=1000000),
    # active set: no Hessian regularisation (default qp_regularization_value 1e-7), 1e-10
    # feasibility/optimality tolerances
    "highs": dict(qp_regularization_value=0.0, primal_feasibility_tolerance=1e-10,
                  dual_feasibility_tolerance=1e-10, optimality_tolerance=1e-10),
    # first order (Douglas-Rachford + Anderson acceleration): 1e-12 and many iterations
    "scs": dict(eps_abs=1e-12, eps_rel=1e-12, max_iters=1000000),
    # dual active set (exact linear algebra): primal tolerance 1e-10 (default 1e-6)
    "daqp": dict(primal_tol=1e-10, dual_tol=1e-12),
    # Goldfarb-Idnani dual active set: no tolerance settings
    "quadprog": {},
}

#: Why each backend's defaults are not enough on this QP (measured with this script).
QPSOLVERS_NOTES: dict[str, str] = {
    "clarabel": "defaults tol_gap 1e-8: objective-level accuracy; on the flat directions the "
                "first input then moves by ~1e-2; 1e-12 gives ~2e-4, 1e-14 with static "
                "regularisation 1e-13 agrees",
    "proxqp": "default proximal rho 1e-6 exceeds the Hessian's smallest eigenvalue: inaccurate "
              "solutions and spurious PRIMAL_INFEASIBLE; eps_abs 1e-10 alone: ~5e-4",
    "osqp": "defaults eps 1e-3: rejected steps (primal residual > 1e-5, tracker fallback); "
            "polishing with the default delta 1e-6 and 3 refinement steps is off by ~1e-3",
    "highs": "default qp_regularization_value 1e-7 adds 1e-7 I to a Hessian whose smallest "
             "eigenvalue is ~1e-7: first input off by ~0.1-0.4",
    "scs": "defaults eps 1e-4 (first order): rejected steps and ~1 differences; 1e-10 is "
           "not enough on the quadcopter-like QP (~1e-3)",
    "daqp": "dual active set: the defaults already agree (exact solve on the active set)",
    "quadprog": "dual active set without tolerances: agrees as it is",
}

#: cvxpy solver settings of the direct forms (tight on the direct side).
CVXPY_TIGHT: dict[str, dict] = {
    "OSQP": dict(eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True, warm_start=True),
    "CLARABEL": dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10),
}

#: Clarabel settings of the least-squares direct form, tightest first: a state is re-solved at
#: the next entry only if the previous one did not return "optimal" (the tolerance used is in
#: ``statuses``). 1e-10 left up to 3e-3 in the first input over 100 states, 1e-12 up to 7e-5
#: (velocity-loop quadcopter); the static KKT regularisation 1e-6 (default 1e-8, removed by the
#: iterative refinement) avoids NumericalError on the dense equality rows.
CVXPY_CLARABEL_LS = [
    dict(tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, tol_ktratio=min(1e-6, 100 * tol),
         max_iter=500, static_regularization_constant=1e-6)
    for tol in (1e-14, 1e-12, 1e-10)
]


def stats_ms(v):
    a = np.asarray(v) * 1e3
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)),
            "max_ms": float(np.max(a))}


# ----------------------------------------------------------------- systems
def mecanum_system():
    dt = 0.1
    # velocity-commanded base with a first-order motor lag: x = (p, v), y = p
    a = 0.6
    A = np.block([[np.eye(2), dt * np.eye(2)], [np.zeros((2, 2)), a * np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), (1 - a) * np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    U = Polytope(np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]), np.ones(4))
    plan = SimpleNamespace(
        sets=[Polytope.from_bounds([-0.2, -0.2], [3.0, 0.6]),
              Polytope.from_bounds([2.5, -0.2], [3.3, 1.5]),
              Polytope.from_bounds([3.2, 1.1], [3.4, 1.3])],
        references=np.array([[2.75, 0.3], [3.25, 1.2]]),
    )
    return dict(name="mecanum", A=A, B=B, C=C, U=U, plan=plan, T_ini=20, N=10, T=200,
                noise=1e-3, u_eq=np.zeros(2), n_x=4, out_idx=(0, 1))


def quad_system():
    dt = 0.01
    g = 9.81
    # linearised hover: position/velocity/attitude/rate (12 states), thrust deviations (4)
    A = np.eye(12)
    A[0:3, 3:6] = dt * np.eye(3)
    A[3, 7] = dt * g
    A[4, 6] = -dt * g
    A[6:9, 9:12] = dt * np.eye(3)
    mix = np.array([[1, 1, 1, 1], [0, -1, 0, 1], [1, 0, -1, 0], [-1, 1, -1, 1.0]])
    B = np.zeros((12, 4))
    B[5] = dt * mix[0] / 1.0
    B[9:12] = dt * np.diag([4.0, 4.0, 2.0]) @ mix[1:]
    # stabilising state feedback to emulate closed-loop data (the paper's "controlled quadcopter")
    from scipy.linalg import solve_discrete_are
    P = solve_discrete_are(A, B, np.eye(12), np.eye(4))
    K = np.linalg.solve(B.T @ P @ B + np.eye(4), B.T @ P @ A)
    Acl = A - B @ K
    C = np.eye(12)
    hover = 9.81 / 4
    U = Polytope.from_bounds(np.full(4, -hover), np.full(4, hover))  # deviations from hover
    plan = SimpleNamespace(
        sets=[Polytope.from_bounds([-0.2, -0.2, -0.2], [3.0, 0.6, 0.6]),
              Polytope.from_bounds([2.5, -0.2, -0.2], [3.3, 1.5, 1.5]),
              Polytope.from_bounds([3.2, 1.1, 1.1], [3.3, 1.2, 1.2])],
        references=np.array([[2.75, 0.3, 0.3], [3.25, 1.15, 1.15]]),
    )
    return dict(name="quadcopter", A=Acl, B=B, C=C, U=U, plan=plan, T_ini=10, N=10, T=246,
                noise=1e-4, u_eq=np.zeros(4), n_x=12, out_idx=(0, 1, 2))


def make_data(cfg, T, seed=0, experiments=1):
    rng = np.random.default_rng(seed)
    datas = []
    per = T // experiments
    for e in range(experiments):
        us = excitation_signal(cfg["U"], per, "uniform", seed=seed + e)
        x = np.zeros(cfg["A"].shape[0])
        ys = []
        for u in us:
            ys.append(cfg["C"] @ x + cfg["noise"] * rng.standard_normal(cfg["C"].shape[0]))
            x = cfg["A"] @ x + cfg["B"] @ u
        datas.append(IOData(us, np.array(ys), 0.1))
    return datas[0] if experiments == 1 else IOData.concatenate(datas)


#: The cross-checks' trackers keep their model: no stall detection, so no rank cut during a
#: replay (a cut changes the problem mid-replay, and the direct form uses one model for all).
FIXED_MODEL = {"stall_steps": None, "stall_time": None}


def tracker(cfg, data, robust, solver="proxsuite", **kw):
    return DeePCTracker(
        data, cfg["plan"], T_ini=cfg["T_ini"], N=cfg["N"], robust=robust,
        lambda_g=1e-2 if robust else 0.0, lambda_sigma=1e4, input_set=cfg["U"],
        output_indices=cfg["out_idx"], stop_input=cfg["u_eq"], n_x=cfg["n_x"], solver=solver,
        check_data=kw.pop("check_data", True), **kw,
    )


def closed_loop(cfg, tr, steps, seed=1):
    rng = np.random.default_rng(seed)
    x = np.zeros(cfg["A"].shape[0])
    log = []
    for _ in range(steps):
        y = cfg["C"] @ x + cfg["noise"] * rng.standard_normal(cfg["C"].shape[0])
        u, _ = tr.predict(None, output=y)
        # the history used by this solve (unchanged until the next predict)
        u_hist, y_hist = tr.history.u.copy(), tr.history.y.copy()
        log.append((u_hist, y_hist, y, tr.active_set))
        x = cfg["A"] @ x + cfg["B"] @ u
    D = tr.diagnostics[1:]  # skip the cold first solve
    return {
        "update_plus_solve": stats_ms([d.setup_time + d.solve_time for d in D]),
        "total_predict": stats_ms([d.total_time for d in D]),
        "iterations_median": float(np.median([d.iterations for d in D])),
        "n_omega": tr.aff.n_omega, "n_var": tr.n_var, "n_con": tr.n_con,
        "stats": dict(tr.stats),
        "final_set": tr.active_set,
    }, log


def replay(tr, log):
    """Same states as a logged run.

    Returns the first inputs, the per-step update+solve times and whether the tracker accepted
    the solver's solution on each state (``False``: it applied a fallback input instead). The
    tracker's fallback state is cleared before every replayed state, so a failed solve never
    reuses the optimal sequence of the previously *replayed* state.
    """
    us, ts, ok = [], [], []
    for u_hist, y_hist, y, active in log:
        tr.set_history(u_hist, y_hist)
        tr.switcher.active = active
        tr.fallback.reset()
        u, _ = tr.predict(None, output=y)
        d = tr.last_diagnostics
        us.append(u)
        ts.append(d.setup_time + d.solve_time)
        ok.append(d.fallback is None)
    return np.array(us), ts, np.array(ok, dtype=bool)


def compare(u, ok, ours_u, ours_ok, tol=AGREE_TOL):
    """First-input comparison on the states where both sides solved."""
    both = ok & ours_ok
    diff = float(np.max(np.abs(u[both] - ours_u[both]))) if both.any() else None
    return {"max_first_input_diff": diff, "n_compared": int(both.sum()),
            "n_not_solved": int((~ok).sum()),
            "agrees": bool(diff is not None and diff <= tol and ok.all() and ours_ok.all())}


def reduced_hessian(tr):
    """Eigenvalues of the reduced QP's Hessian as the solver sees it (objective scaled)."""
    ev = np.linalg.eigvalsh(tr.hessian)
    return {"eig_min": float(ev[0]), "eig_max": float(ev[-1]),
            "condition": float(ev[-1] / ev[0]) if ev[0] > 0 else None}


# ----------------------------------------------------------------- cvxpy
def _step_values(tr, u_hist, y_hist, y, active):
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


def _other_terms(tr):
    """``Q_other`` term of the tracker (weights on non-position outputs), if it has one."""
    oo = tuple(getattr(tr, "other_outputs", ()) or ())
    Qo = np.asarray(tr.setup.Q_other if oo else np.zeros((0, 0)), dtype=np.float64)
    yo_ref = np.asarray(getattr(tr, "y_other_ref", np.zeros(len(oo))), dtype=np.float64)
    return oo, Qo, yo_ref


def _tracking_problem(cp, tr, j, u, y, yo, b, yq, rhs):
    """Objective and constraints shared by the direct forms (everything but the predictor).

    ``u`` (n_u N), ``y`` (n_pos N, re-centred) and ``yo`` (other outputs, or None) are cvxpy
    expressions of the predicted trajectory; ``b`` the full beta chain (N + 1); ``yq``, ``rhs``
    parameters (``Q``-term reference, ``F y_r``). Same sets (tightened), references, weights and
    beta regularisation as the tracker; the chain ``1 >= b_0 >= ... >= b_N >= 0`` with
    ``F y_k - b_k (h - F y_r) <= F y_r`` (the tracker keeps only ``b_N``, an exact elimination).
    """
    F, h = tr.tightened.qp_sets[j]
    d = h - F @ tr.qp_references[j]
    N, nu = tr.N, tr.n_u
    npos = len(tr.output_indices)
    oo, Qo, yo_ref = _other_terms(tr)
    cons = [b <= 1, b >= 0, b[1:] <= b[:-1]]
    obj = b[N] * tr.rho + tr.beta_reg * cp.square(b[N])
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


def _solve(cp, prob, solver, options):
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


def _optimal(status):
    return status == "optimal" or status.startswith("optimal (tol")


def direct_blocks(tr):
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


def cvxpy_direct(cfg, tr, log, solver):
    """The tracker's DeePC QP in the direct formulation (variable g), parametrised cvxpy problem.

    Same sets (tightened), references, weights, re-centring and beta regularisation as the
    tracker (on the model's rank-truncated Hankel matrix if it has one, :func:`direct_blocks`);
    tolerances tight on the direct side (:data:`CVXPY_TIGHT`). Returns the first inputs (NaN
    where the solve did not return an optimal solution), times and statuses.
    """
    import cvxpy as cp

    Up, Yp, Uf, Yf = direct_blocks(tr)
    K, N, nu, ny, Ti = tr.model.blocks.n_cols, tr.N, tr.n_u, tr.n_y, tr.T_ini
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices])
    oo, _Qo, _ = _other_terms(tr)
    sel_o = np.array([k * ny + c for k in range(N) for c in oo], dtype=int)
    Ysel = Yf[sel]
    probs = {}

    def build(j):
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
        cons.append(Yp @ g == yi + s if tr.robust else Yp @ g == yi)
        obj = obj + tr.aff.lambda_g * cp.sum_squares(g)
        if tr.robust:
            obj = obj + tr.lambda_sigma * cp.sum_squares(s)
        return cp.Problem(cp.Minimize(obj), cons), (ui, yi, yq, rhs), g

    us, ts, sts = [], [], []
    for u_hist, y_hist, y, active in log:
        if active not in probs:
            probs[active] = build(active)
        prob, (ui, yi, yq, rhs), g = probs[active]
        ui.value, yi.value, _yr, yq.value, rhs.value = _step_values(tr, u_hist, y_hist, y, active)
        t, status = _solve(cp, prob, solver, CVXPY_TIGHT[solver])
        ts.append(t)
        sts.append(status)
        us.append((Uf @ g.value)[:nu] if _optimal(status) and g.value is not None
                  else np.full(nu, np.nan))
    return np.array(us), ts, sts


def least_squares_direct_data(tr):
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
    nu, ny, Ti, N = tr.n_u, tr.n_y, tr.T_ini, tr.N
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


def cvxpy_direct_least_squares(tr, log, solver):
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
    nu, ny, Ti, N = tr.n_u, tr.n_y, tr.T_ini, tr.N
    n_th, n_w = (nu + ny) * Ti, D["n_w"]
    rs, Hr, M = D["rs"], D["Hr"], D["M"]
    oo, _Qo, _ = _other_terms(tr)
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices])
    sel_o = np.array([k * ny + c for k in range(N) for c in oo], dtype=int)
    Yf = Hr[n_w:] * rs[n_w:, None]  # physical units
    s_w = rs[:n_w]
    probs = {}

    def build(j):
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

    us, ts, sts, fit = [], [], [], []
    for u_hist, y_hist, y, active in log:
        if active not in probs:
            probs[active] = build(active)
        prob, (th, yq, rhs), g, u = probs[active]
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


def cvxpy_entry(cu, ct, sts, ours_u, ours_t, ours_ok, options):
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


# ------------------------------------------------------------ env configurations
def env_case(name, seed=0):
    """Data through the env, plan and tracker options exactly as ``safe-deepc demo``."""
    import gymnasium as gym

    from safe_deepc_gym.experiments import demo

    env_id = {"mecanum": "SafeDeePC-Mecanum-v0", "quadcopter": "SafeDeePC-Quadcopter-v0"}[name]
    cfg = demo.DEMO_SETTINGS[env_id]
    env = gym.make(env_id, max_episode_steps=cfg["max_steps"])
    if cfg.get("velocity_loop"):
        env = demo.QuadVelocityLoop(env)
    data = demo.demo_data(env, cfg, seed=seed)
    plan = demo.demo_plan(env.unwrapped.scene, cfg, seed=seed)

    def make(solver, robust=None, **extra):
        if robust is not None:
            extra["robust"] = robust
        return demo.demo_tracker(env, data, plan, cfg, solver=solver, **extra)

    return env, make, cfg


def env_closed_loop(env, tr, steps, seed=0):
    obs, info = env.reset(seed=seed)
    tr.reset()
    log = []
    reached = False
    for _ in range(steps):
        a, _ = tr.predict(obs, output=info["output"])
        log.append((tr.history.u.copy(), tr.history.y.copy(), info["output"], tr.active_set))
        obs, _, term, trunc, info = env.step(a)
        tr.observe(info["applied_action"], info["output"])
        reached = bool(info.get("is_success", False))
        if term or trunc:
            break
    D = tr.diagnostics[1:]
    return {
        "update_plus_solve": stats_ms([d.setup_time + d.solve_time for d in D]),
        "total_predict": stats_ms([d.total_time for d in D]),
        "steps": len(tr.diagnostics), "reached": reached,
        "n_omega": tr.aff.n_omega, "n_var": tr.n_var, "n_con": tr.n_con,
        "stats": dict(tr.stats),
    }, log


def _jsonable(v):
    return v if np.ndim(v) == 0 else "matrix" if np.ndim(v) == 2 else "vector"


def run_env_cases(args, out):
    for name in ("mecanum", "quadcopter"):
        env, make, cfg = env_case(name)
        res = {"sizes": {k: cfg[k] for k in ("T_ini", "N", "T")},
               "formulation": "ROPT" if cfg["robust"] else "OPT",
               "tracker": {k: _jsonable(v) for k, v in cfg["tracker"].items()}}
        logs = {}
        for solver in ("proxsuite", "active_set", "daqp"):
            trs = make(solver)
            r, logs[solver] = env_closed_loop(env, trs, cfg["max_steps"])
            r["qp_proxsuite_fallbacks"] = int(getattr(trs.qp, "n_fallbacks", 0))
            res[solver] = r
        for other in ("active_set", "daqp"):
            res[f"median_ratio_proxsuite_over_{other}"] = (
                res["proxsuite"]["update_plus_solve"]["median_ms"]
                / res[other]["update_plus_solve"]["median_ms"])
        # same states for every solver: replay the active-set run's log
        log = logs["active_set"][: (30 if args.quick else 100)]
        ours_u, ours_t, ours_ok = replay(make("active_set"), log)
        prox_u, prox_t, prox_ok = replay(make("proxsuite", solver_options={"eps_abs": 1e-10,
                                                                           "max_iter": 20000}), log)
        res["replay_active_set"] = {**stats_ms(ours_t[1:]), "n_not_solved": int((~ours_ok).sum())}
        du, dt_, dok = replay(make("daqp"), log)
        res["replay_daqp"] = {**stats_ms(dt_[1:]), **compare(du, dok, ours_u, ours_ok)}
        res["replay_proxsuite_eps1e-10"] = {**stats_ms(prox_t[1:]),
                                            **compare(prox_u, prox_ok, ours_u, ours_ok)}
        if cfg["tracker"].get("predictor", "deepc") == "least_squares":
            # the tracker's own problem: the least-squares predictor in a direct form in g
            res["cvxpy_compared_as"] = (
                "the tracker's problem (predictor='least_squares') in the direct form: g over all "
                "columns, P_k^T (M g - w) = 0 and Q_perp^T g = 0 (g = M^+ w, minimum-norm least "
                "squares), same states")
            for solver in ("OSQP", "CLARABEL"):
                try:
                    cu, ct, sts, D, fit = cvxpy_direct_least_squares(make("active_set"), log,
                                                                     solver)
                    res[f"cvxpy_{solver}"] = {**cvxpy_entry(
                        cu, ct, sts, ours_u, ours_t, ours_ok,
                        CVXPY_CLARABEL_LS if solver == "CLARABEL" else CVXPY_TIGHT[solver]),
                        "max_rel_fit_residual": fit}
                    prev = res.get("least_squares_direct_form", {}).get("max_rel_fit_residual")
                    res["least_squares_direct_form"] = {
                        "columns": D["K"], "rank_r": D["r"], "rows_M": D["n_w"],
                        "rank_M": D["rk"],
                        "max_rel_fit_residual": max((f for f in (prev, fit) if f is not None),
                                                    default=None),
                        "row_scale_matches_library": D["row_scale_matches_library"],
                        "rank_matches_library": D["rank_matches_library"]}
                except Exception as e:  # noqa: BLE001
                    res[f"cvxpy_{solver}"] = {"error": repr(e)}
            # kept from the earlier version of this check (not the tracker's problem: both
            # sides use predictor="deepc" as ROPT), on the first 30 states for the time budget
            cmp_kw = {"predictor": "deepc", "robust": True, "lambda_sigma": 1e4}
            log_d = log[:30]
            res["cvxpy_deepc_ROPT_compared_as"] = (
                f"not the tracker's problem: the first {len(log_d)} states with "
                "predictor='deepc' as ROPT, reduced vs direct DeePC form")
            cmp_u, cmp_t, cmp_ok = replay(make("active_set", **cmp_kw), log_d)
            for solver in ("OSQP", "CLARABEL"):
                try:
                    cu, ct, sts = cvxpy_direct(None, make("active_set", **cmp_kw), log_d, solver)
                    res[f"cvxpy_deepc_ROPT_{solver}"] = cvxpy_entry(
                        cu, ct, sts, cmp_u, cmp_t, cmp_ok, CVXPY_TIGHT[solver])
                except Exception as e:  # noqa: BLE001
                    res[f"cvxpy_deepc_ROPT_{solver}"] = {"error": repr(e)}
        else:
            res["cvxpy_compared_as"] = "the tracker's DeePC problem in the direct form in g"
            for solver in ("OSQP", "CLARABEL"):
                try:
                    cu, ct, sts = cvxpy_direct(None, make("active_set"), log, solver)
                    res[f"cvxpy_{solver}"] = cvxpy_entry(cu, ct, sts, ours_u, ours_t, ours_ok,
                                                         CVXPY_TIGHT[solver])
                except Exception as e:  # noqa: BLE001
                    res[f"cvxpy_{solver}"] = {"error": repr(e)}
        env.close()
        out[f"env_{name}"] = res


# -------------------------------------------------- predict() through the public API
#: The ``predict`` section's configurations: env id, closed-loop episodes (full run, ``--quick``),
#: a cap on the steps of an episode under ``--quick`` (None: the episode's own end), the number
#: of logged states replayed in cvxpy (full, ``--quick``).
PREDICT_CONFIGS: dict[str, dict[str, Any]] = {
    "mecanum": dict(env_id="SafeDeePC-Mecanum-v0", episodes=(10, 2), quick_max_steps=None,
                    cvxpy_states=(100, 10)),
    "quadcopter": dict(env_id="SafeDeePC-Quadcopter-v0", episodes=(2, 1), quick_max_steps=150,
                       cvxpy_states=(40, 6)),
}

#: The issue's bar per config of :data:`PREDICT_CONFIGS` (ms after the yardstick scaling of
#: :func:`scaled_figures`; ``cvxpy_ratio``: smallest ``cvxpy OSQP median / predict median``).
PREDICT_BAR: dict[str, dict[str, float]] = {
    "mecanum": {"predict_median_ms": 0.05, "predict_p99_ms": 0.2, "cvxpy_ratio": 200.0},
    "quadcopter": {"predict_median_ms": 0.08},
}

#: States of the cvxpy yardstick (:func:`cvxpy_yardstick`; the first, with cvxpy's
#: compilation, is left out).
YARDSTICK_STATES = 30


def tail_stats_ms(v: Sequence[float]) -> dict[str, float]:
    """Count, median, p95, p99 and max of times given in seconds, in ms."""
    a = np.asarray(v, dtype=np.float64) * 1e3
    if a.size == 0:
        return {"count": 0}
    return {"count": int(a.size), "median_ms": float(np.median(a)),
            "p95_ms": float(np.percentile(a, 95)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max())}


def _snapshot(policy: DeePCTracker) -> DeePCTracker:
    """A shallow copy of ``policy`` (its attributes now), without pickling's protocol.

    ``copy.copy`` goes through ``__getstate__``, which a tracker refuses (its solver and step
    buffers do not survive pickling); a shallow copy shares them, which a snapshot may.
    """
    view = object.__new__(type(policy))
    view.__dict__.update(policy.__dict__)
    return view


def predict_episodes(env: Any, policy: DeePCTracker, episodes: int,
                     max_steps: int | None, yardstick: Any = None) -> dict[str, Any]:
    """Closed-loop episodes through the public API, timing ``policy.predict`` itself.

    Episode ``k``: ``env.reset(seed=k)``, ``policy.reset()``, then ``predict`` (timed with
    ``time.perf_counter`` around the call only) / ``env.step`` / ``policy.observe`` until the
    episode terminates, truncates or succeeds (or ``max_steps``). ``yardstick``
    (a :class:`bench_planning.Yardstick`): one sample every :data:`YARDSTICK_EVERY` calls,
    between two calls (outside the timed ones), so it sees the machine at the speed the calls ran.

    Returns
    -------
    dict
        ``predict_s``, ``solve_s``, ``update_plus_solve_s`` (per call, s; the QP times from
        ``policy.last_diagnostics``), ``first_call_s`` (the first call of each episode),
        ``rebuild_s`` (calls during which the tracker rebuilt its model, e.g. a stall's rank
        cut), ``steady_s`` / ``steady_solve_s`` (the other calls and their solves),
        ``episodes`` (steps and success per episode) and ``log``: per call the history,
        output and active set the call solved for, the tracker as it was (a shallow copy taken
        whenever its model changed: the problem the call solved), the action and whether it was
        the QP's solution (no fallback).
    """
    out: dict[str, Any] = {"predict_s": [], "solve_s": [], "update_plus_solve_s": [],
                           "first_call_s": [], "rebuild_s": [], "steady_s": [],
                           "steady_solve_s": [], "episodes": [], "log": []}
    view: DeePCTracker | None = None
    for k in range(episodes):
        obs, info = env.reset(seed=k)
        policy.reset()
        n, success = 0, False
        while True:
            if view is None or view.model is not policy.model:
                view = _snapshot(policy)  # the problem this call solves (model, aff, rank)
            t0 = time.perf_counter()
            u, _ = policy.predict(obs, output=info["output"])
            dt = time.perf_counter() - t0
            d = policy.last_diagnostics
            if d is None:
                raise RuntimeError("predict() recorded no diagnostics")
            out["predict_s"].append(dt)
            out["solve_s"].append(d.solve_time)
            out["update_plus_solve_s"].append(d.setup_time + d.solve_time)
            if n == 0:
                out["first_call_s"].append(dt)
            if policy.model is not view.model:
                out["rebuild_s"].append(dt)
            elif n > 0:  # neither an episode's first call nor a model rebuild
                out["steady_s"].append(dt)
                out["steady_solve_s"].append(d.solve_time)
            u_hist, y_hist = policy.history.u, policy.history.y
            if u_hist is None or y_hist is None:
                raise RuntimeError("predict() left no initial trajectory")
            out["log"].append((u_hist.copy(), y_hist.copy(),
                               np.array(info["output"], dtype=np.float64), policy.active_set,
                               view, np.array(u, dtype=np.float64), d.fallback is None))
            obs, _r, term, trunc, info = env.step(u)
            policy.observe(info["applied_action"], info["output"])
            n += 1
            if yardstick is not None and len(out["predict_s"]) % YARDSTICK_EVERY == 0:
                yardstick.sample()
            success = bool(info.get("is_success", False))
            if term or trunc or success or (max_steps is not None and n >= max_steps):
                break
        out["episodes"].append({"seed": k, "steps": n, "reached": success})
    return out


def cvxpy_on_log(log: list[tuple[Any, ...]], solver: str
                 ) -> tuple[FloatArray, list[float], list[str]]:
    """The cvxpy direct form (:func:`cvxpy_direct` / :func:`cvxpy_direct_least_squares`) per state.

    The states of :func:`predict_episodes`' log, in runs of the same tracker copy (the problem
    each call solved): first inputs, solve times (s; the first solve of each parametrised problem
    includes cvxpy's compilation) and statuses.
    """
    us: list[FloatArray] = []
    ts: list[float] = []
    sts: list[str] = []
    i = 0
    while i < len(log):
        view = log[i][4]
        j = i
        while j < len(log) and log[j][4] is view:
            j += 1
        part = [e[:4] for e in log[i:j]]
        if view.predictor == "least_squares":
            cu, ct, st, _D, _fit = cvxpy_direct_least_squares(view, part, solver)
        else:
            cu, ct, st = cvxpy_direct(None, view, part, solver)
        us.extend(cu)
        ts.extend(ct)
        sts.extend(st)
        i = j
    return np.array(us), ts, sts


def cvxpy_yardstick(n_states: int = YARDSTICK_STATES) -> dict[str, Any]:
    """A fixed cvxpy DeePC step to scale absolute times by (same run, any machine).

    The synthetic mecanum-like ROPT problem (:func:`mecanum_system`, :func:`make_data` seed 0,
    T = 200: deterministic data and states) in the direct form (:func:`cvxpy_direct`, OSQP at
    :data:`CVXPY_TIGHT`) on the first ``n_states`` states of its DAQP closed loop: the same QPs
    in every run, so its median changes only with the machine and its load. It is the problem of
    the synthetic ``mecanum`` ``cvxpy_OSQP`` cross-check (on the ProxQP run's states there).
    """
    cfg = mecanum_system()
    tr = tracker(cfg, make_data(cfg, cfg["T"]), True, solver="daqp")
    _, log = closed_loop(cfg, tr, n_states)
    _cu, ct, sts = cvxpy_direct(cfg, tr, log, "OSQP")
    return {"median_ms": float(np.median(ct[1:])) * 1e3, "count": len(ct) - 1,
            "statuses": dict(Counter(sts[1:])),
            "what": ("cvxpy direct-form DeePC step (OSQP, tight settings) of the synthetic "
                     "mecanum-like ROPT problem on the fixed states of its DAQP closed loop, "
                     "first (compiling) solve left out, same run")}


#: ``predict`` calls per sample of the yardstick taken during the episodes.
YARDSTICK_EVERY = 20


def yardstick_sampler() -> Any:
    """:func:`bench_planning.yardstick_sampler` (``None`` without cvxpy)."""
    import sys

    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    from bench_planning import yardstick_sampler as sampler

    return sampler()


def planning_yardstick() -> dict[str, Any]:
    """``scripts/bench_planning.py``'s yardstick (:func:`bench_planning.yardstick`) in this run.

    Returns its result with ``median_ms`` added and ``quiet_ms``: the yardstick of a quiet
    reference machine (``bench_planning.YARDSTICK_QUIET_S``, 13 ms) the figures are scaled to.
    """
    import sys

    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    from bench_planning import YARDSTICK_QUIET_S, yardstick

    ys = dict(yardstick())
    if "median_s" in ys:
        ys["median_ms"] = ys["median_s"] * 1e3
    ys["quiet_ms"] = YARDSTICK_QUIET_S * 1e3
    return ys


def _during(sampler: Any) -> dict[str, Any]:
    """The yardstick sampled during a config's episodes, in :func:`planning_yardstick`'s form."""
    if sampler is None:
        return {"error": "cvxpy not installed"}
    ys = sampler.result(f"sampled every {YARDSTICK_EVERY} predict calls, between the calls")
    from bench_planning import YARDSTICK_QUIET_S  # on sys.path since yardstick_sampler

    ys.pop("samples_s")
    if ys["median_s"] is not None:
        ys["median_ms"] = ys["median_s"] * 1e3
    ys["quiet_ms"] = YARDSTICK_QUIET_S * 1e3
    return ys


def scaled_figures(r: dict[str, Any], ys: dict[str, Any], bar: dict[str, float]
                   ) -> dict[str, Any] | None:
    """A config's times scaled by the planning yardstick (x quiet / measured), and the bar.

    ``None`` if the yardstick failed.
    """
    y_ms = ys.get("median_ms")
    if not y_ms:
        return None
    k = ys["quiet_ms"] / y_ms
    out: dict[str, Any] = {
        "factor": k,
        "predict_median_ms": r["predict"]["median_ms"] * k,
        "predict_p99_ms": r["predict"]["p99_ms"] * k,
        "qp_solve_median_ms": r["qp_solve"]["median_ms"] * k,
        "qp_update_plus_solve_median_ms": r["qp_update_plus_solve"]["median_ms"] * k,
        "what": ("times x quiet_ms / the planning yardstick's median (the issue's scaling to "
                 "a quiet machine): sampled during the config's episodes "
                 "(planning_yardstick_during), else measured after the section"),
    }
    met: dict[str, Any] = {}
    for key in ("predict_median_ms", "predict_p99_ms"):
        if key in bar:
            met[key] = {"bar": bar[key], "scaled": out[key], "met": out[key] <= bar[key]}
    ratio = r.get("cvxpy_OSQP", {}).get("ratio_cvxpy_median_over_predict_median")
    if "cvxpy_ratio" in bar and ratio is not None:
        met["cvxpy_ratio"] = {"bar": bar["cvxpy_ratio"], "measured": ratio,
                              "met": ratio >= bar["cvxpy_ratio"]}
    out["bar"] = met
    return out


def baseline_policies(tree: str, env_ids: Sequence[str]) -> list[tuple[Any, Any]]:
    """``(env, DeePCTracker.from_env(env, seed=0))`` per env id with another tree's library.

    The library's modules are set aside, the other source tree's (e.g. the main branch) are
    imported from ``tree``, the envs made and the trackers built with them (``from_env``
    imports lazily), then the library's modules are put back: the baseline trackers keep their
    own modules (through their functions' globals) while everything else in this process uses
    the library as before.
    """
    import sys

    import gymnasium as gym

    def ours() -> list[str]:
        return [k for k in sys.modules if k == "safe_deepc_gym" or k.startswith("safe_deepc_gym.")]

    saved = {k: sys.modules.pop(k) for k in ours()}
    root = str(Path(tree).resolve())
    sys.path.insert(0, root)
    try:
        import safe_deepc_gym.control as other
        import safe_deepc_gym.envs  # noqa: F401 - the env ids (their envs: the other tree's)

        if not str(Path(other.__file__).resolve()).startswith(root):
            raise RuntimeError(f"the baseline library did not load from {root}: {other.__file__}")
        out = []
        for env_id in env_ids:
            env = gym.make(env_id)
            out.append((env, other.DeePCTracker.from_env(env, seed=0)))
    finally:
        sys.path.remove(root)
        for k in ours():
            del sys.modules[k]
        sys.modules.update(saved)  # gym.make resolves the env ids' entry points (strings) anew
    return out


def predict_lockstep(env_id: str, episodes: int, baseline: tuple[Any, Any],
                     max_steps: int | None) -> dict[str, Any]:
    """The baseline's and this tree's ``from_env`` trackers in lockstep, timed side by side.

    ``baseline``: ``(env, tracker)`` of :func:`baseline_policies`; this tree's tracker is
    ``from_env(gym.make(env_id), seed=0)``. Episodes ``reset(seed=k)``; at every step both
    ``predict`` calls are timed (``time.perf_counter`` around each call, the order alternating
    from step to step, so both see the same load), then both envs step with their own action.
    ``identical_actions``: every action the same bits (the trackers then also saw the same
    outputs).
    """
    import gymnasium as gym

    env1 = gym.make(env_id)
    envs = [baseline[0], env1]
    pols = [baseline[1], DeePCTracker.from_env(env1, seed=0)]
    times: list[list[float]] = [[], []]
    same, n_total = True, 0
    for k in range(episodes):
        obs, infos = [], []
        for e, pol in zip(envs, pols, strict=True):
            o, i = e.reset(seed=k)
            pol.reset()
            obs.append(o)
            infos.append(i)
        n = 0
        while True:
            acts: list[Any] = [None, None]
            for m in ((0, 1) if n % 2 == 0 else (1, 0)):
                t0 = time.perf_counter()
                acts[m], _ = pols[m].predict(obs[m], output=infos[m]["output"])
                times[m].append(time.perf_counter() - t0)
            same = same and np.array_equal(np.asarray(acts[0]), np.asarray(acts[1]))
            done = False
            for m in (0, 1):
                obs[m], _r, term, trunc, infos[m] = envs[m].step(acts[m])
                pols[m].observe(infos[m]["applied_action"], infos[m]["output"])
                done = done or term or trunc or bool(infos[m].get("is_success", False))
            n += 1
            if done or (max_steps is not None and n >= max_steps):
                break
        n_total += n
    for e in envs:
        e.close()
    base, ours_t = np.array(times[0]), np.array(times[1])
    return {"steps": n_total, "identical_actions": bool(same),
            "baseline_predict": tail_stats_ms(base), "this_tree_predict": tail_stats_ms(ours_t),
            "ratio_of_medians": float(np.median(ours_t) / np.median(base)),
            "median_of_per_step_ratios": float(np.median(ours_t / base))}


def predict_section(args: argparse.Namespace) -> dict[str, Any]:
    """``DeePCTracker.predict()`` timed through the public API, cvxpy side by side (JSON dict).

    Per configuration of :data:`PREDICT_CONFIGS`: ``env = gym.make(env_id)`` (its defaults),
    ``policy = DeePCTracker.from_env(env, seed=0)`` (its defaults), closed-loop episodes
    (:func:`predict_episodes`); the wall time of every ``predict`` call and the QP times inside
    it; then the same problem as a parametrised cvxpy direct form on the first logged states
    (:func:`cvxpy_on_log`, OSQP and Clarabel at the tight settings of the cross-checks), its
    agreement with the first input ``predict`` returned and ``cvxpy_median / predict_median``.
    ``cvxpy_yardstick`` (:func:`cvxpy_yardstick`), a fixed cvxpy DeePC step measured in the
    same run: divide an absolute time by it to compare runs on machines of other speed or load
    (``predict_median_over_yardstick``). ``planning_yardstick`` (:func:`planning_yardstick`)
    and per config ``scaled`` (:func:`scaled_figures`): the issue's scaling and bar. With
    ``args.skip_cvxpy`` the cvxpy parts are left out.
    """
    import gymnasium as gym

    import safe_deepc_gym.envs  # noqa: F401 - registers the env ids

    q = 1 if args.quick else 0
    load0 = os.getloadavg()
    res: dict[str, Any] = {
        "note": ("predict() wall time (time.perf_counter around the call only) of "
                 "DeePCTracker.from_env(env, seed=0) in closed loop, every call including the "
                 "first of each episode and calls that rebuilt the model; qp_* from the "
                 "tracker's diagnostics (solve_time; setup_time + solve_time); cvxpy: the same "
                 "problem in the direct form on the first logged states, same run")}
    for name, pc in PREDICT_CONFIGS.items():
        env = gym.make(pc["env_id"])
        t0 = time.perf_counter()
        policy = DeePCTracker.from_env(env, seed=0)
        build = time.perf_counter() - t0
        base = env.unwrapped
        rank0 = policy.model.rank
        sampler = yardstick_sampler()
        run = predict_episodes(env, policy, pc["episodes"][q],
                               pc["quick_max_steps"] if args.quick else None, sampler)
        env.close()
        pred = tail_stats_ms(run["predict_s"])
        c = policy.config
        r: dict[str, Any] = {
            "env_id": pc["env_id"],
            "measurement_noise_std": float(getattr(base, "measurement_noise_std", 0.0)),
            "process_noise_std": float(getattr(base, "process_noise_std", 0.0)),
            "tracker": {"T_ini": c.T_ini, "N": c.N,
                        "formulation": "ROPT" if c.robust else "OPT",
                        "solver": c.solver, "predictor": c.predictor,
                        "T": policy.data.T, "rank": rank0,
                        "rank_after_episodes": policy.model.rank,
                        "n_var": policy.n_var, "n_con": policy.n_con},
            "from_env_s": build,
            "episodes": run["episodes"],
            "stats": dict(policy.stats),
            "predict": pred,
            "qp_solve": tail_stats_ms(run["solve_s"]),
            "qp_update_plus_solve": tail_stats_ms(run["update_plus_solve_s"]),
            "predict_minus_qp_update_plus_solve": tail_stats_ms(
                np.subtract(run["predict_s"], run["update_plus_solve_s"])),
            "first_call_of_episode": tail_stats_ms(run["first_call_s"]),
            "calls_that_rebuilt_the_model": tail_stats_ms(run["rebuild_s"]),
            "steady_calls": {"predict": tail_stats_ms(run["steady_s"]),
                             "qp_solve": tail_stats_ms(run["steady_solve_s"])},
            "ratio_predict_median_over_qp_solve_median": (
                pred["median_ms"] / float(np.median(run["solve_s"]) * 1e3)),
            "planning_yardstick_during": _during(sampler),
        }
        log = run["log"][: pc["cvxpy_states"][q]]
        ours_u = np.array([e[5] for e in log])
        ours_ok = np.array([e[6] for e in log], dtype=bool)
        r["cvxpy_states"] = len(log)
        r["cvxpy_compared_as"] = (
            "the tracker's problem (predictor='least_squares') in the direct form g = M^+ w"
            if c.predictor == "least_squares" else
            "the tracker's DeePC problem in the direct form in g (rank-truncated blocks if the "
            "model is)")
        for solver in () if args.skip_cvxpy else ("OSQP", "CLARABEL"):
            try:
                cu, ct, sts = cvxpy_on_log(log, solver)
                ok = np.all(np.isfinite(cu), axis=1)
                med = float(np.median(ct)) * 1e3
                r[f"cvxpy_{solver}"] = {
                    **tail_stats_ms(ct), **compare(cu, ok, ours_u, ours_ok),
                    "statuses": dict(Counter(sts)),
                    "ratio_cvxpy_median_over_predict_median": med / pred["median_ms"]}
            except Exception as e:  # noqa: BLE001
                r[f"cvxpy_{solver}"] = {"error": repr(e)}
        res[name] = r
    try:
        yardstick = ({"skipped": "--skip-cvxpy"} if args.skip_cvxpy else cvxpy_yardstick())
    except Exception as e:  # noqa: BLE001
        yardstick = {"error": repr(e)}
    res["cvxpy_yardstick"] = yardstick
    try:
        planning = planning_yardstick()
    except Exception as e:  # noqa: BLE001
        planning = {"error": repr(e)}
    res["planning_yardstick"] = planning
    y_ms = yardstick.get("median_ms")
    for name in PREDICT_CONFIGS:
        res[name]["predict_median_over_yardstick"] = (
            res[name]["predict"]["median_ms"] / y_ms if y_ms else None)
        during = res[name]["planning_yardstick_during"]
        res[name]["scaled"] = scaled_figures(
            res[name], during if during.get("median_ms") else planning, PREDICT_BAR.get(name, {}))
    if args.baseline:
        bases = baseline_policies(args.baseline, [pc["env_id"] for pc in PREDICT_CONFIGS.values()])
        res["baseline"] = {
            "tree": str(Path(args.baseline).resolve()),
            "what": ("this tree's and the baseline tree's DeePCTracker.from_env in lockstep in "
                     "one process (predict_lockstep), same episodes, both predict calls of a "
                     "step timed in alternating order"),
            **{name: predict_lockstep(pc["env_id"], pc["episodes"][q], base,
                                      pc["quick_max_steps"] if args.quick else None)
               for (name, pc), base in zip(PREDICT_CONFIGS.items(), bases, strict=True)}}
    res["load_average"] = {"start": [round(v, 2) for v in load0],
                           "end": [round(v, 2) for v in os.getloadavg()],
                           "cpus": os.cpu_count(),
                           "what": "os.getloadavg() (1, 5, 15 min) before and after the section"}
    return res


class _StdoutToStderr:
    """Redirect the C-level stdout (solver banners) to stderr so stdout stays pure JSON."""

    def __enter__(self):
        import os
        import sys

        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(2, 1)
        return self

    def __exit__(self, *exc):
        import os
        import sys

        sys.stdout.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)


#: Where a full run (no ``--quick``, no ``--predict``) also writes its JSON.
RESULTS_JSON = Path(__file__).resolve().parents[1] / "docs" / "results" / "bench_online.json"


def output_path(args: argparse.Namespace, default: Path) -> Path | None:
    """The JSON file to write besides stdout: ``--out``, else ``default`` for a full run.

    ``--out -`` writes none; a ``--quick`` or partial run writes only where ``--out`` says, so
    that it never replaces the full run's results.
    """
    if args.out is not None:
        return None if args.out == "-" else Path(args.out)
    return None if (args.quick or args.predict) else default


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--quick", action="store_true",
                    help="small counts (cross-check states, predict episodes, cvxpy states)")
    ap.add_argument("--predict", action="store_true",
                    help="only the predict() section (DeePCTracker.from_env through the "
                         "public API, cvxpy side by side); the full run includes it")
    ap.add_argument("--baseline", default=None, metavar="TREE",
                    help="also time the predict section's trackers of another source tree "
                         "(e.g. the main branch) in lockstep with this one's")
    ap.add_argument("--skip-cvxpy", action="store_true",
                    help="leave out the predict section's cvxpy comparisons and the cvxpy "
                         "yardstick (quick iterations)")
    ap.add_argument("--out", default=None,
                    help=f"also write the JSON here (default: {RESULTS_JSON} for a full run, "
                         "nothing for --quick / --predict; '-': nowhere)")
    args = ap.parse_args()
    import qpsolvers

    out = {"note": "times in ms; update_plus_solve = QP data update + ProxQP solve",
           "agree_tol": AGREE_TOL}
    t0 = time.perf_counter()
    with _StdoutToStderr():
        if not args.predict:
            _run(args, out, qpsolvers)
        out["predict"] = predict_section(args)
    out["wall_time_s"] = time.perf_counter() - t0
    text = json.dumps(out, indent=1)
    print(text)
    path = output_path(args, RESULTS_JSON)
    if path is not None:
        path.write_text(text + "\n")


def qpsolvers_tracker(cfg, data, backend, options):
    """The synthetic ROPT tracker on the qpsolvers slow path (``QpsolversQP``) with ``backend``.

    Built on the slow path and then switched to ``backend``, so that names the library handles
    itself (``"daqp"``: its persistent ``DaqpDenseQP``) are also solved through qpsolvers.
    """
    from safe_deepc_gym.control.qp import QpsolversQP

    tr = tracker(cfg, data, True, solver="clarabel", **FIXED_MODEL)
    if not isinstance(tr.qp, QpsolversQP):
        raise TypeError(f"expected the qpsolvers slow path, got {type(tr.qp).__name__}")
    tr.qp.solver_name, tr.qp.options = backend, dict(options)
    return tr


def qpsolvers_backends(cfg, data, log, ours_u, ours_ok, qpsolvers):
    """Every installed qpsolvers backend on the reduced QP, tight settings and the defaults."""
    backends = {}
    for s in qpsolvers.available_solvers:
        entry: dict = {}
        try:
            opts = QPSOLVERS_TIGHT.get(s, {})
            bu, bt, bok = replay(qpsolvers_tracker(cfg, data, s, opts), log)
            entry = {**stats_ms(bt[1:]), **compare(bu, bok, ours_u, ours_ok), "options": opts}
            if s not in QPSOLVERS_TIGHT:
                entry["options_note"] = "no tight settings known for this backend: its defaults"
            if not entry["agrees"]:
                entry["reason"] = (
                    f"not within {AGREE_TOL:g} at the tight settings ({entry['n_not_solved']} "
                    f"states not solved, max diff {entry['max_first_input_diff']}); "
                    + QPSOLVERS_NOTES.get(s, ""))
            if s in QPSOLVERS_NOTES:
                entry["note"] = QPSOLVERS_NOTES[s]
            du, dt, dok = replay(qpsolvers_tracker(cfg, data, s, {}), log)
            entry["default_tolerances"] = {**stats_ms(dt[1:]), **compare(du, dok, ours_u,
                                                                         ours_ok)}
        except Exception as e:  # noqa: BLE001
            entry = {**entry, "error": repr(e)}
        backends[s] = entry
    return backends


def _run(args, out, qpsolvers):
    for cfg in (mecanum_system(), quad_system()):
        res = {"sizes": {k: cfg[k] for k in ("T_ini", "N", "T")}}
        data = make_data(cfg, cfg["T"])
        for robust in (False, True):
            name = "ROPT" if robust else "OPT"
            tr = tracker(cfg, data, robust)
            r, log = closed_loop(cfg, tr, args.steps)
            res[name] = r
            ra, _ = closed_loop(cfg, tracker(cfg, data, robust, solver="active_set"), args.steps)
            res[f"{name}_active_set"] = ra
            res[f"{name}_median_ratio_proxsuite_over_active_set"] = (
                r["update_plus_solve"]["median_ms"] / ra["update_plus_solve"]["median_ms"])
            trd = tracker(cfg, data, robust, solver="daqp")
            rd, _ = closed_loop(cfg, trd, args.steps)
            rd["qp_proxsuite_fallbacks"] = int(trd.qp.n_fallbacks)
            res[f"{name}_daqp"] = rd
            res[f"{name}_median_ratio_proxsuite_over_daqp"] = (
                r["update_plus_solve"]["median_ms"] / rd["update_plus_solve"]["median_ms"])
            if robust:
                ref_log = log
                tra = tracker(cfg, data, True, solver="active_set", **FIXED_MODEL)
                ours_u, ours_t, ours_ok = replay(tra, log)
                res["ROPT_replay"] = {**stats_ms(ours_t[1:]),
                                      "n_not_solved": int((~ours_ok).sum())}
                res["reduced_qp_hessian"] = reduced_hessian(tra)
                # DAQP on the same states as the active set (and so as cvxpy below)
                du, dt_, dok = replay(tracker(cfg, data, True, solver="daqp", **FIXED_MODEL),
                                      log)
                res["ROPT_daqp_replay"] = {**stats_ms(dt_[1:]),
                                           **compare(du, dok, ours_u, ours_ok)}
        # cvxpy side by side (ROPT)
        n_cmp = 30 if args.quick else min(len(ref_log), 100)
        for solver in ("OSQP", "CLARABEL"):
            try:
                cu, ct, sts = cvxpy_direct(cfg, tra, ref_log[:n_cmp], solver)
                res[f"cvxpy_{solver}"] = cvxpy_entry(cu, ct, sts, ours_u[:n_cmp], ours_t[:n_cmp],
                                                     ours_ok[:n_cmp], CVXPY_TIGHT[solver])
            except Exception as e:  # noqa: BLE001
                res[f"cvxpy_{solver}"] = {"error": repr(e)}
        # every qpsolvers backend on the reduced QP
        res["qpsolvers_reduced"] = qpsolvers_backends(cfg, data, ref_log[:n_cmp], ours_u[:n_cmp],
                                                      ours_ok[:n_cmp], qpsolvers)
        out[cfg["name"]] = res

    # scaling with the number of data columns (mecanum ROPT, mosaic data)
    cfg = mecanum_system()
    scaling = {}
    for T in (200, 1000, 10000, 50000):
        exps = 1 if T <= 1000 else T // 1000
        data = make_data(cfg, T, seed=7, experiments=exps)
        t0 = time.perf_counter()
        tr = tracker(cfg, data, True, check_data=T <= 10000)
        build = time.perf_counter() - t0
        r, _ = closed_loop(cfg, tr, min(args.steps, 100))
        ra, _ = closed_loop(cfg, tracker(cfg, data, True, solver="active_set",
                                         check_data=T <= 10000), min(args.steps, 100))
        rd, _ = closed_loop(cfg, tracker(cfg, data, True, solver="daqp",
                                         check_data=T <= 10000), min(args.steps, 100))
        scaling[str(T)] = {"columns": tr.model.n_cols, "build_s": build,
                           "n_omega": tr.aff.n_omega, **r["update_plus_solve"],
                           "active_set": ra["update_plus_solve"],
                           "daqp": rd["update_plus_solve"]}
    out["scaling_mecanum_ROPT"] = scaling
    run_env_cases(args, out)


if __name__ == "__main__":
    main()
