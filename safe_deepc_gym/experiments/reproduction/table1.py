"""Table 1 of the paper: four controllers on the two-obstacle scene (Sec. 6.2).

:func:`run_table1` runs, on ``two_obstacles`` with the point robot (``SafeDeePC-Workspace2D-v0``,
noise-free, ``y+ = y + 0.1 u``, ``|u_x| + |u_y| <= 1``), Algorithm 4 (:class:`DeePCTracker` on
the paper's homothetic safe sets), MIP-based DeePC, subspace-identification DeePC and
model-based MPC on one shared data set, each in the closed loop of
:func:`~safe_deepc_gym.experiments.rollout.run_closed_loop`.

Measurements
------------
* *offline time*: computation before the first control step -- the planner (Algorithms 1-3, or
  the MILP), the N4SID identification, and building the controller (Hankel SVD / condensing /
  QP set-up). Collecting the data is an experiment on the robot, not computation; its wall time
  is reported separately and not counted.
* *online time*: the summed wall-clock time of the controller calls (measurement in, input
  out: switching logic, QP update and solve, fallback checks), not only the solver's time.
* ``t_end``: the first step at which the output is in the target set.
* ``J_p = sum_{t=1}^{t_end} ||y_t - y_end||_Q^2 + ||u_{t-1}||_R^2`` with ``Q = diag(30, 30)``,
  ``R = diag(0.5, 0.5)`` and ``y_end`` the target point (1.4, 0.8); ``u_{t-1}`` is the input that
  produced ``y_t`` (the literal formula of Sec. 6.2). ``dt * J_p`` is reported beside it as our
  reading of the paper's scaling (see :func:`jp_lower_bound`).
* clearance: the exact distance of ``y_t`` to the nearest obstacle, ``t = 0..t_end``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import safe_deepc_gym.envs  # noqa: F401  (registers the environments)

from ..._typing import FloatArray
from ...baselines import (
    MIPDeePC,
    ModelMPC,
    SubspaceSafeSetController,
    timed_reference,
)
from ...control import DeePCTracker
from ...data import collect_data
from ...envs import unwrap_safe_env
from ...envs.profiles import DEMO_SETTINGS
from ...planning import SetShape, plan_safe_sets
from ..rollout import Rollout, run_closed_loop

__all__ = [
    "METHODS",
    "PAPER_CLEARANCE",
    "PAPER_TABLE1",
    "Q_COST",
    "R_COST",
    "TABLE1_WEIGHTS",
    "WS2D",
    "MethodRun",
    "Table1Result",
    "jp_lower_bound",
    "plan_path",
    "run_table1",
    "table1_variants",
]

#: Table 1 of the paper: offline s, online s, t_end, online s per step, J_p.
PAPER_TABLE1: dict[str, tuple[float, float, int, float, float]] = {
    "MIP-based DeePC": (58.536, 0.115, 44, 0.0026, 48.29),
    "Algorithm 4": (6.382, 0.088, 41, 0.0022, 45.96),
    "Subspace identification DeePC": (12.365, 0.073, 42, 0.0017, 46.35),
    "MPC": (6.382, 0.049, 39, 0.0012, 42.56),
}
#: What Fig. 12 of the paper shows about each method's clearance (no numbers are printed).
PAPER_CLEARANCE: dict[str, str] = {
    "MIP-based DeePC": "violates d_min",
    "Algorithm 4": ">= d_min",
    "Subspace identification DeePC": ">= d_min",
    "MPC": "violates d_min",
}
#: Remark 5.2 weights ``(q, r)`` (``Q = q I``, ``R = r I``) of Algorithm 4 and of the subspace
#: baseline in Table 1: the paper's ``Q`` of ``J_p`` on the tracking error and no input penalty
#: (the inputs are limited by ``U`` alone). The demo's Workspace2D weights ``(30, 0.5)`` (the
#: paper's ``J_p`` weights) are run beside them (``reproduce_all``), see docs/reproduction.md.
TABLE1_WEIGHTS: tuple[float, float] = (30.0, 0.0)
#: Algorithm 4's tracker options in the reproduction: the paper's OPT (11) as written (no
#: ``lambda_g``, the "deepc" predictor, absolute outputs), solved by the default DAQP. Not the
#: profile's options (``DEMO_SETTINGS``): those are tuned for ``from_env`` under noise (ROPT,
#: regularised, least-squares predictor), and reading them here had changed Algorithm 4's run
#: from 59 to 67 steps when the profile changed.
PAPER_ALG4_TRACKER: dict[str, Any] = dict(solver="daqp")

#: The point robot.
WS2D = "SafeDeePC-Workspace2D-v0"
Q_COST = np.diag([30.0, 30.0])
R_COST = np.diag([0.5, 0.5])
METHODS = tuple(PAPER_TABLE1)

@dataclass
class MethodRun:
    """One closed-loop run of one method."""

    name: str
    offline_s: dict[str, float]
    online_s: float
    steps: int
    reached: bool
    cost: float
    clearance: FloatArray
    outputs: FloatArray
    inputs: FloatArray
    step_times: FloatArray
    fallbacks: int = 0
    planned_path: FloatArray | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    dt: float = 0.1

    @property
    def cost_dt(self) -> float:
        """``dt * J_p``: our reading of the paper's scaling (see :func:`jp_lower_bound`)."""
        return self.dt * self.cost

    @property
    def offline_total(self) -> float:
        """Summed offline computation time (s)."""
        return float(sum(self.offline_s.values()))

    @property
    def per_step(self) -> float:
        """Online time per step (s)."""
        return self.online_s / max(self.steps, 1)

    @property
    def min_clearance(self) -> float:
        """Minimum clearance over the run (m)."""
        return float(np.min(self.clearance))

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {
            "method": self.name,
            "offline_s": round(self.offline_total, 6),
            "offline_breakdown_s": {k: round(v, 6) for k, v in self.offline_s.items()},
            "online_s": round(self.online_s, 6),
            "t_end": self.steps,
            "reached": self.reached,
            "online_per_step_s": round(self.per_step, 7),
            "step_time_max_s": round(float(np.max(self.step_times)), 6) if self.steps else 0.0,
            "J_p": round(self.cost, 4),
            "dt_J_p": round(self.cost_dt, 4),
            "min_clearance_m": round(self.min_clearance, 5),
            "fallbacks": self.fallbacks,
            **{k: v for k, v in self.extras.items() if isinstance(v, (int, float, str, bool))},
        }


@dataclass
class Table1Result:
    """The Sec. 6.2 comparison."""

    runs: dict[str, MethodRun]
    scene: Any
    plan: Any
    mip_path: FloatArray
    settings: dict[str, Any]
    data_collection_s: float

    def rows(self) -> list[dict[str, Any]]:
        """One summary per method in the paper's order."""
        return [self.runs[m].summary() for m in METHODS if m in self.runs]


class _Baseline:
    """A Table 1 baseline (``reset(y0)``, ``control(y)``, ``observe(u)``) as a rollout policy."""

    def __init__(self, controller: Any, start: Any) -> None:
        self.controller = controller
        self.start = start

    def reset(self) -> None:
        """Start the baseline at the scene's start."""
        self.controller.reset(self.start)

    def predict(self, observation: Any, *, output: Any) -> tuple[FloatArray, None]:
        """The baseline's input for the measured output."""
        return self.controller.control(np.asarray(output, dtype=np.float64)), None

    def observe(self, u: Any, y: Any) -> None:
        """Report the applied input (the baselines read the output in ``control``)."""
        self.controller.observe(u)


def _cost(outputs: FloatArray, inputs: FloatArray, y_end: FloatArray) -> float:
    e = outputs[1:] - y_end
    return float(np.einsum("ti,ij,tj->", e, Q_COST, e)
                 + np.einsum("ti,ij,tj->", inputs, R_COST, inputs))


def jp_lower_bound(start: Any, y_end: Any, *, step: float = 0.1, q: float = 30.0) -> float:
    """A lower bound of the literal ``J_p`` of Sec. 6.2 over *every* admissible trajectory.

    With ``y_{t+1} = y_t + dt u_t`` and ``|u_x| + |u_y| <= 1`` the output moves at most
    ``step = dt * max ||u||_2 = 0.1`` m per step, so ``||y_t - y_end|| >= d_0 - t step`` and
    ``J_p >= q sum_{t>=1} max(0, d_0 - t step)^2`` (the input term dropped), whatever the obstacles.

    Parameters
    ----------
    start, y_end : array_like
        The start and the target point.
    step : float
        Largest distance covered in one step (m).
    q : float
        ``Q = q I``.

    Returns
    -------
    float
    """
    if not step > 0:
        raise ValueError(f"step must be > 0 (metres per step), got {step}")
    d0 = float(np.linalg.norm(np.asarray(y_end, dtype=np.float64)
                              - np.asarray(start, dtype=np.float64)))
    t = np.arange(1, int(np.ceil(d0 / step)) + 1)
    return float(q * np.sum(np.maximum(d0 - t * step, 0.0) ** 2))


def run_table1(
    *,
    seed: int = 0,
    T: int = 200,  # noqa: N803
    T_ini: int = 4,  # noqa: N803
    N: int = 10,  # noqa: N803
    max_steps: int = 400,
    alg4_weights: tuple[float, float] | None = TABLE1_WEIGHTS,
    mip_options: dict[str, Any] | None = None,
    methods: tuple[str, ...] = METHODS,
    set_shape: SetShape = "homothety",
) -> Table1Result:
    """Run the Sec. 6.2 comparison on ``two_obstacles``.

    Parameters
    ----------
    seed : int
        Seeds data collection, the env and the planner (runs are reproducible).
    T : int
        Data length (samples).
    T_ini, N : int
        Initial length and horizon of every predictive controller.
    max_steps : int
        Episode cap.
    alg4_weights : (q, r) or None
        Remark 5.2 weights ``Q = q I``, ``R = r I`` of Algorithm 4 *and* of the subspace
        baseline (same objective for both); ``None``: the pure objective ``beta_N`` of (11).
        Algorithm 4's other tracker options are :data:`PAPER_ALG4_TRACKER`.
    mip_options : dict, optional
        Passed to :func:`~safe_deepc_gym.baselines.plan_mip_path`.
    methods : tuple of str
        Subset of the four method names.
    set_shape : {"homothety", "box", "iris"}
        Safe-set shape of the planner (Table 1: the paper's homothetic sets).

    Returns
    -------
    Table1Result
    """
    unknown = set(methods) - set(METHODS)
    if unknown:
        raise ValueError(f"unknown methods {sorted(unknown)}; choose from {list(METHODS)}")
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles",
                   max_episode_steps=max_steps + 1)
    base = unwrap_safe_env(env)
    scene = base.scene
    oi = [int(i) for i in base.output_indices]
    U = base.input_set
    dt = float(base.dt)
    y_end = np.asarray(scene.target.center, dtype=np.float64)
    t0 = time.perf_counter()
    data = collect_data(env, T, seed=seed)
    t_data = time.perf_counter() - t0

    t0 = time.perf_counter()
    plan = plan_safe_sets(scene, seed=seed, set_shape=set_shape)
    t_plan = time.perf_counter() - t0
    qw = None if alg4_weights is None else (alg4_weights[0] * np.eye(2),
                                            alg4_weights[1] * np.eye(2))
    # Algorithm 4's tracker options: the paper's OPT (11) (no regularisation, the "deepc"
    # predictor), with Q and R from ``alg4_weights``
    tkw = dict(PAPER_ALG4_TRACKER)
    path = plan_path(plan, scene)
    runs: dict[str, MethodRun] = {}

    def finish(name: str, offline: dict[str, float], roll: Rollout, fallbacks: int,
               planned: FloatArray | None, **extras: Any) -> None:
        ys = roll.outputs[:, oi]
        runs[name] = MethodRun(
            name=name, offline_s=offline, online_s=float(roll.step_times.sum()),
            steps=roll.steps, reached=roll.reached, cost=_cost(ys, roll.inputs, y_end),
            clearance=roll.clearance, outputs=ys, inputs=roll.inputs,
            step_times=roll.step_times, fallbacks=fallbacks, planned_path=planned,
            extras=extras, dt=dt,
        )

    # --- Algorithm 4 -------------------------------------------------------------------
    if "Algorithm 4" in methods:
        t0 = time.perf_counter()
        tracker = DeePCTracker(
            data, plan, T_ini=T_ini, N=N, robust=False, input_set=U, output_indices=oi,
            Q=None if qw is None else qw[0], R=None if qw is None else qw[1], **tkw,
        )
        t_build = time.perf_counter() - t0
        roll = run_closed_loop(env, tracker, seed, max_steps=max_steps)
        st = tracker.stats
        active = np.array([d.active_set for d in tracker.diagnostics], dtype=int)
        adv = np.diff(active) if active.size > 1 else np.zeros(0, dtype=int)
        refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, scene.dim)
        gaps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        finish("Algorithm 4", {"planning": t_plan, "deepc_build": t_build}, roll,
               int(st.get("fallback_shifted", 0) + st.get("fallback_stop", 0)),
               path, n_sets=len(plan.sets),
               steps_with_switch=int(np.count_nonzero(adv > 0)),
               max_sets_advanced_per_step=int(adv.max(initial=0)),
               n_references=int(refs.shape[0]),
               mean_reference_spacing_m=float(gaps.mean()) if gaps.size else 0.0,
               planned_path_length_m=float(gaps.sum()))

    # --- MIP-based DeePC ---------------------------------------------------------------
    mip_pts = np.zeros((0, 2))
    if "MIP-based DeePC" in methods:
        mip = MIPDeePC(scene, data, T_ini=T_ini, N=N, Q=Q_COST, R=R_COST, input_set=U,
                       v_max=1.0, dt=dt, mip_options=mip_options)
        roll = run_closed_loop(env, _Baseline(mip, scene.start), seed, max_steps=max_steps)
        mip_pts = mip.path.points
        finish("MIP-based DeePC", dict(mip.timings), roll, mip.n_fallbacks, mip_pts,
               mip_binaries=mip.path.n_binaries, mip_K=int(mip.path.info["K"]),
               waypoint_min_clearance=float(mip.path.waypoint_clearance(scene).min()))

    # --- Subspace identification DeePC -------------------------------------------------
    if "Subspace identification DeePC" in methods:
        sub = SubspaceSafeSetController(
            data, plan, N=N, input_set=U, window=T_ini, rho=1.0,
            Q=None if qw is None else qw[0], R=None if qw is None else qw[1],
        )
        roll = run_closed_loop(env, _Baseline(sub, scene.start), seed, max_steps=max_steps)
        finish("Subspace identification DeePC", {"planning": t_plan, **sub.timings}, roll,
               sub.n_fallbacks, path, n4sid_order=sub.model.n_x)

    # --- Model-based MPC ---------------------------------------------------------------
    if "MPC" in methods:
        t0 = time.perf_counter()
        ref = timed_reference(plan_path(plan, scene), 1.0 * dt)
        mpc = ModelMPC(np.eye(2), dt * np.eye(2), np.eye(2), ref, N=N, Q=Q_COST, R=R_COST,
                       input_set=U, output_set=scene.workspace)
        t_build = time.perf_counter() - t0
        roll = run_closed_loop(env, _Baseline(mpc, scene.start), seed, max_steps=max_steps)
        finish("MPC", {"planning": t_plan, "mpc_build": t_build}, roll, mpc.n_fallbacks, path)
    env.close()
    settings = {"seed": seed, "T": T, "T_ini": T_ini, "N": N, "max_steps": max_steps,
                "alg4_weights": alg4_weights, "n_data_experiments": data.n_experiments,
                "set_shape": set_shape, "n_sets": len(plan.sets),
                "n_sets_before": int(plan.n_sets_before_simplification),
                "alg4_tracker_options": tkw,
                "jp_lower_bound": jp_lower_bound(scene.start, y_end)}
    return Table1Result(runs, scene, plan, mip_pts, settings, t_data)


def plan_path(plan: Any, scene: Any) -> FloatArray:
    """The planned path of the safe-set method: start, reference points, target center."""
    refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, scene.dim)
    return np.vstack([np.asarray(scene.start)[None], refs,
                      np.asarray(scene.target.center)[None]])


def table1_variants(*, seed: int = 0) -> list[dict[str, Any]]:
    """Algorithm 4 (and the subspace baseline) on ``two_obstacles`` with other settings.

    * the demo's Workspace2D weights ``Q = 30 I, R = 0.5 I`` (the paper's ``J_p`` weights) on
      the homothetic sets, for both set-based controllers;
    * the pure objective ``beta_N`` of (11), Algorithm 4 only;
    * the Table 1 weights on **box** safe sets (the demo's shape for the quadcopter and the
      mecanum robot), Algorithm 4 only -- not the paper's sets, so not in Table 1.

    Returns
    -------
    list of dict
        ``label``, ``method``, ``set_shape``, ``weights``, ``n_sets`` and the run's summary.
    """
    demo_w = DEMO_SETTINGS[WS2D].get("tracker", {})
    w_demo = (float(demo_w.get("Q", 30.0)), float(demo_w.get("R", 0.5)))
    out: list[dict[str, Any]] = []
    # (label, alg4_weights, methods, set_shape)
    variants: tuple[tuple[str, tuple[float, float] | None, tuple[str, ...], SetShape], ...] = (
        (f"demo weights Q = {w_demo[0]:g} I, R = {w_demo[1]:g} I, homothetic sets",
         w_demo, ("Algorithm 4", "Subspace identification DeePC"), "homothety"),
        ("pure objective beta_N of (11) (no Remark 5.2 terms), homothetic sets",
         None, ("Algorithm 4",), "homothety"),
        (f"Table 1 weights Q = {TABLE1_WEIGHTS[0]:g} I, R = {TABLE1_WEIGHTS[1]:g} I, box sets",
         TABLE1_WEIGHTS, ("Algorithm 4",), "box"),
    )
    for label, weights, methods, shape in variants:
        res = run_table1(seed=seed, alg4_weights=weights, methods=methods, set_shape=shape)
        for row in res.rows():
            wts = res.settings["alg4_weights"]
            last = np.asarray(res.runs[row["method"]].outputs, dtype=np.float64)[-1]
            out.append({"label": label, "set_shape": res.settings["set_shape"],
                        "weights": None if wts is None else list(wts),
                        "n_sets": res.settings["n_sets"],
                        "final_position": [round(float(x), 4) for x in last], **row})
    return out
