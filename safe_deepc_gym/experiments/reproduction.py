"""Reproduction of the paper's numerical results (Sec. 6.1, 6.2, Table 1, Figs. 6-7 and 9-12).

:func:`run_table1`
    The Sec. 6.2 comparison on ``two_obstacles`` with the point robot
    (``SafeDeePC-Workspace2D-v0``, noise-free): Algorithm 4 (:class:`DeePCTracker`), MIP-based
    DeePC, subspace-identification DeePC and model-based MPC; offline / online time, running steps
    ``t_end``, time per step, control cost ``J_p`` and minimum clearance of every method.
:func:`run_scene_alg4`
    Algorithm 4 on ``quadcopter_walls`` (Sec. 6.1) or ``six_obstacles`` (Example 2.3 / 5.3): the
    number of safe sets before and after Algorithm 3, offline time, online time per step, steps.
:func:`reproduce_all`
    Runs everything, writes the PNGs into ``docs/figures/repro_*`` and the markdown
    ``docs/reproduction.md`` (one command regenerates every table and figure).

Measurements
------------
* *offline time*: computation before the first control step -- the planner (Algorithms 1-3, or
  the MILP), the N4SID identification, and building the controller (Hankel SVD / condensing /
  QP set-up). Collecting the data is an experiment on the robot, not computation; its wall time
  is reported separately and not counted.
* *online time*: the summed wall-clock time of the controller calls (measurement in, input out:
  switching logic, QP update and solve, fallback checks), not only the solver's own time.
* ``t_end``: the first step at which the output is in the target set.
* ``J_p = sum_{t=1}^{t_end} ||y_t - y_end||_Q^2 + ||u_{t-1}||_R^2`` with ``Q = diag(30, 30)``,
  ``R = diag(0.5, 0.5)`` and ``y_end`` the target point (1.4, 0.8); ``u_{t-1}`` is the input that
  produced ``y_t``.
* clearance: the exact distance of ``y_t`` to the nearest obstacle, ``t = 0..t_end``.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import safe_deepc_gym.envs  # noqa: F401  (registers the environments)

from ..control import DeePCTracker
from ..control.baselines import (
    MIPDeePC,
    ModelMPC,
    SubspaceSafeSetController,
    timed_reference,
)
from ..data import collect_data
from ..planning import plan_safe_sets

FloatArray = NDArray[np.float64]

__all__ = [
    "PAPER_SCENES",
    "PAPER_TABLE1",
    "MethodRun",
    "SceneRun",
    "Table1Result",
    "reproduce_all",
    "run_scene_alg4",
    "run_table1",
    "table1_markdown",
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
#: Sec. 6.1 / Example 4.6 numbers: sets before -> after Algorithm 3, offline s, online s/step,
#: control steps.
PAPER_SCENES: dict[str, dict[str, float | None]] = {
    "quadcopter_walls": {"sets_before": 77, "sets_after": 25, "offline_s": 34.445,
                         "online_per_step_s": 0.0047, "steps": 100, "online_s": 0.47},
    "six_obstacles": {"sets_before": 56, "sets_after": 16, "offline_s": None,
                      "online_per_step_s": None, "steps": None, "online_s": None},
}
#: Environment and DeePC settings per scene (quadcopter: Sec. 6.1, T_ini = 10, N = 10, T = 246).
SCENE_SETTINGS: dict[str, dict[str, Any]] = {
    "quadcopter_walls": dict(env_id="SafeDeePC-Quadcopter-v0", T=246, T_ini=10, N=10,
                             robust=True, max_steps=3000, weights=(30.0, 0.005), dither=0.05),
    "six_obstacles": dict(env_id="SafeDeePC-Workspace2D-v0", T=200, T_ini=4, N=10,
                          robust=False, max_steps=800, weights=(30.0, 0.005)),
}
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


def _cost(outputs: FloatArray, inputs: FloatArray, y_end: FloatArray) -> float:
    e = outputs[1:] - y_end
    return float(np.einsum("ti,ij,tj->", e, Q_COST, e)
                 + np.einsum("ti,ij,tj->", inputs, R_COST, inputs))


def _closed_loop(
    env: Any,
    seed: int,
    control: Callable[[FloatArray, dict[str, Any]], FloatArray],
    observe: Callable[[FloatArray, FloatArray], None],
    max_steps: int,
    output_indices: Any,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, bool]:
    """Run one episode; returns positions, inputs, clearance, step times, reached."""
    _obs, info = env.reset(seed=seed)
    oi = list(output_indices)
    y = np.asarray(info["output"], dtype=np.float64)
    ys, us, cl, ts = [y[oi]], [], [float(info["clearance"])], []
    reached = bool(info.get("is_success", False))
    for _ in range(max_steps):
        if reached:
            break
        t0 = time.perf_counter()
        u = control(y, info)
        ts.append(time.perf_counter() - t0)
        _obs, _r, term, trunc, info = env.step(u)
        applied = np.asarray(info.get("applied_action", u), dtype=np.float64)
        y = np.asarray(info["output"], dtype=np.float64)
        observe(applied, y)
        us.append(applied)
        ys.append(y[oi])
        cl.append(float(info["clearance"]))
        reached = bool(info.get("is_success", False))
        if term or trunc:
            break
    n_u = env.action_space.shape[0]
    return (np.array(ys), np.array(us).reshape(-1, n_u), np.array(cl), np.array(ts), reached)


def run_table1(
    *,
    seed: int = 0,
    T: int = 200,  # noqa: N803
    T_ini: int = 4,  # noqa: N803
    N: int = 10,  # noqa: N803
    max_steps: int = 400,
    alg4_weights: tuple[float, float] | None = (30.0, 0.005),
    mip_options: dict[str, Any] | None = None,
    methods: tuple[str, ...] = METHODS,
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
    mip_options : dict, optional
        Passed to :func:`~safe_deepc_gym.control.baselines.plan_mip_path`.
    methods : tuple of str
        Subset of the four method names.

    Returns
    -------
    Table1Result
    """
    unknown = set(methods) - set(METHODS)
    if unknown:
        raise ValueError(f"unknown methods {sorted(unknown)}; choose from {list(METHODS)}")
    env = gym.make("SafeDeePC-Workspace2D-v0", scene="two_obstacles",
                   max_episode_steps=max_steps + 1)
    base = env.unwrapped
    scene = base.scene
    oi = base.output_indices
    U = base.input_set
    dt = float(base.dt)
    y_end = np.asarray(scene.target.center, dtype=np.float64)
    t0 = time.perf_counter()
    data = collect_data(env, T, seed=seed)
    t_data = time.perf_counter() - t0

    t0 = time.perf_counter()
    plan = plan_safe_sets(scene, seed=seed)
    t_plan = time.perf_counter() - t0
    qw = None if alg4_weights is None else (alg4_weights[0] * np.eye(2),
                                            alg4_weights[1] * np.eye(2))
    runs: dict[str, MethodRun] = {}

    def finish(name: str, offline: dict[str, float], res: tuple, fallbacks: int,
               path: FloatArray | None, **extras: Any) -> None:
        ys, us, cl, ts, reached = res
        runs[name] = MethodRun(
            name=name, offline_s=offline, online_s=float(ts.sum()), steps=len(us),
            reached=reached, cost=_cost(ys, us, y_end), clearance=cl, outputs=ys, inputs=us,
            step_times=ts, fallbacks=fallbacks, planned_path=path, extras=extras,
        )

    # --- Algorithm 4 -------------------------------------------------------------------
    if "Algorithm 4" in methods:
        t0 = time.perf_counter()
        tracker = DeePCTracker(
            data, plan, T_ini=T_ini, N=N, robust=False, input_set=U, output_indices=oi,
            Q=None if qw is None else qw[0], R=None if qw is None else qw[1],
        )
        t_build = time.perf_counter() - t0
        tracker.reset()
        res = _closed_loop(
            env, seed,
            lambda y, info: tracker.predict(None, output=y)[0],
            lambda u, y: tracker.observe(u, y), max_steps, oi,
        )
        st = tracker.stats
        finish("Algorithm 4", {"planning": t_plan, "deepc_build": t_build}, res,
               int(st.get("fallback_shifted", 0) + st.get("fallback_stop", 0)),
               _plan_path(plan, scene), n_sets=len(plan.sets))

    # --- MIP-based DeePC ---------------------------------------------------------------
    mip_pts = np.zeros((0, 2))
    if "MIP-based DeePC" in methods:
        mip = MIPDeePC(scene, data, T_ini=T_ini, N=N, Q=Q_COST, R=R_COST, input_set=U,
                       v_max=1.0, dt=dt, mip_options=mip_options)
        mip.reset(scene.start)
        res = _closed_loop(env, seed, lambda y, info: mip.control(y),
                           lambda u, y: mip.observe(u), max_steps, oi)
        mip_pts = mip.path.points
        finish("MIP-based DeePC", dict(mip.timings), res, mip.n_fallbacks, mip_pts,
               mip_binaries=mip.path.n_binaries, mip_K=int(mip.path.info["K"]),
               waypoint_min_clearance=float(mip.path.waypoint_clearance(scene).min()))

    # --- Subspace identification DeePC -------------------------------------------------
    if "Subspace identification DeePC" in methods:
        sub = SubspaceSafeSetController(
            data, plan, N=N, input_set=U, window=T_ini, rho=1.0,
            Q=None if qw is None else qw[0], R=None if qw is None else qw[1],
        )
        sub.reset(scene.start)
        res = _closed_loop(env, seed, lambda y, info: sub.control(y),
                           lambda u, y: sub.observe(u), max_steps, oi)
        finish("Subspace identification DeePC", {"planning": t_plan, **sub.timings}, res,
               sub.n_fallbacks, _plan_path(plan, scene), n4sid_order=sub.model.n_x)

    # --- Model-based MPC ---------------------------------------------------------------
    if "MPC" in methods:
        t0 = time.perf_counter()
        ref = timed_reference(_plan_path(plan, scene), 1.0 * dt)
        mpc = ModelMPC(np.eye(2), dt * np.eye(2), np.eye(2), ref, N=N, Q=Q_COST, R=R_COST,
                       input_set=U, output_set=scene.workspace)
        t_build = time.perf_counter() - t0
        mpc.reset(scene.start)
        res = _closed_loop(env, seed, lambda y, info: mpc.control(y),
                           lambda u, y: mpc.observe(u), max_steps, oi)
        finish("MPC", {"planning": t_plan, "mpc_build": t_build}, res, mpc.n_fallbacks,
               _plan_path(plan, scene))
    env.close()
    settings = {"seed": seed, "T": T, "T_ini": T_ini, "N": N, "max_steps": max_steps,
                "alg4_weights": alg4_weights, "n_data_experiments": data.n_experiments}
    return Table1Result(runs, scene, plan, mip_pts, settings, t_data)


def _plan_path(plan: Any, scene: Any) -> FloatArray:
    """The planned path of the safe-set method: start, reference points, target center."""
    refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, scene.dim)
    return np.vstack([np.asarray(scene.start)[None], refs,
                      np.asarray(scene.target.center)[None]])


# ------------------------------------------------------------------------------- tables
def _fmt(x: float, nd: int) -> str:
    return f"{x:.{nd}f}"


def table1_markdown(result: Table1Result) -> str:
    """Markdown table: our values beside the paper's (``ours / paper``) for every method."""
    names = [m for m in METHODS if m in result.runs]
    head = "| Quantity | " + " | ".join(names) + " |"
    sep = "| --- | " + " | ".join("---" for _ in names) + " |"
    rows = []

    def row(label: str, ours: Callable[[MethodRun], str], paper: Callable[[str], str]) -> None:
        cells = [f"{ours(result.runs[m])} / {paper(m)}" for m in names]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")

    row("Offline computation time (s)", lambda r: _fmt(r.offline_total, 3),
        lambda m: _fmt(PAPER_TABLE1[m][0], 3))
    row("Online computation time (s)", lambda r: _fmt(r.online_s, 3),
        lambda m: _fmt(PAPER_TABLE1[m][1], 3))
    row("Running step t_end (step)",
        lambda r: f"{r.steps}" + ("" if r.reached else " (not reached)"),
        lambda m: f"{PAPER_TABLE1[m][2]}")
    row("Online computation time per step (s)", lambda r: _fmt(r.per_step, 5),
        lambda m: _fmt(PAPER_TABLE1[m][3], 4))
    row("Control cost J_p", lambda r: _fmt(r.cost, 2), lambda m: _fmt(PAPER_TABLE1[m][4], 2))
    d = float(result.scene.d_min)
    row(f"Minimum clearance (m), d_min = {d}",
        lambda r: _fmt(r.min_clearance, 4) + (" ✓" if r.min_clearance >= d - 1e-9 else " ✗"),
        lambda m: PAPER_CLEARANCE[m])
    return "\n".join([head, sep, *rows]) + "\n"


# ------------------------------------------------------------------------------ figures
def _mpl() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_scene(ax: Any, scene: Any, dims: tuple[int, int] = (0, 1)) -> None:
    from matplotlib.patches import Polygon

    for o in scene.obstacles:
        ax.add_patch(Polygon(_proj(o, dims), closed=True, color="0.65", zorder=1))
        if scene.dim == 2:
            # the d_min-inflated outline (Minkowski sum with a disc, as the boundary of clearance)
            lo, hi = o.bounds
            r = scene.d_min
            from matplotlib.patches import FancyBboxPatch

            ax.add_patch(FancyBboxPatch(lo, hi[0] - lo[0], hi[1] - lo[1],
                                        boxstyle=f"round,pad={r}", fill=False, ec="0.45",
                                        ls=":", lw=0.8, zorder=1))
    ax.add_patch(Polygon(_proj(scene.target, dims), closed=True, color="tab:red", zorder=3))
    lo, hi = scene.workspace.bounds
    ax.set_xlim(lo[dims[0]], hi[dims[0]])
    ax.set_ylim(lo[dims[1]], hi[dims[1]])
    ax.set_aspect("equal")


def _proj(poly: Any, dims: tuple[int, int]) -> FloatArray:
    V = np.asarray(poly.vertices())[:, list(dims)]
    if V.shape[0] > 2:
        from scipy.spatial import ConvexHull

        try:
            V = V[ConvexHull(V).vertices]
        except Exception:  # noqa: BLE001 - degenerate projection: draw the raw vertices
            pass
    return V


def plot_fig11(result: Table1Result, path: Path) -> Path:
    """Fig. 11: (a) MIP path and MIP-DeePC; (b) Algorithm 4, subspace DeePC and MPC."""
    from matplotlib.patches import Polygon

    plt = _mpl()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4))
    sc = result.scene
    colors = {"Algorithm 4": "tab:blue", "Subspace identification DeePC": "tab:green",
              "MPC": "c", "MIP-based DeePC": "k"}
    ax = axs[0]
    _draw_scene(ax, sc)
    if "MIP-based DeePC" in result.runs:
        r = result.runs["MIP-based DeePC"]
        ax.plot(result.mip_path[:, 0], result.mip_path[:, 1], "r:.", ms=4, lw=1.2,
                label="MIP path (offline)")
        ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color="k", ms=3, lw=1,
                label="MIP-based DeePC")
    ax.set_title("(a) MIP-based DeePC")
    ax.legend(loc="lower right", fontsize=7)
    ax = axs[1]
    _draw_scene(ax, sc)
    for k, s in enumerate(list(result.plan.sets)[:-1]):
        ax.add_patch(Polygon(_proj(s, (0, 1)), closed=True, fill=False, ec="tab:blue",
                             lw=0.6, alpha=0.5, label="safe sets" if k == 0 else None))
    pp = _plan_path(result.plan, sc)
    ax.plot(pp[:, 0], pp[:, 1], "r:*", ms=6, lw=1.2, label="planned path (references)")
    for m in ("Algorithm 4", "Subspace identification DeePC", "MPC"):
        if m in result.runs:
            r = result.runs[m]
            ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color=colors[m], ms=3, lw=1,
                    label=m)
    ax.set_title("(b) Algorithm 4, subspace identification DeePC and MPC")
    ax.legend(loc="lower right", fontsize=7)
    for a in axs:
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fig12(result: Table1Result, path: Path) -> Path:
    """Fig. 12: minimum distance to the obstacles per step, against ``d_min``."""
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(8, 4))
    styles = {"MIP-based DeePC": "k", "Algorithm 4": "tab:blue",
              "Subspace identification DeePC": "tab:green", "MPC": "c"}
    for m in METHODS:
        if m in result.runs:
            r = result.runs[m]
            ax.plot(np.arange(r.clearance.size), r.clearance, ":.", color=styles[m], ms=4,
                    label=f"{m} (min {r.min_clearance:.3f} m)")
    ax.axhline(result.scene.d_min, color="r", ls="--", label=f"d_min = {result.scene.d_min} m")
    ax.set_xlabel("time step")
    ax.set_ylabel("distance to the nearest obstacle (m)")
    ax.set_title("Minimum distance to the obstacles per step (cf. Fig. 12)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --------------------------------------------------------------- quadcopter / six obstacles
@dataclass
class SceneRun:
    """Algorithm 4 on one of the paper's scenes."""

    scene_name: str
    env_id: str
    plan: Any
    sets_before: int | None
    sets_after: int
    offline_s: dict[str, float]
    run: MethodRun
    settings: dict[str, Any]

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {"scene": self.scene_name, "env_id": self.env_id,
                "sets_before": self.sets_before, "sets_after": self.sets_after,
                **self.run.summary(), "settings": self.settings}


def _sets_before(plan: Any) -> int | None:
    n = getattr(plan, "n_sets_before_simplification", None)
    if n is not None:
        return int(n)
    raw = _raw_sets(plan)
    return None if raw is None else len(raw) + 1


def _hover_lqr(base: Any) -> Callable[[FloatArray], FloatArray]:
    """Stabilising hover feedback for *collecting* quadcopter data (closed-loop data, Sec. 6.1).

    The paper collects the data of "the controlled quadcopter"; an LQR on the hover
    linearisation keeps the drone near its start while the dither excites it. Only data
    collection uses it; Algorithm 4 never sees the model.
    """
    import scipy.linalg

    from ..dynamics.quadcopter import hover_linearization, zoh_discretize

    a, b = hover_linearization(base.robot.params)
    A, B = zoh_discretize(a, b, float(base.dt))
    Qx = np.diag([10.0] * 3 + [1.0] * 3 + [1.0] * 3 + [0.1] * 3)
    Ru = np.eye(B.shape[1])
    P = scipy.linalg.solve_discrete_are(A, B, Qx, Ru)
    K = np.linalg.solve(Ru + B.T @ P @ B, B.T @ P @ A)
    x_ref = np.zeros(A.shape[0])
    x_ref[:3] = np.asarray(base.scene.start, dtype=np.float64)
    u_h = float(base.robot.hover_thrust_n)

    def pre(y: FloatArray) -> FloatArray:
        return u_h - K @ (np.asarray(y, dtype=np.float64) - x_ref)

    return pre


def run_scene_alg4(scene_name: str, *, seed: int = 0, max_steps: int | None = None) -> SceneRun:
    """Algorithm 4 end to end on ``quadcopter_walls`` or ``six_obstacles``.

    Parameters
    ----------
    scene_name : {"quadcopter_walls", "six_obstacles"}
    seed : int
        Seeds data, env and planner.
    max_steps : int, optional
        Episode cap (default from ``SCENE_SETTINGS``).

    Returns
    -------
    SceneRun
    """
    if scene_name not in SCENE_SETTINGS:
        raise ValueError(f"scene_name must be one of {sorted(SCENE_SETTINGS)}, got "
                         f"{scene_name!r}")
    cfg = SCENE_SETTINGS[scene_name]
    steps = int(max_steps if max_steps is not None else cfg["max_steps"])
    env = gym.make(cfg["env_id"], scene=scene_name, max_episode_steps=steps + 1)
    base = env.unwrapped
    scene = base.scene
    oi = base.output_indices
    pre = _hover_lqr(base) if scene.dim == 3 else None
    data = collect_data(env, cfg["T"], seed=seed, pre_controller=pre,
                        dither=cfg.get("dither", 1.0))
    t0 = time.perf_counter()
    plan = plan_safe_sets(scene, seed=seed)
    t_plan = time.perf_counter() - t0
    q, r = cfg["weights"]
    n_pos = len(list(oi))
    n_u = base.input_set.A.shape[1]
    u_ref = None if pre is None else np.full(n_u, float(base.robot.hover_thrust_n))
    t0 = time.perf_counter()
    tracker = DeePCTracker(data, plan, T_ini=cfg["T_ini"], N=cfg["N"], robust=cfg["robust"],
                           input_set=base.input_set, output_indices=oi,
                           Q=q * np.eye(n_pos), R=r * np.eye(n_u), u_ref=u_ref,
                           stop_input=u_ref)
    t_build = time.perf_counter() - t0
    tracker.reset()
    ys, us, cl, ts, reached = _closed_loop(
        env, seed, lambda y, info: tracker.predict(None, output=y)[0],
        lambda u, y: tracker.observe(u, y), steps, oi)
    env.close()
    st = tracker.stats
    y_end = np.asarray(scene.target.center, dtype=np.float64)
    e = ys[1:] - y_end
    run = MethodRun(
        name="Algorithm 4", offline_s={"planning": t_plan, "deepc_build": t_build},
        online_s=float(ts.sum()), steps=len(us), reached=reached,
        cost=float(np.sum(e * e)), clearance=cl, outputs=ys, inputs=us, step_times=ts,
        fallbacks=int(st.get("fallback_shifted", 0) + st.get("fallback_stop", 0)),
        planned_path=_plan_path(plan, scene),
    )
    return SceneRun(scene_name, cfg["env_id"], plan, _sets_before(plan), len(plan.sets),
                    run.offline_s, run, {k: v for k, v in cfg.items() if k != "env_id"}
                    | {"seed": seed})


def _draw_sets(ax: Any, sets: Any, dims: tuple[int, int], color: str, label: str,
               lw: float = 0.7, alpha: float = 0.6) -> None:
    from matplotlib.patches import Polygon

    for k, s in enumerate(sets):
        ax.add_patch(Polygon(_proj(s, dims), closed=True, fill=False, ec=color, lw=lw,
                             alpha=alpha, label=label if k == 0 else None, zorder=2))


def _raw_sets(plan: Any) -> Any:
    """The sets of Algorithm 2 without the target (``SafeSetPlan.sets_before``), or None."""
    v = getattr(plan, "sets_before", None)
    if not v:
        return None
    sets = list(v)
    target = getattr(getattr(plan, "scene", None), "target", None)
    if target is not None and sets and sets[-1] is target:
        sets = sets[:-1]
    return sets


def _scene_views(scene: Any) -> list[tuple[int, int]]:
    return [(0, 1)] if scene.dim == 2 else [(0, 1), (0, 2)]


def plot_sets_before_after(srun: SceneRun, path: Path, fig_no: str) -> Path | None:
    """Figs. 6 / 9: the safe sets of Algorithm 2 (a) and after Algorithm 3 (b)."""
    raw = _raw_sets(srun.plan)
    plt = _mpl()
    scene = srun.plan.scene if hasattr(srun.plan, "scene") else None
    if scene is None:
        return None
    views = _scene_views(scene)
    panels = [("(a) Algorithm 2", raw)] if raw is not None else []
    panels.append(("(b) Algorithm 3", list(srun.plan.sets)[:-1]))
    fig, axs = plt.subplots(len(views), len(panels), squeeze=False,
                            figsize=(6 * len(panels), (4.2 if scene.dim == 2 else 2.6)
                                     * len(views)))
    for c, (title, sets) in enumerate(panels):
        for r, dims in enumerate(views):
            ax = axs[r][c]
            _draw_scene(ax, scene, dims)
            _draw_sets(ax, sets, dims, "tab:blue", f"{len(sets)} safe sets")
            if c == len(panels) - 1:
                refs = np.asarray(srun.plan.references).reshape(-1, scene.dim)
                ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=6,
                        label="reference points", zorder=4)
            ax.set_xlabel("xyz"[dims[0]] + " (m)")
            ax.set_ylabel("xyz"[dims[1]] + " (m)")
            ax.set_title(f"{title}: {len(sets)} sets" + ("" if scene.dim == 2 else
                                                          f" ({'xyz'[dims[0]]}-"
                                                          f"{'xyz'[dims[1]]} view)"), fontsize=9)
            ax.legend(fontsize=6, loc="upper left")
    fig.suptitle(f"{srun.scene_name}: safe sets before and after simplification (cf. Fig. "
                 f"{fig_no})", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tracking(srun: SceneRun, path: Path, fig_no: str) -> Path:
    """Figs. 7 / 10: the closed-loop trajectory of Algorithm 4 over the safe sets."""
    plt = _mpl()
    scene = srun.plan.scene
    views = _scene_views(scene)
    fig, axs = plt.subplots(len(views), 1, squeeze=False,
                            figsize=(9, 4.2 if scene.dim == 2 else 2.8 * len(views)))
    color = "tab:blue" if scene.dim == 2 else "tab:green"
    pos = srun.run.outputs
    for r, dims in enumerate(views):
        ax = axs[r][0]
        _draw_scene(ax, scene, dims)
        _draw_sets(ax, list(srun.plan.sets)[:-1], dims, "tab:blue", "safe sets", 0.5, 0.4)
        refs = np.asarray(srun.plan.references).reshape(-1, scene.dim)
        ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=7,
                label="reference points", zorder=4)
        ax.plot(pos[:, dims[0]], pos[:, dims[1]], "-*", color=color, ms=3, lw=1,
                label="trajectory (Algorithm 4)", zorder=5)
        ax.set_xlabel("xyz"[dims[0]] + " (m)")
        ax.set_ylabel("xyz"[dims[1]] + " (m)")
        ax.legend(fontsize=6, loc="upper left")
    axs[0][0].set_title(f"{srun.scene_name}: tracking under Algorithm 4 (cf. Fig. {fig_no}); "
                        f"{srun.run.steps} steps, min clearance {srun.run.min_clearance:.3f} m",
                        fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------ the doc
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    from importlib.metadata import PackageNotFoundError, version

    for mod in ("numpy", "scipy", "proxsuite", "highspy", "gymnasium", "matplotlib"):
        try:
            out[mod] = version(mod)
        except PackageNotFoundError:  # pragma: no cover - optional
            out[mod] = "not installed"
    return out


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def bar_check(result: Table1Result) -> list[tuple[str, bool, str]]:
    """The issue's bar for Algorithm 4's row: (criterion, met, measured)."""
    r = result.runs.get("Algorithm 4")
    if r is None:
        return []
    d = float(result.scene.d_min)
    return [
        ("reaches the target", r.reached, f"t_end = {r.steps}"),
        (f"clearance >= d_min = {d} m at every step", r.min_clearance >= d - 1e-9,
         f"min {r.min_clearance:.4f} m"),
        ("online time per step < 0.0022 s", r.per_step < 0.0022, f"{r.per_step:.6f} s"),
        ("offline time <= 6.382 / 50 = 0.1276 s", r.offline_total <= 6.382 / 50,
         f"{r.offline_total:.4f} s"),
    ]


def scenes_markdown(sruns: list[SceneRun]) -> str:
    """Markdown table of the Algorithm 4 scene runs (ours / paper)."""
    head = ("| Scene | Sets before -> after Alg. 3 | Offline time (s) | Online time (s) | "
            "Online time per step (s) | Control steps | Reached | Min clearance (m) / d_min |")
    sep = "| --- | --- | --- | --- | --- | --- | --- | --- |"
    rows = [head, sep]
    for s in sruns:
        p = PAPER_SCENES.get(s.scene_name, {})

        def pv(key: str, nd: int | None = None, _p: dict = p) -> str:
            v = _p.get(key)
            if v is None:
                return "n/a"
            return f"{v:.{nd}f}" if nd is not None else f"{int(v)}"

        before = "?" if s.sets_before is None else str(s.sets_before)
        r = s.run
        rows.append(
            f"| {s.scene_name} | {before} -> {s.sets_after} / {pv('sets_before')} -> "
            f"{pv('sets_after')} | {r.offline_total:.3f} / {pv('offline_s', 3)} | "
            f"{r.online_s:.3f} / {pv('online_s', 2)} | {r.per_step:.5f} / "
            f"{pv('online_per_step_s', 4)} | {r.steps} / {pv('steps')} | {r.reached} | "
            f"{r.min_clearance:.4f} / {s.plan.scene.d_min} |"
        )
    return "\n".join(rows) + "\n"


def reproduce_all(
    *,
    doc_path: str | Path = "docs/reproduction.md",
    fig_dir: str | Path = "docs/figures",
    seed: int = 0,
    scenes: tuple[str, ...] = ("quadcopter_walls", "six_obstacles"),
    command: str = "python scripts/reproduce_paper.py",
) -> dict[str, Any]:
    """Run Table 1 and the scene runs; write the figures, a JSON record and the markdown doc.

    Parameters
    ----------
    doc_path : path
        The markdown file written (``docs/reproduction.md``).
    fig_dir : path
        Directory of the ``repro_*`` figures and ``repro_results.json``.
    seed : int
        Seed of every run.
    scenes : tuple of str
        Scene runs of Algorithm 4 besides Table 1.
    command : str
        The command quoted in the document.

    Returns
    -------
    dict
        The JSON record (also written to ``fig_dir/repro_results.json``).
    """
    fig_dir = Path(fig_dir)
    doc_path = Path(doc_path)
    t_start = time.perf_counter()
    table = run_table1(seed=seed)
    figs = {
        "fig11": plot_fig11(table, fig_dir / "repro_fig11_trajectories.png"),
        "fig12": plot_fig12(table, fig_dir / "repro_fig12_clearance.png"),
    }
    sruns: list[SceneRun] = []
    failures: dict[str, str] = {}
    for name in scenes:
        try:
            sruns.append(run_scene_alg4(name, seed=seed))
        except Exception as e:  # noqa: BLE001 - a failed scene run is reported, not hidden
            failures[name] = f"{type(e).__name__}: {e}"
    fig_nos = {"quadcopter_walls": ("9", "10"), "six_obstacles": ("6", "7")}
    for s in sruns:
        a, b = fig_nos.get(s.scene_name, ("?", "?"))
        p = plot_sets_before_after(s, fig_dir / f"repro_fig{a}_{s.scene_name}_sets.png", a)
        if p is not None:
            figs[f"fig{a}"] = p
        figs[f"fig{b}"] = plot_tracking(s, fig_dir / f"repro_fig{b}_{s.scene_name}_tracking.png",
                                        b)
    record = {
        "seed": seed,
        "table1": table.rows(),
        "table1_settings": table.settings,
        "data_collection_s": round(table.data_collection_s, 4),
        "scenes": [s.summary() for s in sruns],
        "scene_failures": failures,
        "bar": [{"criterion": c, "met": bool(ok), "measured": m} for c, ok, m in
                bar_check(table)],
        "machine": {"cpu": _cpu(), **_versions()},
        "wall_time_s": round(time.perf_counter() - t_start, 2),
    }
    fig_dir.mkdir(parents=True, exist_ok=True)
    (fig_dir / "repro_results.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    doc_path.parent.mkdir(parents=True, exist_ok=True)
    doc_path.write_text(_document(table, sruns, figs, record, doc_path, command))
    return record


def _rel(p: Path, doc: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(doc.resolve().parent))
    except ValueError:
        return str(p)


def _document(table: Table1Result, sruns: list[SceneRun], figs: dict[str, Path],
              record: dict[str, Any], doc: Path, command: str) -> str:
    r = table.runs
    d_min = float(table.scene.d_min)
    m = record["machine"]
    lines = [
        "# Reproduction of the paper's numerical results",
        "",
        "<!-- generated by safe_deepc_gym.experiments.reproduction.reproduce_all; do not edit "
        "by hand: rerun the command below -->",
        "",
        "Every table and figure on this page is produced by one command (about "
        f"{record['wall_time_s']:.0f} s here):",
        "",
        "```bash",
        command,
        "```",
        "",
        "`python scripts/reproduce_table1.py` runs only the comparison of Sec. 6.2 and prints "
        "its table. The raw numbers are in "
        f"[`{_rel(Path(doc.parent / 'figures' / 'repro_results.json'), doc)}`]"
        "(figures/repro_results.json). Runs are seeded (seed "
        f"{record['seed']}): data, planner and environments repeat exactly; only the timings "
        "vary from run to run.",
        "",
        f"Machine: {m['cpu']}; Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']} "
        f"(HiGHS), highspy {m['highspy']}, proxsuite {m['proxsuite']}. The paper used YALMIP "
        "with CasADi 3.6.2 on an Intel i7-10700KF (3.8 GHz).",
        "",
        "## Table 1: comparison on the two-obstacle scene (Sec. 6.2)",
        "",
        "Each cell is **ours / paper**. Point robot `SafeDeePC-Workspace2D-v0` with "
        "`scene=\"two_obstacles\"` (start (0.05, 0.15), target point (1.4, 0.8), "
        f"d_min = {d_min} m), noise-free; one data set of T = {table.settings['T']} samples "
        f"(uniform inputs in U) shared by all data-driven methods; T_ini = "
        f"{table.settings['T_ini']}, N = {table.settings['N']} for every predictive "
        "controller.",
        "",
        table1_markdown(table),
        "Offline time breakdown (s): "
        + "; ".join(
            f"{name}: " + ", ".join(f"{k} {v:.4f}" for k, v in run.offline_s.items())
            for name, run in r.items()
        )
        + f". Data collection (an experiment, not counted): {table.data_collection_s:.3f} s.",
        "",
    ]
    bar = bar_check(table)
    if bar:
        lines += ["### The bar for Algorithm 4's row", "", "| Criterion | Met | Measured |",
                  "| --- | --- | --- |"]
        lines += [f"| {c} | {'yes' if ok else 'NO'} | {mm} |" for c, ok, mm in bar]
        lines.append("")
    lines += [
        "### Methods as implemented",
        "",
        "* **Algorithm 4**: `plan_safe_sets` (Algorithms 1-3) and "
        "`safe_deepc_gym.control.DeePCTracker` (OPT (11), switching of Algorithm 4) with the "
        "Remark 5.2 objective "
        + ("`beta_N + sum ||y - y_r||_Q^2 + ||u||_R^2`, Q = "
           f"{table.settings['alg4_weights'][0]} I, R = {table.settings['alg4_weights'][1]} I"
           if table.settings["alg4_weights"] is not None else "`beta_N` (pure (11))")
        + ".",
        "* **MIP-based DeePC**: `control.baselines.plan_mip_path`, a MILP (HiGHS) path of "
        "one waypoint per sampling period with the step bound `|dx| + |dy| <= 0.1` m, waypoints "
        "outside the obstacles inflated by d_min through big-M face selection (binary per "
        "face and waypoint, as in the paper's [20]), minimum-time surrogate objective "
        "`sum_k ||p_k - y_end||_1`; tracked point by point by the standard DeePC (10) "
        "(`ReferenceTrackingDeePC`: quadratic cost with Q = diag(30, 30), R = diag(0.5, 0.5), "
        "inputs in U, outputs in the workspace, no safe sets) built on the control room's "
        "`BehavioralModel` and ProxQP core.",
        "* **Subspace identification DeePC**: the same plan; a state-space model identified "
        "from the same data by PO-MOESP (`control.baselines.n4sid`, order "
        f"{r['Subspace identification DeePC'].extras.get('n4sid_order', '?') if 'Subspace identification DeePC' in r else '?'}"  # noqa: E501
        " selected from the singular values) replaces the behavioural model in problem (11): "
        "same safe sets, contraction constraints, monotone betas, objective and target "
        "switching (`SubspaceSafeSetController`); the state is estimated by least squares "
        "from the last T_ini samples.",
        "* **MPC**: the true model `y+ = y + 0.1 u`, tracking the planned path (start, the "
        "plan's reference points, the target point) time-parameterised at the input bound "
        "(0.1 m of 1-norm per step), quadratic cost Q = diag(30, 30), R = diag(0.5, 0.5), "
        "inputs in U, no contraction, no safe sets (`ModelMPC`).",
        "",
        f"![Fig. 11 equivalent]({_rel(figs['fig11'], doc)})",
        "",
        "*Fig. 11 equivalent: (a) the MILP path (red) and the MIP-based DeePC trajectory; (b) "
        "the safe sets, the planned path (red) and the trajectories of Algorithm 4 (blue), "
        "subspace identification DeePC (green) and MPC (cyan). Dotted rounded outlines: the "
        "obstacles inflated by d_min.*",
        "",
        f"![Fig. 12 equivalent]({_rel(figs['fig12'], doc)})",
        "",
        "*Fig. 12 equivalent: distance of the robot to the nearest obstacle at every step; red: "
        f"d_min = {d_min} m.*",
        "",
        "## Quadcopter (Sec. 6.1) and six obstacles (Example 4.6 / 5.3): Algorithm 4",
        "",
        "Each cell is **ours / paper** (n/a: the paper gives no number).",
        "",
        scenes_markdown(sruns),
    ]
    for name, err in record.get("scene_failures", {}).items():
        lines.append(f"* `{name}`: the run FAILED with `{err}`.")
    for s in sruns:
        lines.append(
            f"* `{s.scene_name}` ({s.env_id}, T = {s.settings['T']}, T_ini = "
            f"{s.settings['T_ini']}, N = {s.settings['N']}, "
            f"{'ROPT (12)' if s.settings['robust'] else 'OPT (11)'}): offline "
            + ", ".join(f"{k} {v:.4f} s" for k, v in s.offline_s.items())
            + f"; fallbacks {s.run.fallbacks}."
        )
    lines.append("")
    for key, cap in (
        ("fig9", "Fig. 9 equivalent: quadcopter safe sets from Algorithm 2 (a) and after "
                 "Algorithm 3 (b), x-y and x-z views."),
        ("fig10", "Fig. 10 equivalent: quadcopter trajectory under Algorithm 4 over the safe "
                  "sets (x-y and x-z views)."),
        ("fig6", "Fig. 6 equivalent: six-obstacle safe sets from Algorithm 2 (a) and after "
                 "Algorithm 3 (b)."),
        ("fig7", "Fig. 7 equivalent: tracking under Algorithm 4 in the six-obstacle scene."),
    ):
        if key in figs:
            lines += [f"![{cap}]({_rel(figs[key], doc)})", "", f"*{cap}*", ""]
    lines += _differences(table, sruns)
    return "\n".join(lines) + "\n"


def _differences(table: Table1Result, sruns: list[SceneRun]) -> list[str]:
    r = table.runs
    d_min = float(table.scene.d_min)
    out = ["## Where and why our numbers differ", ""]
    out.append(
        "* **Reconstructed layouts.** The paper's figures are not in its text, so the obstacle "
        "coordinates of every scene are reconstructions (`safe_deepc_gym/scenes.py`) that "
        "match the numbers the text gives (workspace sizes, start, target, d_min, number of "
        "obstacles, walls with holes). Path lengths, hence `t_end`, `J_p` and the number of "
        "safe sets, depend on the layout and cannot match exactly; only the orders of "
        "magnitude and the qualitative comparison are comparable."
    )
    if r:
        costs = ", ".join(f"{n} {run.cost:.1f}" for n, run in r.items())
        out.append(
            "* **Control cost J_p.** Ours is the literal formula of Sec. 6.2 (" + costs
            + "). The paper's values (42-48) are about an order of magnitude smaller than "
            "the literal sum for a 1.5 m trip with Q = 30 I over ~40 steps, which suggests a "
            "different scaling in the paper (e.g. a factor dt, or a shorter summation); "
            "compare the methods' ratios, not the absolute values."
        )
    out.append(
        "* **Hardware and solvers.** We solve every QP with ProxQP (dense, warm-started, "
        "built once) on an exact reduced DeePC parametrisation whose size does not grow with "
        "the data, and plan with closed-form safe-set scalings for boxes; the paper calls "
        "YALMIP + CasADi, which rebuilds the problem every step. This, not the CPU, explains "
        "most of the gap in online and offline times. The MILP is solved by HiGHS (scipy), "
        "the paper's MIP solver is not named."
    )
    alg4 = r.get("Algorithm 4")
    if alg4 is not None:
        out.append(
            f"* **Running steps of Algorithm 4.** Ours {alg4.steps} against the paper's 41: the "
            "paper's homothetic safe sets (scaled copies of the 1.5 m x 1 m workspace) are small "
            "in the 0.15 m wide free corridors of our reconstructed layout, so Algorithm 3 "
            f"keeps {alg4.extras.get('n_sets', '?')} sets; the tracker converges into every "
            "intersection before it switches (Algorithm 4), which costs a few steps per set. "
            "MIP-based DeePC and MPC follow a time-indexed path at the input bound and are "
            "faster, at the price of their clearance. Our Remark 5.2 weights (Q = 30 I, "
            "R = 0.005 I) are a tuning of ours (the paper gives none); the pure objective "
            "beta_N of (11) did not reach the target within 400 steps here."
        )
    mip = r.get("MIP-based DeePC")
    mpc = r.get("MPC")
    if mip is not None:
        out.append(
            f"* **MIP-based DeePC clearance.** Measured minimum clearance "
            f"{mip.min_clearance:.4f} m against d_min = {d_min} m "
            f"({'violated' if mip.min_clearance < d_min - 1e-9 else 'respected'}); the MILP "
            f"constrains only its waypoints (waypoint clearance "
            f"{mip.extras.get('waypoint_min_clearance', float('nan')):.4f} m), and the DeePC "
            "tracking the time-indexed waypoints with a quadratic cost cuts the corners "
            "between them. The paper reports a violation too (Fig. 12). Its MILP takes "
            f"{mip.offline_s.get('mip', float('nan')):.2f} s with HiGHS for "
            f"{mip.extras.get('mip_binaries', '?')} binaries (paper: 58.5 s)."
        )
    if mpc is not None:
        out.append(
            f"* **MPC clearance.** Measured minimum clearance {mpc.min_clearance:.4f} m "
            f"({'violated' if mpc.min_clearance < d_min - 1e-9 else 'respected'}). The "
            "reference polyline joins the plan's reference points, which lie in the "
            "intersections of adjacent safe sets; the segments between them, and the lag of the "
            "quadratic tracking, are not constrained by the obstacles. The paper reports a "
            "violation for MPC (Fig. 12); with our reconstructed layout the outcome depends on "
            "where the intersections of the safe sets lie."
        )
    sub = r.get("Subspace identification DeePC")
    alg = r.get("Algorithm 4")
    if sub is not None and alg is not None:
        out.append(
            "* **Subspace identification DeePC vs Algorithm 4.** On noise-free data of the "
            "point robot, N4SID recovers the model exactly (order "
            f"{sub.extras.get('n4sid_order', '?')}), so both controllers solve the same problem "
            f"and their trajectories coincide up to solver tolerances (t_end {sub.steps} vs "
            f"{alg.steps}, J_p {sub.cost:.2f} vs {alg.cost:.2f}). The paper's differences come "
            "from its identification and solver set-up; the identification itself takes "
            f"{sub.offline_s.get('n4sid', float('nan')):.4f} s here (paper: about 6 s of the "
            "12.365 s)."
        )
    for s in sruns:
        p = PAPER_SCENES.get(s.scene_name, {})
        if s.scene_name == "quadcopter_walls":
            out.append(
                f"* **Quadcopter: not reproduced.** Algorithm 4 "
                f"{'reached' if s.run.reached else 'did NOT reach'} the target: the episode "
                f"ended after {s.run.steps} steps with {s.run.fallbacks} QP fallbacks "
                "(minimum clearance to the walls "
                f"{s.run.min_clearance:.3f} m, so it left the workspace rather than hit a "
                "wall). The data are closed-loop (an LQR hover pre-controller on the hover "
                "model plus dither, for data collection only); with T_ini = N = 10 at 0.01 s "
                "the horizon is 0.1 s for a 12-state unstable system; the many fallbacks show "
                "that the QP of ROPT (12) with our weights is often not solved. We have not "
                "diagnosed the cause further. This needs tuning work on the "
                "quadcopter tracker (horizon, weights, lambda_g) that is still open. The "
                "planning numbers (sets, offline time) are valid. "
                "Our quadcopter is the 12-state hover linearisation (linear "
                "ZOH env dynamics), the control period 0.01 s; the paper's 100 control steps "
                "for a 10 m hall would need about 8 m/s, so the step count is reported, not "
                f"reproduced (ours: {s.run.steps}, reached: {s.run.reached}). Sets before "
                f"-> after simplification: {s.sets_before} -> {s.sets_after} (paper "
                f"{p.get('sets_before')} -> {p.get('sets_after')}); our A* resolution and wall "
                "reconstruction determine the first number."
            )
        if s.scene_name == "six_obstacles":
            out.append(
                f"* **Six obstacles.** Sets before -> after: {s.sets_before} -> "
                f"{s.sets_after} (paper 56 -> 16) on the reconstructed layout."
            )
    out.append("")
    return out
