"""The real env configurations: data through the env, plan and tracker as ``safe-deepc demo``.

Per env, closed loops with ProxQP, the active set and DAQP; every solver replayed on the active
set's logged states; the cvxpy direct form of the tracker's own problem on the same states.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from safe_deepc_gym.control import DeePCTracker

from .direct import (
    CVXPY_CLARABEL_LS,
    CVXPY_TIGHT,
    cvxpy_direct,
    cvxpy_direct_least_squares,
    cvxpy_entry,
)
from .report import stats_ms
from .systems import Log, compare, logged_step, replay


def env_case(name: str, seed: int = 0
             ) -> tuple[Any, Callable[..., DeePCTracker], dict[str, Any]]:
    """Data through the env, plan and tracker options exactly as ``safe-deepc demo``."""
    import gymnasium as gym

    from safe_deepc_gym.experiments import demo

    env_id = {"mecanum": "SafeDeePC-Mecanum-v0", "quadcopter": "SafeDeePC-Quadcopter-v0"}[name]
    cfg = demo.DEMO_SETTINGS[env_id]
    env: Any = gym.make(env_id, max_episode_steps=cfg["max_steps"])
    if cfg.get("velocity_loop"):
        env = demo.QuadVelocityLoop(env)
    data = demo.demo_data(env, cfg, seed=seed)
    plan = demo.demo_plan(env.unwrapped.scene, cfg, seed=seed)

    def make(solver: str, robust: bool | None = None, **extra: Any) -> DeePCTracker:
        if robust is not None:
            extra["robust"] = robust
        return demo.demo_tracker(env, data, plan, cfg, solver=solver, **extra)

    return env, make, cfg


def env_closed_loop(env: Any, tr: DeePCTracker, steps: int, seed: int = 0
                    ) -> tuple[dict[str, Any], Log]:
    """An episode of ``tr`` in ``env`` (at most ``steps``): per-step times and the log."""
    obs, info = env.reset(seed=seed)
    tr.reset()
    log: Log = []
    reached = False
    for _ in range(steps):
        a, _ = tr.predict(obs, output=info["output"])
        log.append(logged_step(tr, info["output"]))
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


def _jsonable(v: Any) -> Any:
    """A tracker option as JSON: a scalar as it is, an array by its kind."""
    return v if np.ndim(v) == 0 else "matrix" if np.ndim(v) == 2 else "vector"


def run_env_cases(args: argparse.Namespace, out: dict[str, Any]) -> None:
    """``out["env_mecanum"]``, ``out["env_quadcopter"]``: the env configurations' results."""
    for name in ("mecanum", "quadcopter"):
        env, make, cfg = env_case(name)
        res: dict[str, Any] = {
            "sizes": {k: cfg[k] for k in ("T_ini", "N", "T")},
            "formulation": "ROPT" if cfg["robust"] else "OPT",
            "tracker": {k: _jsonable(v) for k, v in cfg["tracker"].items()}}
        logs: dict[str, Log] = {}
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
                    cu, ct, sts = cvxpy_direct(make("active_set", **cmp_kw), log_d, solver)
                    res[f"cvxpy_deepc_ROPT_{solver}"] = cvxpy_entry(
                        cu, ct, sts, cmp_u, cmp_t, cmp_ok, CVXPY_TIGHT[solver])
                except Exception as e:  # noqa: BLE001
                    res[f"cvxpy_deepc_ROPT_{solver}"] = {"error": repr(e)}
        else:
            res["cvxpy_compared_as"] = "the tracker's DeePC problem in the direct form in g"
            for solver in ("OSQP", "CLARABEL"):
                try:
                    cu, ct, sts = cvxpy_direct(make("active_set"), log, solver)
                    res[f"cvxpy_{solver}"] = cvxpy_entry(cu, ct, sts, ours_u, ours_t, ours_ok,
                                                         CVXPY_TIGHT[solver])
                except Exception as e:  # noqa: BLE001
                    res[f"cvxpy_{solver}"] = {"error": repr(e)}
        env.close()
        out[f"env_{name}"] = res
