"""Online per-step timing of the DeePC tracker (OPT/ROPT) and cross-checks; prints JSON.

Per-step time = QP data update + solve (``setup_time + solve_time`` of the diagnostics), and the
whole ``predict`` call (``total``). Configurations (synthetic LTI systems of the paper's sizes, with
output noise so that the Hankel matrices have full rank, the worst case for the reduced size):

* mecanum-like: n_u=2, n_y=2, T_ini=20, N=10, T=200, U = {|v_x| + |v_y| <= 1};
* quadcopter-like: n_u=4, n_y=12, T_ini=10, N=10, T=246, U = [0, 2.4525]^4, 3 position outputs.

Side by side: the same ROPT in the direct formulation (decision variable g) as a parametrised
cvxpy problem with OSQP and Clarabel, every installed qpsolvers backend on the reduced QP, and the
scaling of the reduced form's per-step time with the number of data columns (mosaic data).

Real env configurations (data collected through the env, as ``safe-deepc demo`` does):
``env_mecanum`` (SafeDeePC-Mecanum-v0, 5 mm noise, box sets, the demo's ROPT settings) and
``env_quadcopter`` (SafeDeePC-Quadcopter-v0 linear, PD velocity loop, OPT); per-step times of the
closed loop with the persistent ProxQP solver and with the warm-started active-set solver
(:class:`~safe_deepc_gym.control.ActiveSetDenseQP`) measured side by side in the same run.

BLAS threads are limited to 1 before numpy is imported (the QPs are tiny; with 2 cores the
default thread pool adds milliseconds to the p95).

Usage: ``python scripts/bench_online.py [--steps 200] [--quick]``
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402

from safe_deepc_gym.control import DeePCTracker  # noqa: E402
from safe_deepc_gym.data import IOData, excitation_signal  # noqa: E402
from safe_deepc_gym.geometry import Polytope  # noqa: E402

warnings.filterwarnings("ignore")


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
        u_hist, y_hist = tr._u_hist.copy(), tr._y_hist.copy()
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
    """Same states as a logged run; returns first inputs and per-step update+solve times."""
    us, ts = [], []
    for u_hist, y_hist, y, active in log:
        tr.set_history(u_hist, y_hist)
        tr._active = active
        u, _ = tr.predict(None, output=y)
        d = tr.last_diagnostics
        us.append(u)
        ts.append(d.setup_time + d.solve_time)
    return np.array(us), ts


# ----------------------------------------------------------------- cvxpy
def cvxpy_direct(cfg, tr, log, solver):
    """The tracker's QP in the direct formulation (variable g) as a parametrised cvxpy problem.

    Same sets (tightened), references, weights, re-centring and beta regularisation as the
    tracker; tolerances tight on both sides (OSQP 1e-10 with polishing, Clarabel 1e-10).
    """
    import cvxpy as cp

    B = tr.model.blocks
    K, N, nu, ny, Ti = B.n_cols, tr.N, tr.n_u, tr.n_y, tr.T_ini
    npos = len(tr.output_indices)
    sel = np.array([k * ny + c for k in range(N) for c in tr.output_indices])
    Uf, Ysel = B.Uf, B.Yf[sel]
    rel = tr.model.relative_outputs
    probs = {}

    def build(j):
        F, h = tr._qp_sets[j]
        d = h - F @ tr.qp_references[j]
        g = cp.Variable(K)
        s = cp.Variable(ny * Ti)
        b = cp.Variable(N + 1)
        ui = cp.Parameter(nu * Ti)
        yi = cp.Parameter(ny * Ti)
        rhs = cp.Parameter(F.shape[0])  # F y_r in the (re-centred) coordinates
        yr = cp.Parameter(npos)
        u = Uf @ g
        y = Ysel @ g
        cons = [B.Up @ g == ui, b <= 1, b >= 0, b[1:] <= b[:-1]]
        cons.append(B.Yp @ g == yi + s if tr.robust else B.Yp @ g == yi)
        obj = b[N] * tr.rho + tr.aff.lambda_g * cp.sum_squares(g) + tr.beta_reg * cp.square(b[N])
        if tr.robust:
            obj = obj + tr.lambda_sigma * cp.sum_squares(s)
        for k in range(N):
            uk = u[k * nu:(k + 1) * nu]
            yk = y[k * npos:(k + 1) * npos]
            if tr._Fu.shape[0]:
                cons.append(tr._Fu @ uk <= tr._fu)
            cons.append(F @ yk - b[k + 1] * d <= rhs)
            if np.any(tr._Q):
                obj = obj + cp.quad_form(yk - yr, tr._Q)
            if np.any(tr._R):
                obj = obj + cp.quad_form(uk - tr.u_ref, tr._R)
        return cp.Problem(cp.Minimize(obj), cons), ui, yi, rhs, yr, g, F

    us, ts = [], []
    for u_hist, y_hist, _y, active in log:
        if active not in probs:
            probs[active] = build(active)
        prob, ui, yi, rhs, yr, g, F = probs[active]
        yh = y_hist[1:].copy()
        off = np.zeros(ny)
        for c in rel:
            off[c] = yh[-1, c]
        yh -= off
        off_sel = off[list(tr.output_indices)]
        ui.value = u_hist.ravel()
        yi.value = yh.ravel()
        yr.value = tr.qp_references[active] - off_sel
        rhs.value = F @ yr.value
        t0 = time.perf_counter()
        try:
            if solver == "OSQP":
                prob.solve(solver=cp.OSQP, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000,
                           polishing=True, warm_start=True)
            else:
                prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10,
                           tol_feas=1e-10)
        except Exception:  # noqa: BLE001
            g.value = None
        ts.append(time.perf_counter() - t0)
        us.append((Uf @ g.value)[:nu] if g.value is not None else np.full(nu, np.nan))
    return np.array(us), ts


# ------------------------------------------------------------ env configurations
def env_case(name, seed=0):
    """Data through the env, plan and tracker options exactly as ``safe-deepc demo``."""
    import gymnasium as gym

    from safe_deepc_gym.data import collect_data
    from safe_deepc_gym.experiments.demo import (
        DEMO_SETTINGS,
        QuadVelocityLoop,
        hold_position,
        roomiest_point,
    )
    from safe_deepc_gym.planning import plan_safe_sets

    env_id = {"mecanum": "SafeDeePC-Mecanum-v0", "quadcopter": "SafeDeePC-Quadcopter-v0"}[name]
    cfg = DEMO_SETTINGS[env_id]
    env = gym.make(env_id, max_episode_steps=cfg["max_steps"])
    base = env.unwrapped
    input_set = base.input_set
    if cfg.get("velocity_loop"):
        env = QuadVelocityLoop(env)
        input_set = env.input_set
        data = collect_data(env, cfg["T"], seed=seed, input_set=input_set)
    else:
        a = roomiest_point(base.scene)
        data = collect_data(env, cfg["T"], seed=seed, reset_options={"start": a},
                            pre_controller=hold_position(a, base.output_indices))
    plan = plan_safe_sets(base.scene, seed=seed, set_shape=cfg["set_shape"])
    tkw = dict(cfg["tracker"])
    tkw.pop("solver", None)
    for key, n in (("Q", len(base.output_indices)), ("R", data.n_u)):
        if key in tkw and np.ndim(tkw[key]) == 0:
            tkw[key] = float(tkw[key]) * np.eye(n)
    if "n_x" in cfg:
        tkw.update(n_x=cfg["n_x"], check_data=False)

    def make(solver, robust=None, **extra):
        return DeePCTracker(data, plan, T_ini=cfg["T_ini"], N=cfg["N"],
                            robust=cfg["robust"] if robust is None else robust,
                            input_set=input_set, output_indices=base.output_indices,
                            solver=solver, **{**tkw, **extra})

    return env, make, cfg


def env_closed_loop(env, tr, steps, seed=0):
    obs, info = env.reset(seed=seed)
    tr.reset()
    log = []
    reached = False
    for _ in range(steps):
        a, _ = tr.predict(obs, output=info["output"])
        log.append((tr._u_hist.copy(), tr._y_hist.copy(), info["output"], tr.active_set))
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


def run_env_cases(args, out):
    for name in ("mecanum", "quadcopter"):
        env, make, cfg = env_case(name)
        res = {"sizes": {k: cfg[k] for k in ("T_ini", "N", "T")},
               "formulation": "ROPT" if cfg["robust"] else "OPT",
               "tracker": {k: (v if np.ndim(v) == 0 else "matrix")
                           for k, v in cfg["tracker"].items()}}
        logs = {}
        for solver in ("proxsuite", "active_set"):
            r, logs[solver] = env_closed_loop(env, make(solver), cfg["max_steps"])
            res[solver] = r
        res["median_ratio_proxsuite_over_active_set"] = (
            res["proxsuite"]["update_plus_solve"]["median_ms"]
            / res["active_set"]["update_plus_solve"]["median_ms"])
        # same states for every solver: replay the active-set run's log
        log = logs["active_set"][: (30 if args.quick else 100)]
        ours_u, ours_t = replay(make("active_set"), log)
        prox_u, prox_t = replay(make("proxsuite", solver_options={"eps_abs": 1e-10,
                                                                  "max_iter": 20000}), log)
        res["replay_active_set"] = stats_ms(ours_t[1:])
        res["replay_proxsuite_eps1e-10"] = {**stats_ms(prox_t[1:]), "max_first_input_diff": float(
            np.nanmax(np.abs(prox_u - ours_u)))}
        # the direct cvxpy form is DeePC's (variable g); a least-squares-predictor config is
        # compared through the same tracker with predictor="deepc" on the same states
        # (as ROPT: OPT's hard y_ini on nearly exact, float32-rounded data is fitted in the
        # least-squares sense by the reduced form but imposed exactly by the direct one)
        cmp_kw: dict = {}
        if cfg["tracker"].get("predictor", "deepc") != "deepc":
            cmp_kw = {"predictor": "deepc", "robust": True, "lambda_sigma": 1e4}
            res["cvxpy_compared_as"] = "ROPT with predictor='deepc' (same states, same weights)"
            cmp_u, cmp_t = replay(make("active_set", **cmp_kw), log)
        else:
            cmp_u, cmp_t = ours_u, ours_t
        for solver in ("OSQP", "CLARABEL"):
            try:
                cu, ct = cvxpy_direct(None, make("active_set", **cmp_kw), log, solver)
                ok = np.all(np.isfinite(cu), axis=1)
                res[f"cvxpy_{solver}"] = {
                    **stats_ms(ct[1:]),
                    "max_first_input_diff": float(np.max(np.abs(cu[ok] - cmp_u[ok])))
                    if ok.any() else None,
                    "speedup_vs_ours_median": float(np.median(ct[1:]) / np.median(cmp_t[1:])),
                    "n_failed": int((~ok).sum()),
                }
            except Exception as e:  # noqa: BLE001
                res[f"cvxpy_{solver}"] = {"error": repr(e)}
        env.close()
        out[f"env_{name}"] = res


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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    import qpsolvers

    out = {"note": "times in ms; update_plus_solve = QP data update + ProxQP solve"}
    with _StdoutToStderr():
        _run(args, out, qpsolvers)
    print(json.dumps(out, indent=1))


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
            if robust:
                ref_log = log
                ours_u, ours_t = replay(tracker(cfg, data, True, solver="active_set"), log)
                res["ROPT_replay"] = stats_ms(ours_t[1:])
        # cvxpy side by side (ROPT)
        n_cmp = 30 if args.quick else min(len(ref_log), 100)
        for solver in ("OSQP", "CLARABEL"):
            try:
                cu, ct = cvxpy_direct(cfg, tr, ref_log[:n_cmp], solver)
                ok = np.all(np.isfinite(cu), axis=1)
                diff = float(np.max(np.abs(cu[ok] - ours_u[:n_cmp][ok]))) if ok.any() else None
                res[f"cvxpy_{solver}"] = {
                    **stats_ms(ct[1:]),
                    "max_first_input_diff": diff,
                    "speedup_vs_ours_median": float(np.median(ct[1:]) / np.median(ours_t[1:])),
                    "n_failed": int((~ok).sum()),
                }
            except Exception as e:  # noqa: BLE001
                res[f"cvxpy_{solver}"] = {"error": repr(e)}
        # every qpsolvers backend on the reduced QP
        backends = {}
        for s in qpsolvers.available_solvers:
            try:
                trb = tracker(cfg, data, True, solver=s)
                bu, bt = replay(trb, ref_log[:n_cmp])
                backends[s] = {**stats_ms(bt[1:]),
                               "max_first_input_diff": float(np.nanmax(np.abs(
                                   bu - ours_u[:n_cmp])))}
            except Exception as e:  # noqa: BLE001
                backends[s] = {"error": repr(e)}
        res["qpsolvers_reduced"] = backends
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
        scaling[str(T)] = {"columns": tr.model.n_cols, "build_s": build,
                           "n_omega": tr.aff.n_omega, **r["update_plus_solve"],
                           "active_set": ra["update_plus_solve"]}
    out["scaling_mecanum_ROPT"] = scaling
    run_env_cases(args, out)


if __name__ == "__main__":
    main()
