"""``DeePCTracker.predict()`` timed through the public API, the cvxpy direct form side by side.

Per configuration of :data:`PREDICT_CONFIGS`: ``env = gym.make(env_id)`` and
``policy = DeePCTracker.from_env(env, seed=0)`` with their defaults, closed-loop episodes
(:func:`predict_episodes`), the wall time of every ``predict`` call and the QP times inside it,
the same problem in cvxpy on the first logged states (:func:`cvxpy_on_log`), the yardsticks and
the issue's bar (:func:`scaled_figures`).
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control import DeePCTracker

from .direct import cvxpy_direct, cvxpy_direct_least_squares
from .lockstep import baseline_policies, predict_lockstep
from .report import tail_stats_ms
from .systems import closed_loop, compare, make_data, mecanum_system, tracker
from .yardstick import planning_yardstick, sampled_yardstick, yardstick_sampler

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


#: ``predict`` calls per sample of the yardstick taken during the episodes.
YARDSTICK_EVERY = 20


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
    (a :class:`.yardstick.Yardstick`): one sample every :data:`YARDSTICK_EVERY` calls,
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
            cu, ct, st = cvxpy_direct(view, part, solver)
        us.extend(cu)
        ts.extend(ct)
        sts.extend(st)
        i = j
    return np.array(us), ts, sts


def cvxpy_yardstick(n_states: int = YARDSTICK_STATES) -> dict[str, Any]:
    """A fixed cvxpy DeePC step to scale absolute times by (same run, any machine).

    The synthetic mecanum-like ROPT problem (:func:`.systems.mecanum_system`, ``make_data``
    seed 0, T = 200: deterministic data and states) in the direct form (:func:`cvxpy_direct`,
    OSQP at :data:`CVXPY_TIGHT`) on the first ``n_states`` states of its DAQP closed loop: the
    same QPs in every run, so its median changes only with the machine and its load. It is the
    problem of the synthetic ``mecanum`` ``cvxpy_OSQP`` cross-check (on the ProxQP run's states
    there).
    """
    cfg = mecanum_system()
    tr = tracker(cfg, make_data(cfg, cfg["T"]), True, solver="daqp")
    _, log = closed_loop(cfg, tr, n_states)
    _cu, ct, sts = cvxpy_direct(tr, log, "OSQP")
    return {"median_ms": float(np.median(ct[1:])) * 1e3, "count": len(ct) - 1,
            "statuses": dict(Counter(sts[1:])),
            "what": ("cvxpy direct-form DeePC step (OSQP, tight settings) of the synthetic "
                     "mecanum-like ROPT problem on the fixed states of its DAQP closed loop, "
                     "first (compiling) solve left out, same run")}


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
            "planning_yardstick_during": sampled_yardstick(
                sampler, f"sampled every {YARDSTICK_EVERY} predict calls, between the calls"),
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
