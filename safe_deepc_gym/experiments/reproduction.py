"""Reproduction of the paper's numerical results (Sec. 6.1, 6.2, Table 1, Figs. 6-7 and 9-12).

:func:`run_table1`
    The Sec. 6.2 comparison on ``two_obstacles`` with the point robot
    (``SafeDeePC-Workspace2D-v0``, noise-free): Algorithm 4 (:class:`DeePCTracker`), MIP-based
    DeePC, subspace-identification DeePC and model-based MPC; offline / online time, running steps
    ``t_end``, time per step, control cost ``J_p`` and minimum clearance of every method. Table 1
    uses the paper's homothetic safe sets.
:func:`~safe_deepc_gym.experiments.repro_scenes.run_scene_alg4`
    Algorithm 4 on ``quadcopter_walls`` (Sec. 6.1) or ``six_obstacles`` (Example 4.6 / 5.3)
    through the demo's pipeline (``experiments.demo``), with the paper's homothetic set counts
    alongside.
:func:`reproduce_all`
    Runs everything, writes the PNGs into ``docs/figures/repro_*`` and the markdown
    ``docs/reproduction.md`` (one command regenerates every table and figure).

Measurements
------------
* *offline time*: computation before the first control step -- the planner (Algorithms 1-3, or
  the MILP), the N4SID identification, and building the controller (Hankel SVD / condensing /
  QP set-up). Collecting the data is an experiment on the robot, not computation; its wall time
  is reported separately and not counted.
* *online time* (Table 1): the summed wall-clock time of the controller calls (measurement in,
  input out: switching logic, QP update and solve, fallback checks), not only the solver's time.
* ``t_end``: the first step at which the output is in the target set.
* ``J_p = sum_{t=1}^{t_end} ||y_t - y_end||_Q^2 + ||u_{t-1}||_R^2`` with ``Q = diag(30, 30)``,
  ``R = diag(0.5, 0.5)`` and ``y_end`` the target point (1.4, 0.8); ``u_{t-1}`` is the input that
  produced ``y_t`` (the literal formula of Sec. 6.2). ``dt * J_p`` is reported beside it as our
  reading of the paper's scaling (see :func:`jp_lower_bound`).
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
from ..envs import unwrap_safe_env
from ..planning import SetShape, plan_safe_sets
from .demo import DEMO_SETTINGS, limit_blas_threads
from .repro_plot import draw_scene, mpl, proj
from .repro_scenes import (
    PAPER_SCENES,
    SceneRun,
    plot_sets_before_after,
    plot_tracking,
    run_scene_alg4,
    scenes_markdown,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "PAPER_SCENES",
    "PAPER_TABLE1",
    "TABLE1_WEIGHTS",
    "MethodRun",
    "SceneRun",
    "Table1Result",
    "jp_lower_bound",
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
#: Remark 5.2 weights ``(q, r)`` (``Q = q I``, ``R = r I``) of Algorithm 4 and of the subspace
#: baseline in Table 1: the paper's ``Q`` of ``J_p`` on the tracking error and no input penalty
#: (the inputs are limited by ``U`` alone). The demo's Workspace2D weights ``(30, 0.5)`` (the
#: paper's ``J_p`` weights) are run beside them (``reproduce_all``), see docs/reproduction.md.
TABLE1_WEIGHTS: tuple[float, float] = (30.0, 0.0)
#: The point robot; its DEMO_SETTINGS tracker options (solver, ...) are used with Q, R overridden.
WS2D = "SafeDeePC-Workspace2D-v0"
Q_COST = np.diag([30.0, 30.0])
R_COST = np.diag([0.5, 0.5])
METHODS = tuple(PAPER_TABLE1)
#: How the documents name the tracker's ``solver`` options: ``(name, what it is)``.
SOLVER_NAMES: dict[str, tuple[str, str]] = {
    "daqp": ("DAQP", "a dual active-set solver in C, persistent model, KKT-checked, ProxQP "
                     "fallback"),
    "active_set": ("our numpy Goldfarb-Idnani solver", "dual active set, KKT-checked, ProxQP "
                                                       "fallback"),
    "proxsuite": ("ProxQP", "dense backend, persistent, warm-started"),
}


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
        Algorithm 4's other tracker options are the demo's (``DEMO_SETTINGS[WS2D]["tracker"]``).
    mip_options : dict, optional
        Passed to :func:`~safe_deepc_gym.control.baselines.plan_mip_path`.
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
    runs: dict[str, MethodRun] = {}

    def finish(name: str, offline: dict[str, float], res: tuple, fallbacks: int,
               path: FloatArray | None, **extras: Any) -> None:
        ys, us, cl, ts, reached = res
        runs[name] = MethodRun(
            name=name, offline_s=offline, online_s=float(ts.sum()), steps=len(us),
            reached=reached, cost=_cost(ys, us, y_end), clearance=cl, outputs=ys, inputs=us,
            step_times=ts, fallbacks=fallbacks, planned_path=path, extras=extras, dt=dt,
        )

    # --- Algorithm 4 -------------------------------------------------------------------
    if "Algorithm 4" in methods:
        tkw = {k: v for k, v in DEMO_SETTINGS[WS2D].get("tracker", {}).items()
               if k not in ("Q", "R")}
        t0 = time.perf_counter()
        tracker = DeePCTracker(
            data, plan, T_ini=T_ini, N=N, robust=False, input_set=U, output_indices=oi,
            Q=None if qw is None else qw[0], R=None if qw is None else qw[1], **tkw,
        )
        t_build = time.perf_counter() - t0
        tracker.reset()
        res = _closed_loop(
            env, seed,
            lambda y, info: tracker.predict(None, output=y)[0],
            lambda u, y: tracker.observe(u, y), max_steps, oi,
        )
        st = tracker.stats
        active = np.array([d.active_set for d in tracker.diagnostics], dtype=int)
        adv = np.diff(active) if active.size > 1 else np.zeros(0, dtype=int)
        refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, scene.dim)
        gaps = np.linalg.norm(np.diff(_plan_path(plan, scene), axis=0), axis=1)
        finish("Algorithm 4", {"planning": t_plan, "deepc_build": t_build}, res,
               int(st.get("fallback_shifted", 0) + st.get("fallback_stop", 0)),
               _plan_path(plan, scene), n_sets=len(plan.sets),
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
                "alg4_weights": alg4_weights, "n_data_experiments": data.n_experiments,
                "set_shape": set_shape, "n_sets": len(plan.sets),
                "n_sets_before": int(plan.n_sets_before_simplification),
                "alg4_tracker_options": {k: v for k, v in
                                         DEMO_SETTINGS[WS2D].get("tracker", {}).items()
                                         if k not in ("Q", "R")},
                "jp_lower_bound": jp_lower_bound(scene.start, y_end)}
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
    row("Control cost J_p (literal formula)", lambda r: _fmt(r.cost, 2),
        lambda m: _fmt(PAPER_TABLE1[m][4], 2))
    row("Control cost dt * J_p (our reading of the paper's scaling)",
        lambda r: _fmt(r.cost_dt, 2), lambda m: _fmt(PAPER_TABLE1[m][4], 2))
    d = float(result.scene.d_min)
    row(f"Minimum clearance (m), d_min = {d}",
        lambda r: _fmt(r.min_clearance, 4) + (" ✓" if r.min_clearance >= d - 1e-9 else " ✗"),
        lambda m: PAPER_CLEARANCE[m])
    return "\n".join([head, sep, *rows]) + "\n"


# ------------------------------------------------------------------------------ figures
def plot_fig11(result: Table1Result, path: Path) -> Path:
    """Fig. 11: (a) MIP path and MIP-DeePC; (b) Algorithm 4, subspace DeePC and MPC."""
    from matplotlib.patches import Polygon

    plt = mpl()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4))
    sc = result.scene
    colors = {"Algorithm 4": "tab:blue", "Subspace identification DeePC": "tab:green",
              "MPC": "c", "MIP-based DeePC": "k"}
    ax = axs[0]
    draw_scene(ax, sc)
    if "MIP-based DeePC" in result.runs:
        r = result.runs["MIP-based DeePC"]
        ax.plot(result.mip_path[:, 0], result.mip_path[:, 1], "r:.", ms=4, lw=1.2,
                label="MIP path (offline)")
        ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color="k", ms=3, lw=1,
                label="MIP-based DeePC")
    ax.set_title("(a) MIP-based DeePC")
    ax.legend(loc="lower right", fontsize=7)
    ax = axs[1]
    draw_scene(ax, sc)
    for k, s in enumerate(list(result.plan.sets)[:-1]):
        ax.add_patch(Polygon(proj(s, (0, 1)), closed=True, fill=False, ec="tab:blue",
                             lw=0.6, alpha=0.5, label="safe sets" if k == 0 else None))
    pp = _plan_path(result.plan, sc)
    ax.plot(pp[:, 0], pp[:, 1], "r:*", ms=6, lw=1.2, label="planned path (references)")
    for m in ("Algorithm 4", "Subspace identification DeePC", "MPC"):
        if m in result.runs:
            r = result.runs[m]
            thick = m == "Algorithm 4"  # drawn wide underneath: the subspace run may coincide
            ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color=colors[m],
                    ms=7 if thick else 3, lw=4 if thick else 1, alpha=0.45 if thick else 1.0,
                    label=m + (" (wide line)" if thick else ""))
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
    plt = mpl()
    fig, ax = plt.subplots(figsize=(8, 4))
    styles = {"MIP-based DeePC": "k", "Algorithm 4": "tab:blue",
              "Subspace identification DeePC": "tab:green", "MPC": "c"}
    for m in METHODS:
        if m in result.runs:
            r = result.runs[m]
            thick = m == "Algorithm 4"  # drawn wide underneath: the subspace run may coincide
            ax.plot(np.arange(r.clearance.size), r.clearance, ":.", color=styles[m],
                    ms=8 if thick else 4, lw=4 if thick else 1.5, alpha=0.45 if thick else 1.0,
                    label=f"{m} (min {r.min_clearance:.3f} m)" + (", wide" if thick else ""))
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


# ------------------------------------------------------------------------------ the doc
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    from importlib.metadata import PackageNotFoundError, version

    for mod in ("numpy", "scipy", "proxsuite", "daqp", "highspy", "gymnasium", "matplotlib"):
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
    limit_blas_threads(1)
    t_start = time.perf_counter()
    table = run_table1(seed=seed)
    variants = table1_variants(seed=seed)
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
        "table1_variants": variants,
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


def _rel(p: Path, doc: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(doc.resolve().parent))
    except ValueError:
        return str(p)


def _document(table: Table1Result, sruns: list[SceneRun], figs: dict[str, Path],
              record: dict[str, Any], doc: Path, command: str) -> str:
    r = table.runs
    st = table.settings
    d_min = float(table.scene.d_min)
    m = record["machine"]
    w = st["alg4_weights"]
    lines = [
        "# Reproduction of the paper's numerical results",
        "",
        "<!-- generated by safe_deepc_gym.experiments.reproduction.reproduce_all; do not edit "
        "by hand: rerun the command below -->",
        "",
        "Every table and figure on this page is produced by one command, run from the "
        f"repository root (it took {record['wall_time_s']:.0f} s here):",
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
        "vary from run to run (and with the load of the machine).",
        "",
        f"Machine: {m['cpu']}; Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']} "
        f"(HiGHS), highspy {m['highspy']}, proxsuite {m['proxsuite']}, daqp "
        f"{m.get('daqp', '?')}; BLAS limited to one "
        "thread. The paper used YALMIP with CasADi 3.6.2 on an Intel i7-10700KF (3.8 GHz).",
        "",
        "## Table 1: comparison on the two-obstacle scene (Sec. 6.2)",
        "",
        "Each cell is **ours / paper**. Point robot `SafeDeePC-Workspace2D-v0` with "
        "`scene=\"two_obstacles\"` (start (0.05, 0.15), target point (1.4, 0.8), "
        f"d_min = {d_min} m, y+ = y + 0.1 u, |u_x| + |u_y| <= 1), noise-free; one data set of "
        f"T = {st['T']} samples (uniform inputs in U) shared by all data-driven methods; "
        f"T_ini = {st['T_ini']}, N = {st['N']} for every predictive controller. Set shape: the "
        f"paper's **homothetic** sets ({st['n_sets_before']} -> {st['n_sets']} sets by "
        "Algorithms 2 -> 3, target included).",
        "",
        table1_markdown(table),
        "The `dt * J_p` row is ours multiplied by dt = 0.1 s, beside the paper's J_p: it is "
        "our reading of the paper's normalisation (argument below), not the paper's formula "
        "as printed.",
        "",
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
    variants = record.get("table1_variants", [])
    if variants:
        lines += [
            "### Algorithm 4 with other settings (measured, not in Table 1)",
            "",
            "| Settings | Method | Sets | t_end | J_p | dt * J_p | Online time per step (s) | "
            "Min clearance (m) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for v in variants:
            lines.append(
                f"| {v['label']} | {v['method']} | {v['n_sets']} | {v['t_end']}"
                f"{'' if v['reached'] else ' (not reached)'} | {v['J_p']:.2f} | "
                f"{v['dt_J_p']:.2f} | {v['online_per_step_s']:.5f} | "
                f"{v['min_clearance_m']:.4f} |"
            )
        lines.append("")
    sub = r.get("Subspace identification DeePC")
    tr_opts = ", ".join(f"{k}={v!r}" for k, v in st.get("alg4_tracker_options", {}).items())
    lines += [
        "### Methods as implemented",
        "",
        "* **Algorithm 4**: `plan_safe_sets` (Algorithms 1-3, homothetic sets) and "
        "`safe_deepc_gym.control.DeePCTracker` (OPT (11), switching of Algorithm 4) with the "
        "demo's Workspace2D tracker options (" + (tr_opts or "none") + ") and the Remark 5.2 "
        "objective "
        + ("`beta_N + sum ||y - y_r||_Q^2 + ||u||_R^2`, Q = "
           f"{w[0]:g} I, R = {w[1]:g} I" if w is not None else "`beta_N` (pure (11))")
        + " (the same weights for the subspace baseline; choice explained below).",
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
        f"{sub.extras.get('n4sid_order', '?') if sub is not None else '?'}"
        " selected from the singular values) replaces the behavioural model in problem (11): "
        "same safe sets, contraction constraints, monotone betas, objective and target "
        "switching (`SubspaceSafeSetController`, ProxQP); the state is estimated by least "
        "squares from the last T_ini samples.",
        "* **MPC**: the true model `y+ = y + 0.1 u`, tracking the planned path (start, the "
        "plan's reference points, the target point) time-parameterised at the input bound "
        "(0.1 m of 1-norm per step), quadratic cost Q = diag(30, 30), R = diag(0.5, 0.5), "
        "inputs in U, no contraction, no safe sets (`ModelMPC`).",
        "",
        f"![Fig. 11 equivalent]({_rel(figs['fig11'], doc)})",
        "",
        "*Fig. 11 equivalent: (a) the MILP path (red) and the MIP-based DeePC trajectory; (b) "
        "the homothetic safe sets, the planned path (red) and the trajectories of Algorithm 4 "
        "(blue, wide), subspace identification DeePC (green; it coincides with Algorithm 4 on "
        "these noise-free data) and MPC (cyan). Dotted rounded outlines: the obstacles "
        "inflated by d_min.*",
        "",
        f"![Fig. 12 equivalent]({_rel(figs['fig12'], doc)})",
        "",
        "*Fig. 12 equivalent: distance of the robot to the nearest obstacle at every step "
        "(black: MIP-based DeePC, blue wide: Algorithm 4, green: subspace identification DeePC, "
        f"cyan: MPC); red: d_min = {d_min} m.*",
        "",
        "## Quadcopter (Sec. 6.1) and six obstacles (Example 4.6 / 5.3): Algorithm 4",
        "",
        "The tracked runs are the demo's pipeline (`safe_deepc_gym.experiments.demo.run_demo` "
        "with `DEMO_SETTINGS`, the same as `safe-deepc demo --env ...`): data collection, set "
        "shape, horizons and tracker options are imported, not copied. Each cell is **ours / "
        "paper** (n/a: the paper gives no number). The paper's set counts are for its "
        "**homothetic** sets; ours for that shape are in the third column, computed on the same "
        "scene with the same planner. The column *Tracked sets* is the plan the run follows "
        "(its shape in the second column). Counts include the target set. Offline time = "
        "planning of the tracked sets + building the tracker (data collection not counted); "
        "online time = the tracker's QP update + solve per step (`StepDiagnostics`).",
        "",
        scenes_markdown(sruns),
    ]
    for name, err in record.get("scene_failures", {}).items():
        lines.append(f"* `{name}`: the run FAILED with `{err}`.")
    for s in sruns:
        cfg = s.settings
        h = s.homothety
        lines.append(
            f"* `{s.scene_name}` ({s.env_id}, T = {cfg.get('T')}, T_ini = {cfg.get('T_ini')}, "
            f"N = {cfg.get('N')}, {'ROPT (12)' if cfg.get('robust') else 'OPT (11)'}, tracked "
            f"set shape **{s.set_shape}**"
            + ("" if s.pipeline is None else f", {s.pipeline} (`quad_mode={s.quad_mode!r}`)")
            + f", tracker {cfg.get('tracker')}): offline "
            + ", ".join(f"{k} {v:.4f} s" for k, v in s.offline_s.items())
            + f" (data not counted); QP time per step mean {1e3 * s.per_step:.3f} ms, median "
            f"{1e3 * float(np.median(s.qp_s)):.3f} ms, p95 "
            f"{1e3 * float(np.percentile(s.qp_s, 95)):.3f} ms, max "
            f"{1e3 * float(np.max(s.qp_s)):.3f} ms; whole closed loop (controller, "
            "switching, env simulation, plan verification) "
            f"{1e3 * s.loop_per_step:.3f} ms per step (upper bound); fallbacks {s.fallbacks}"
            + ("" if h is None or h.plan is s.plan else
               f"; homothetic plan {h.sets_before} -> {h.sets_after} sets in "
               f"{h.planning_s:.3f} s")
            + "."
        )
    lines.append("")
    quad = next((q for q in sruns if q.scene_name == "quadcopter_walls"), None)
    for key, cap in (
        ("fig9", "Fig. 9 equivalent: quadcopter safe sets, x-y and x-z views: the paper's "
                 "homothetic sets from Algorithm 2 (a) and after Algorithm 3 (b), and the box "
                 "sets the tracked run follows (c)."),
        ("fig10", "Fig. 10 equivalent: quadcopter trajectory under Algorithm 4 (green"
                  + ("" if quad is None or quad.pipeline is None else f"; {quad.pipeline}")
                  + f") over the {'box' if quad is None else quad.set_shape} safe sets, x-y "
                  "and x-z views (walls translucent), and a y-z section at each wall: grey = "
                  "the wall's blocks, white = the hole, black = the trajectory inside the "
                  "wall's x-range."),
        ("fig6", "Fig. 6 equivalent: six-obstacle homothetic safe sets from Algorithm 2 (a) and "
                 "after Algorithm 3 (b)."),
        ("fig7", "Fig. 7 equivalent: tracking under Algorithm 4 in the six-obstacle scene "
                 "(homothetic sets)."),
    ):
        if key in figs:
            lines += [f"![{cap}]({_rel(figs[key], doc)})", "", f"*{cap}*", ""]
    lines += _differences(table, sruns, record)
    return "\n".join(lines) + "\n"


def _num(v: Any) -> str:
    """A scalar weight as ``%g`` (anything else as given)."""
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def _damping_text(q_other: Any) -> str:
    """``Q_other`` of the quadcopter as words: velocity / attitude / rate weights."""
    q = np.asarray(q_other, dtype=np.float64).ravel() if q_other is not None else np.zeros(0)
    if q.size == 9 and all(np.all(q[k:k + 3] == q[k]) for k in (0, 3, 6)):
        return (f"velocities ({q[0]:g}), attitudes ({q[3]:g}) and rates ({q[6]:g}) towards "
                "the equilibrium 0")
    return f"the non-position outputs ({q_other})"


def _quadcopter_difference(s: SceneRun, p: dict[str, Any]) -> str:
    """The "Quadcopter." item of the differences: the run's pipeline and what it flew."""
    ex = s.extras
    h = s.homothety
    cfg = s.settings
    tr = cfg.get("tracker", {}) if isinstance(cfg.get("tracker"), dict) else {}
    head = (
        f"* **Quadcopter ({s.pipeline}, `quad_mode={s.quad_mode!r}`).** Algorithm 4 "
        f"{'reached' if s.reached else 'did NOT reach'} the target in {s.steps} control steps "
        f"(paper: {p.get('steps')}), minimum clearance {s.min_clearance:.3f} m >= d_min = "
        f"{s.d_min} m, {s.fallbacks} QP fallbacks. "
    )
    lo, hi = ex.get("U_thrust_lo_n", float("nan")), ex.get("U_thrust_hi_n", float("nan"))
    tmin, tmax = ex.get("thrust_min_n", float("nan")), ex.get("thrust_max_n", float("nan"))
    flown = (
        f"rotor thrusts in [{tmin:.3f}, {tmax:.3f}] N ({100 * (tmax - tmin) / (hi - lo):.0f} % "
        f"of the range of U = [{lo:g}, {hi:g}]^4 N; all in U: {ex.get('thrusts_in_U')}), "
        f"speed |v| (Euclidean) at most {ex.get('max_speed_m_s', float('nan')):.2f} m/s (mean "
        f"{ex.get('mean_speed_m_s', float('nan')):.2f} m/s), |attitude| <= "
        f"{ex.get('max_abs_attitude_rad', float('nan')):.3f} rad"
    )
    predictor = str(tr.get("predictor", "deepc")).replace("_", "-")
    steps_paper = float(p.get("steps") or 100)
    paper_v = ex.get("paper_steps_speed_m_s", float("nan"))
    mean_vx = ex.get("mean_x_speed_m_s", float("nan"))
    if s.quad_mode == "thrust":
        hover = ex.get("hover_thrust_n", float("nan"))
        dither = float(cfg.get("dither", 1.0))
        body = (
            "The demo's pipeline is the paper's Sec. 6.1 setting: DeePC's inputs are the four "
            f"rotor thrusts, the env's own input set U = [{lo:g}, {hi:g}]^4 N, its output the "
            f"full measured 12-state; OPT (11) with T_ini = {cfg.get('T_ini')}, N = "
            f"{cfg.get('N')}. **Data:** T = {cfg.get('T')} samples collected around hover "
            "(the paper samples the inputs uniformly from U; open loop, uniform thrusts make "
            "the drone leave the workspace within about 60 steps, docs/online.md): the thrusts "
            "of a model-free position hold (`demo.quad_hold_position`: a proportional pull "
            f"back to the start, gain {cfg.get('hold_gain', 1.0):g} s^-1, flown by the PD gains "
            "of `QuadVelocityLoop`, which use only mass, arm and inertia) plus the uniform "
            f"excitation as dither {dither:g} (hover +- {dither * (hi - lo) / 2:.3f} N); the "
            "hold serves the data collection only, DeePC never sees it. **Tracker:** Remark "
            f"5.2's terms Q = {_num(tr.get('Q'))} I on the position and R = "
            f"{_num(tr.get('R'))} I on "
            f"u - u_hover (u_ref = the hover thrust m g / 4 = {hover:.4f} N, also the "
            "fallback input), `Q_other` damping of the "
            + _damping_text(tr.get("Q_other"))
            + f", a {tr.get('lookahead')} m `lookahead` of the Q term, "
            f"{predictor} predictor, solver `{tr.get('solver')}`, {s.set_shape} safe sets. "
            "**Flown:** " + flown + ". "
            f"**Control steps:** the target is {ex.get('x_distance_m', '?')} m further along "
            "x. In this mode nothing bounds the speed but U and the sets: the weights set a "
            "near-constant cruise (the lookahead makes the pull of the Q term the same at "
            "every distance; the damping keeps the flight moderate, less of it crashes, "
            "docs/online.md), "
            f"mean x-speed {mean_vx} m/s, peak x-speed {ex.get('max_x_speed_m_s', '?')} m/s, "
            f"hence {s.steps} steps of 0.01 s. The paper's {steps_paper:.0f} steps would need "
            f"a mean x-speed of {paper_v} m/s ({paper_v / mean_vx:.0f}x ours, "
            f"{paper_v / ex.get('max_speed_m_s', float('nan')):.0f}x our peak speed) through "
            "0.8 m holes in a 10 m hall (ERRATA, Sec. 6.1). "
        )
    else:
        body = (
            "The demo's velocity-mode pipeline (`QUAD_VELOCITY_SETTINGS`): the drone is flown "
            "through a model-free PD velocity/attitude loop (`QuadVelocityLoop`, the \"controlled "
            "quadcopter\" reading of Sec. 6.1), DeePC commands velocities in a box of "
            f"+-{ex.get('velocity_command_bound_m_s', '?')} m/s, data of T = {cfg.get('T')} "
            f"samples through the loop, {predictor} predictor, solver `{tr.get('solver')}`, "
            f"{s.set_shape} safe sets. **Flown:** "
            + flown + ". **Control steps:** the target is "
            f"{ex.get('x_distance_m', '?')} m further along x, so at the velocity bound at "
            f"least {ex.get('min_steps_at_bound', '?')} steps of 0.01 s are needed (mean "
            f"x-speed flown {mean_vx} m/s); the paper's {steps_paper:.0f} steps would mean at "
            f"least {paper_v} m/s in a 10 m hall with 0.8 m holes (ERRATA, Sec. 6.1). "
        )
    tail = (
        "We report the paper's count, we do not reproduce it; the per-step time is comparable, "
        f"the total online time is not (ours covers {s.steps / steps_paper:.0f}x more steps). "
        "**Sets:** the paper's 77 -> 25 are homothetic sets; ours for that shape are "
        f"{h.sets_before if h else '?'} -> {h.sets_after if h else '?'} (the A* resolution and "
        "the reconstructed walls set the first number; Algorithm 3 keeps "
        + (f"{h.sets_after / h.sets_before:.2f}" if h else "?")
        + " of them against the paper's 25/77 = 0.32). The tracked run follows the "
        f"{s.set_shape} plan ({s.sets_before} -> {s.sets_after}), which the demo uses because "
        "the homothetic copies of the 10 x 3 x 3 m hall that fit through the wall holes are "
        "tiny and slow to traverse (docs/online.md, *Set shapes*). "
        f"**Offline time** {s.offline_total:.3f} s against 34.445 s (planning "
        f"{s.offline_s.get('plan', float('nan')):.3f} s, tracker build "
        f"{s.offline_s.get('deepc_build', float('nan')):.3f} s; a first call in a fresh "
        "process adds one-off import/initialisation time to the build)."
    )
    return head + body + tail


def _differences(table: Table1Result, sruns: list[SceneRun], record: dict[str, Any]) -> list[str]:
    r = table.runs
    st = table.settings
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
    lb = float(st.get("jp_lower_bound", float("nan")))
    d0 = float(np.linalg.norm(np.asarray(table.scene.target.center)
                              - np.asarray(table.scene.start)))
    mean_s = [run.cost / max(run.steps, 1) for run in r.values()] or [float("nan")]
    if r:
        costs = ", ".join(f"{n} {run.cost:.1f} (dt * J_p {run.cost_dt:.1f})"
                          for n, run in r.items())
        out.append(
            "* **Control cost J_p.** Ours is the literal formula of Sec. 6.2: " + costs
            + ". The paper's values (42.56-48.29) cannot be that formula in these units: the "
            "robot moves at most 0.1 m per step (|u_x| + |u_y| <= 1, dt = 0.1 s), so already "
            "the first summand is at least 30 (1.498 - 0.1)^2 = 58.6, and every admissible "
            "trajectory from (0.05, 0.15) to (1.4, 0.8), obstacles or not, has J_p >= "
            f"{lb:.1f} (`jp_lower_bound`: the straight line at the speed limit). The most "
            "plausible normalisation is a factor dt (J_p as the Riemann sum of the integral "
            f"cost): the bound becomes {0.1 * lb:.1f}, the paper's values lie above it, and they "
            "grow with the paper's step counts (39, 41, 42, 44 steps), as ours do. Other "
            "readings do not fit: summing from t = 0 or t = 1 changes J_p by one term "
            f"(<= 30 d_0^2 = {30 * d0 ** 2:.1f}); y_end is given in the text; the mean per "
            f"step (ours {min(mean_s):.1f}-{max(mean_s):.1f}) is about 30 d_0^2 / 3 = "
            f"{10 * d0 ** 2:.1f} for any trajectory approaching at a constant speed, half the "
            "paper's values. Our `dt * J_p` row is therefore the one to compare with the "
            "paper's numbers: ours / paper = "
            + ", ".join(f"{n} {run.cost_dt / PAPER_TABLE1[n][4]:.2f}" for n, run in r.items()
                        if n in PAPER_TABLE1)
            + "; Algorithm 4 (and the subspace baseline) stay furthest above because our run "
            "takes more steps (next items)."
        )
    solver = str(st.get("alg4_tracker_options", {}).get("solver", "proxsuite"))
    out.append(
        "* **Hardware and solvers.** We solve the QPs of Algorithm 4 with "
        + "{}, the demo's choice ({})".format(
            *SOLVER_NAMES.get(solver, (f"`{solver}`", "tracker option")))
        + " and those of the baselines with ProxQP, built once, on an "
        "exact reduced DeePC parametrisation whose size does not grow with the data, and plan "
        "with closed-form safe-set scalings for boxes; the paper calls YALMIP + CasADi, which "
        "rebuilds the problem every step. This, not the CPU, explains most of the gap in online "
        "and offline times. The MILP is solved by HiGHS (scipy), the paper's MIP solver is not "
        "named."
    )
    alg4 = r.get("Algorithm 4")
    variants = record.get("table1_variants", [])
    vdemo = next((v for v in variants if v["method"] == "Algorithm 4"
                  and v["set_shape"] == "homothety"), None)
    vbox = next((v for v in variants if v["set_shape"] == "box"), None)
    if alg4 is not None:
        w = st["alg4_weights"]
        ex = alg4.extras
        out.append(
            f"* **Running steps of Algorithm 4.** Ours {alg4.steps} against the paper's 41. "
            "Every step of Algorithm 4 heads for the active set's reference point y_i^r (the "
            "objective and the contraction constraints of (11) pull the prediction to it), and "
            f"our chain has {st['n_sets']} homothetic sets (Algorithm 3 from "
            f"{st['n_sets_before']}): the paper's sets are scaled copies of the 1.5 m x 1 m "
            "workspace and are small in the free corridors of our reconstructed layout. Their "
            f"{ex.get('n_references', '?')} reference points are on average "
            f"{ex.get('mean_reference_spacing_m', float('nan')):.3f} m apart along a "
            f"{ex.get('planned_path_length_m', float('nan')):.2f} m path, less than the 0.1 m "
            "one step can cover, so the robot passes about one set per step: measured, the "
            f"active set advanced in {ex.get('steps_with_switch', '?')} of the {alg4.steps} "
            f"steps, by at most {ex.get('max_sets_advanced_per_step', '?')} set(s) at a time. "
            "The step count is set by the chain of sets more than by the controller (box sets "
            "below). MIP-based DeePC and MPC follow a time-indexed path at the input bound and "
            "are faster, at the price of their clearance."
        )
        msg = (
            f"* **Weights of Algorithm 4 and the subspace baseline.** Table 1 uses Q = {w[0]:g} I "
            f"(the paper's Q of J_p) on the tracking error to the reference point and R = "
            f"{w[1]:g} I: the inputs are limited by U alone (the paper gives no tracker weights;"
            " only the ratio Q/R matters here, and t_end stops improving above Q/R ~ 6e4). "
        )
        if vdemo is not None:
            msg += (
                "The demo's Workspace2D weights (Q = 30 I, R = 0.5 I, the J_p weights) take "
                f"{vdemo['t_end']} steps (J_p {vdemo['J_p']:.1f}): the reference point of each "
                "small homothetic set is a few centimetres away, so the tracking term is tiny "
                "against the input term and the robot crawls from set to set. "
            )
        vpure = next((v for v in variants if v["weights"] is None), None)
        if vpure is not None:
            msg += ("The pure objective beta_N of (11) "
                    + (f"reached the target in {vpure['t_end']} steps." if vpure["reached"] else
                       f"did not reach the target within {vpure['t_end']} steps: it stalls "
                       "at ("
                       + ", ".join(f"{x:.2f}" for x in vpure.get("final_position", []))
                       + f"), minimum clearance {vpure['min_clearance_m']:.3f} m. Without the "
                       "Remark 5.2 terms (and with lambda_g = 0 in OPT) the Hessian is singular "
                       "in the input directions, so "
                       "the minimiser is not unique and where the robot stalls depends on the "
                       "QP solver; not diagnosed further."))
        if vbox is not None:
            msg += (
                f" With box safe sets (not the paper's shape) the same weights need "
                f"{vbox['n_sets']} sets and {vbox['t_end']} steps (J_p {vbox['J_p']:.1f}, "
                f"dt * J_p {vbox['dt_J_p']:.1f}, min clearance {vbox['min_clearance_m']:.4f} m)"
                ": the step count is a property of the set chain, not of the controller."
            )
        out.append(msg)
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
            "violation for MPC (Fig. 12)."
        )
    sub = r.get("Subspace identification DeePC")
    if sub is not None and alg4 is not None:
        out.append(
            "* **Subspace identification DeePC vs Algorithm 4.** On noise-free data of the "
            "point robot, N4SID recovers the model exactly (order "
            f"{sub.extras.get('n4sid_order', '?')}), so both controllers solve the same problem "
            f"and their trajectories coincide up to solver tolerances (t_end {sub.steps} vs "
            f"{alg4.steps}, J_p {sub.cost:.2f} vs {alg4.cost:.2f}). The paper's differences come "
            "from its identification and solver set-up; the identification itself takes "
            f"{sub.offline_s.get('n4sid', float('nan')):.4f} s here (paper: about 6 s of the "
            "12.365 s)."
        )
    for s in sruns:
        p = PAPER_SCENES.get(s.scene_name, {})
        if s.scene_name == "quadcopter_walls":
            out.append(_quadcopter_difference(s, p))
        if s.scene_name == "six_obstacles":
            out.append(
                f"* **Six obstacles.** Homothetic sets (the tracked shape, the demo's "
                f"Workspace2D settings): {s.sets_before} -> {s.sets_after} (paper 56 -> 16) on "
                f"the reconstructed layout; reached in {s.steps} steps, minimum clearance "
                f"{s.min_clearance:.4f} m >= d_min = {s.d_min} m."
            )
    out.append("")
    return out
