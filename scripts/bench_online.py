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

Cross-checks. Each one solves the SAME optimisation problem written two ways, on the SAME states: a
closed loop is logged (history, current output, active set), and every solver is *replayed* on the
logged states (``replay``), so no solver's trajectory depends on its own earlier answers. The
replayed trackers keep their model (:data:`~benchlib.systems.FIXED_MODEL`: no stall detection, whose
rank cut would change the problem in the middle of a replay), and the direct forms use that model.
Each replayed step starts without the tracker's fallback state (``tracker.fallback``), and a step on
which the tracker did not accept the backend's solution (not solved, primal residual >
``primal_tol``, input outside ``U``: the tracker would apply a fallback input) is counted in
``n_not_solved`` and left out of ``max_first_input_diff``. ``max_first_input_diff`` is the largest
``|u_0 - u_0^ours|`` (first optimal input) over the compared states, against our active-set solution
(KKT-certified); ``agrees`` means every state solved and ``max_first_input_diff <= 1e-4``
(:data:`~benchlib.systems.AGREE_TOL`).

* ``cvxpy_OSQP`` / ``cvxpy_CLARABEL`` (synthetic ROPT, ``env_mecanum``): the tracker's DeePC problem
  (11)/(12) in the *direct* formulation, decision variable ``g`` over all data columns (``U_p g =
  u_ini``, ``Y_p g = y_ini (+ sigma)``, ``u = U_f g``, ``y = Y_f g``, ``lambda_g ||g||^2``, the full
  monotone beta chain), as a parametrised cvxpy problem, versus the exact reduced QP of
  :mod:`safe_deepc_gym.control.deepc` (``cvxpy_direct``, :data:`~benchlib.direct.CVXPY_TIGHT`).
* ``env_quadcopter`` ``cvxpy_OSQP`` / ``cvxpy_CLARABEL``: the tracker uses
  ``predictor="least_squares"``, whose reduced form is ``u_f = omega`` and ``gamma = W^+ [theta;
  u_f]`` with ``W = [L_up; L_yp; L_uf]`` (``L = U_r S_r`` of the RMS-scaled, re-centred Hankel
  matrix truncated at its numerical rank ``r``; ``W^+`` truncated at ``rk``), ``y_f = s_y L_yf
  gamma`` and ``lambda_g ||gamma||^2``. With ``g = V_r gamma`` this is exactly ``g = M^+ w``: the
  *minimum-norm least-squares* solution of ``M g = w`` with ``M`` the rows ``[U_p; Y_p; U_f]`` of
  the scaled rank-``r`` Hankel matrix and ``w = [u_ini; y_ini; u_f]`` scaled and re-centred. The
  direct form (``cvxpy_direct_least_squares``) keeps ``g`` (all data columns) and ``u_f`` as
  variables with ``P_k^T (M g - w) = 0`` (normal equations: the fit residual is orthogonal to the
  range of ``M``, ``P_k`` its ``rk`` left singular vectors) and ``Q_perp^T g = 0`` (``g`` in the row
  space of ``M``, i.e. minimum norm), ``y_f = Y_f g``, ``lambda_g ||g||^2``. The data scaling, rank
  truncation and re-centring are recomputed in the script (``least_squares_direct_data``; scaling
  and rank are checked against the library's). Clarabel runs at 1e-14
  (:data:`~benchlib.direct.CVXPY_CLARABEL_LS`, looser only where it cannot reach it, counted in
  ``statuses``), OSQP as in :data:`~benchlib.direct.CVXPY_TIGHT`. Here ``M`` does not have full row
  rank (``rank_M`` < ``rows_M``), so the equality ``[U_p; Y_p; U_f] g = w`` (plus minimum norm) is
  the same problem only where ``w`` lies in the range of ``M``; on the linear env's logged states it
  does (``max_rel_fit_residual`` ~1e-13), on noisy data it need not. The earlier comparison of this
  config through ``predictor="deepc"`` ROPT (a different problem, on both sides) is kept as
  ``cvxpy_deepc_ROPT_*`` on the first 30 states.
* ``qpsolvers_reduced``: every installed qpsolvers backend on the tracker's reduced QP (synthetic
  ROPT; always through the qpsolvers slow path ``QpsolversQP``, also for a name the library handles
  itself such as ``"daqp"``), with tight settings appropriate to each backend
  (:data:`~benchlib.backends.QPSOLVERS_TIGHT`, reasons in
  :data:`~benchlib.backends.QPSOLVERS_NOTES`); the default tolerances are kept as
  ``default_tolerances`` for the record. The reduced QP of the pure objective is nearly flat
  (``reduced_qp_hessian``: smallest eigenvalue ~1e-7 relative to the largest), so a residual ``eps``
  moves the first input by up to ``~eps / eig_min``: default tolerances (and HiGHS' default
  ``qp_regularization_value = 1e-7``, ProxQP's default proximal ``rho = 1e-6``, OSQP's default
  polishing ``delta = 1e-6``) differ by 0.03-1 in the first input.
* ``replay_proxsuite_eps1e-10`` (env configs): the persistent ProxQP solver of the tracker at
  ``eps_abs = 1e-10`` versus the active set, same states.

``predict`` (what a user calls, through the public API; ``--predict`` runs only this section, the
full run ends with it): ``env = gym.make(env_id)`` with the env's defaults (mecanum: 5 mm
measurement noise; quadcopter: noise-free), ``policy = DeePCTracker.from_env(env, seed=0)`` with its
defaults (mecanum T_ini 20, N 10, ROPT; quadcopter T_ini 10, N 10; DAQP), closed-loop episodes
``env.reset(seed=k)`` / ``policy.reset()`` / ``policy.predict(obs, output=info["output"])`` /
``env.step`` / ``policy.observe(info["applied_action"], info["output"])`` until the episode
terminates, truncates or succeeds. Per config: count, median, p95, p99 and max (ms) of the
``predict`` wall time (``time.perf_counter`` around the call only: every call, also the first of an
episode and the calls that rebuilt the model after a stall, reported separately too, and
``steady_calls``: the others), of the QP solve inside it (``solve_time``) and of the QP data update
+ solve (``setup_time + solve_time``) from ``policy.last_diagnostics``, and
``ratio_predict_median_over_qp_solve_median``; then the same problem as a parametrised cvxpy direct
form (the cross-checks' :func:`~benchlib.direct.cvxpy_direct` /
:func:`~benchlib.direct.cvxpy_direct_least_squares`, on the tracker as it was for each call,
rank-truncated blocks where the model is) on the first logged states: its times, agreement with the
first input ``predict`` returned and ``ratio_cvxpy_median_over_predict_median``. ``cvxpy_yardstick``
(:func:`~benchlib.predict.cvxpy_yardstick`): a fixed cvxpy DeePC step measured in the same run, to
scale absolute times on a slower or loaded machine (``predict_median_over_yardstick``).
``planning_yardstick``: the yardstick of ``scripts/bench_planning.py``
(:func:`benchlib.yardstick.yardstick`, cvxpy Algorithm 1 per set on six_obstacles, about 13 ms on a
quiet reference machine), measured after the section, and per config ``planning_yardstick_during``:
the same yardstick sampled once every :data:`~benchlib.predict.YARDSTICK_EVERY` ``predict`` calls
between the calls (:class:`benchlib.yardstick.Yardstick`; this machine's speed drifts by up to 2x
within minutes, so a yardstick taken before or after can miss the speed the calls ran at), and
``scaled``: the ``predict`` median and p99, the solve and the update + solve medians times ``13 ms /
planning_yardstick_during`` (the issue's scaling), with the issue's bar and whether it is met
(``bar``: ``predict`` median and p99 and, where the cvxpy step was measured, ``cvxpy OSQP median /
predict median``). ``load_average``: ``os.getloadavg()`` before and after the section (other
processes share the 2 cores). ``--skip-cvxpy`` leaves out the cvxpy comparisons and the cvxpy
yardstick (quick iterations; a results file keeps them). ``--baseline TREE``: ``baseline``, the same
configs with the ``DeePCTracker`` of another source tree (e.g. the main branch, imported beside this
one, :func:`~benchlib.lockstep.baseline_policies`) and this tree's in lockstep in one process, both
``predict`` calls of a step timed in alternating order
(:func:`~benchlib.lockstep.predict_lockstep`): their medians, p99, ratios and whether every action
was identical.

BLAS threads are limited to 1 before numpy is imported (the QPs are tiny; with 2 cores the
default thread pool adds milliseconds to the p95).

Usage: ``python scripts/bench_online.py [--steps 200] [--quick] [--predict] [--skip-cvxpy]
[--baseline TREE] [--out PATH]``.
The sections' code is in ``scripts/benchlib`` (one module per part, :mod:`benchlib`).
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
from pathlib import Path  # noqa: E402
from types import ModuleType  # noqa: E402
from typing import Any  # noqa: E402

from benchlib.backends import qpsolvers_backends  # noqa: E402
from benchlib.direct import CVXPY_TIGHT, cvxpy_direct, cvxpy_entry  # noqa: E402
from benchlib.env_cases import run_env_cases  # noqa: E402
from benchlib.predict import predict_section  # noqa: E402
from benchlib.report import StdoutToStderr, output_path, stats_ms  # noqa: E402
from benchlib.systems import (  # noqa: E402
    AGREE_TOL,
    FIXED_MODEL,
    closed_loop,
    compare,
    make_data,
    mecanum_system,
    quad_system,
    reduced_hessian,
    replay,
    tracker,
)

warnings.filterwarnings("ignore")

#: Where a full run (no ``--quick``, no ``--predict``) also writes its JSON.
RESULTS_JSON = Path(__file__).resolve().parents[1] / "docs" / "results" / "bench_online.json"


def main() -> None:
    """Parse the flags, run the sections, print the JSON (and write it, see ``--out``)."""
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

    out: dict[str, Any] = {"note": "times in ms; update_plus_solve = QP data update + ProxQP solve",
                           "agree_tol": AGREE_TOL}
    t0 = time.perf_counter()
    with StdoutToStderr():
        if not args.predict:
            _run(args, out, qpsolvers)
        out["predict"] = predict_section(args)
    out["wall_time_s"] = time.perf_counter() - t0
    text = json.dumps(out, indent=1)
    print(text)
    path = output_path(args, RESULTS_JSON)
    if path is not None:
        path.write_text(text + "\n")


def _run(args: argparse.Namespace, out: dict[str, Any], qpsolvers: ModuleType) -> None:
    """The synthetic systems' cross-checks, the data-size scaling and the env configurations."""
    for cfg in (mecanum_system(), quad_system()):
        res: dict[str, Any] = {"sizes": {k: cfg[k] for k in ("T_ini", "N", "T")}}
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
                cu, ct, sts = cvxpy_direct(tra, ref_log[:n_cmp], solver)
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
    scaling: dict[str, Any] = {}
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
