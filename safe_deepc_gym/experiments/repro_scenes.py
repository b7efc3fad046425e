"""Algorithm 4 on the paper's other scenes: ``quadcopter_walls`` (Sec. 6.1) and ``six_obstacles``.

The tracked runs are *the demo's pipeline*, not a second tuning: :func:`run_scene_alg4` calls
:func:`safe_deepc_gym.experiments.demo.run_demo` with the env's :data:`~.demo.DEMO_SETTINGS`
(data collection, safe-set shape, DeePC horizons and :class:`~safe_deepc_gym.control.DeePCTracker`
options). For the quadcopter the demo's default (``quad_mode="thrust"``, the paper's Sec. 6.1
setting) flies DeePC directly on the four rotor thrusts, the env's own input set
``U = [0, 2.4525]^4`` N, with the full measured 12-state as output: the T = 246 data samples are
collected around hover with the model-free position hold :func:`~.demo.quad_hold_position`
(data collection only), the tracker adds Remark 5.2's terms with the hover thrust as ``u_ref``,
velocity/attitude/rate damping (``Q_other``) and a ``lookahead`` of the position term, and tracks
**box** safe sets. ``quad_mode="velocity"`` (:data:`~.demo.QUAD_VELOCITY_SETTINGS`) runs the
earlier variant, DeePC over the PD velocity loop :class:`~.demo.QuadVelocityLoop`. The paper's
set count (77 -> 25) is about its *homothetic* sets, so the homothetic plan of the same scene is
computed alongside (:func:`homothety_count`) and reported next to the tracked plan.
``six_obstacles`` runs the demo's Workspace2D settings, which track the paper's homothetic sets.

Quadcopter measurements (``SceneRun.extras``)
---------------------------------------------
Both modes: ``quad_mode``, the x-distance from the start to the target centre, the mean x-speed
that distance implies over the run, the peak x-speed, the peak and mean speed ``|v|`` and the
peak ``|attitude|`` of the measured states, the range of the applied rotor thrusts against the
bounds of ``U`` (and whether every thrust is in ``U``), the hover thrust, and
``paper_steps_speed_m_s``, the mean x-speed the paper's 100 steps of 0.01 s would need. Velocity
mode only: the bound of the velocity command and the steps the x-distance needs at that bound
(nothing bounds the speed directly in thrust mode: U, the sets and the weights set it).

Timing
------
``run_demo`` records the tracker's QP time per step (update of the QP data + solve,
``StepDiagnostics.setup_time + solve_time``); that is the *online time per step* reported. The
wall time of the whole closed loop (controller, switching logic, env simulation, bookkeeping,
the plan verification) divided by the steps is reported as an upper bound.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import safe_deepc_gym.envs  # noqa: F401  (registers the environments)

from ..envs import unwrap_safe_env
from ..planning import plan_safe_sets
from . import demo
from .repro_plot import draw_scene, draw_sets, mpl, proj, scene_views

FloatArray = NDArray[np.float64]

__all__ = [
    "PAPER_SCENES",
    "QUAD_MODE_LABELS",
    "SCENE_ENVS",
    "HomothetyCount",
    "SceneRun",
    "homothety_count",
    "plot_sets_before_after",
    "plot_tracking",
    "run_scene_alg4",
    "scenes_markdown",
]

#: Sec. 6.1 / Example 4.6 numbers: sets before -> after Algorithm 3 (homothetic sets), offline s,
#: online s, online s/step, control steps (None: the paper gives no number).
PAPER_SCENES: dict[str, dict[str, float | None]] = {
    "quadcopter_walls": {"sets_before": 77, "sets_after": 25, "offline_s": 34.445,
                         "online_per_step_s": 0.0047, "steps": 100, "online_s": 0.47},
    "six_obstacles": {"sets_before": 56, "sets_after": 16, "offline_s": None,
                      "online_per_step_s": None, "steps": None, "online_s": None},
}
#: The environment of each scene (its DEMO_SETTINGS entry is the pipeline).
SCENE_ENVS: dict[str, str] = {
    "quadcopter_walls": "SafeDeePC-Quadcopter-v0",
    "six_obstacles": "SafeDeePC-Workspace2D-v0",
}
#: How the documents name the demo's quadcopter modes (``run_demo(quad_mode=...)``).
QUAD_MODE_LABELS: dict[str, str] = {
    "thrust": "DeePC on the rotor thrusts",
    "velocity": "PD velocity loop",
}


@dataclass
class HomothetyCount:
    """The paper's homothetic safe sets of a scene: Algorithm 2 count, Algorithm 3 count, time."""

    sets_before: int
    sets_after: int
    planning_s: float
    plan: Any

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {"sets_before": self.sets_before, "sets_after": self.sets_after,
                "planning_s": round(self.planning_s, 5)}


def homothety_count(scene_name: str, *, seed: int = 0) -> HomothetyCount:
    """Plan the paper's homothetic safe sets (Algorithms 1-3) of ``scene_name`` and count them.

    Parameters
    ----------
    scene_name : str
        A named scene (``safe_deepc_gym.scenes.SCENE_NAMES``).
    seed : int
        Planner seed.

    Returns
    -------
    HomothetyCount
        Sets before / after Algorithm 3 (target included, as the paper counts) and the wall time.
    """
    t0 = time.perf_counter()
    plan = plan_safe_sets(scene_name, seed=seed, set_shape="homothety")
    t = time.perf_counter() - t0
    return HomothetyCount(int(plan.n_sets_before_simplification), len(plan.sets), t, plan)


@dataclass
class SceneRun:
    """Algorithm 4 (the demo pipeline) on one of the paper's scenes."""

    scene_name: str
    env_id: str
    set_shape: str
    plan: Any
    sets_before: int
    sets_after: int
    offline_s: dict[str, float]
    reached: bool
    steps: int
    min_clearance: float
    d_min: float
    fallbacks: int
    positions: FloatArray
    clearance: FloatArray
    qp_s: FloatArray
    loop_s: float
    dt: float
    settings: dict[str, Any]
    homothety: HomothetyCount | None = None
    references: FloatArray | None = None
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def quad_mode(self) -> str | None:
        """The demo's quadcopter mode of the run (``"thrust"``, ``"velocity"``; else ``None``)."""
        mode = self.settings.get("quad_mode")
        return None if mode is None else str(mode)

    @property
    def pipeline(self) -> str | None:
        """Label of the quadcopter pipeline (:data:`QUAD_MODE_LABELS`), ``None`` for other envs."""
        mode = self.quad_mode
        return None if mode is None else QUAD_MODE_LABELS.get(mode, mode)

    @property
    def offline_total(self) -> float:
        """Planning + DeePC build (s); data collection is an experiment and not counted."""
        return float(sum(v for k, v in self.offline_s.items() if k != "data"))

    @property
    def online_s(self) -> float:
        """Summed QP time (update + solve) over the run (s)."""
        return float(self.qp_s.sum())

    @property
    def per_step(self) -> float:
        """QP time per step (s)."""
        return self.online_s / max(self.steps, 1)

    @property
    def loop_per_step(self) -> float:
        """Upper bound: closed-loop wall time per step, env simulation included (s)."""
        return self.loop_s / max(self.steps, 1)

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {
            "scene": self.scene_name, "env_id": self.env_id, "set_shape": self.set_shape,
            "sets_before": self.sets_before, "sets_after": self.sets_after,
            "homothety_sets": None if self.homothety is None else self.homothety.summary(),
            "offline_s": round(self.offline_total, 5),
            "offline_breakdown_s": {k: round(v, 5) for k, v in self.offline_s.items()},
            "online_qp_s": round(self.online_s, 5),
            "online_qp_per_step_s": round(self.per_step, 7),
            "online_qp_p95_s": round(float(np.percentile(self.qp_s, 95)), 7),
            "loop_per_step_upper_bound_s": round(self.loop_per_step, 7),
            "steps": self.steps, "reached": self.reached,
            "min_clearance_m": round(self.min_clearance, 5), "d_min_m": self.d_min,
            "fallbacks": self.fallbacks,
            **{k: v for k, v in self.extras.items() if isinstance(v, (int, float, str, bool))},
            "settings": self.settings,
        }


def _jsonable(cfg: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in cfg.items():
        if isinstance(v, dict):
            out[k] = _jsonable(v)
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[k] = v
        elif isinstance(v, (list, tuple)) and all(
                isinstance(x, (int, float, str, bool)) for x in v):
            out[k] = list(v)
        else:
            out[k] = repr(v)
    return out


def _quad_extras(res: Any, pos: FloatArray, plan: Any, dt: float, mode: str,
                 hover_thrust: float) -> dict[str, Any]:
    """What the quadcopter run flew: speeds, attitudes, thrusts vs ``U`` (see the module doc)."""
    x_span = float(plan.scene.target.center[0] - plan.scene.start[0])
    y = np.asarray(res.outputs, dtype=np.float64)
    speed = np.linalg.norm(y[1:, 3:6], axis=1)
    thrust = np.asarray(res.plant_inputs, dtype=np.float64)
    ex: dict[str, Any] = {
        "quad_mode": mode,
        "x_distance_m": round(x_span, 3),
        "mean_x_speed_m_s": round(x_span / (res.steps * dt), 4),
        "max_x_speed_m_s": round(float(np.max(np.abs(np.diff(pos[:, 0]))) / dt), 4),
        "max_speed_m_s": round(float(speed.max()), 4),
        "mean_speed_m_s": round(float(speed.mean()), 4),
        "max_abs_attitude_rad": round(float(np.max(np.abs(y[:, 6:9]))), 4),
        "thrust_min_n": round(float(thrust.min()), 4),
        "thrust_max_n": round(float(thrust.max()), 4),
        "hover_thrust_n": round(hover_thrust, 4),
        "thrusts_in_U": bool(res.input_bound_ok),
        "paper_steps_speed_m_s": round(x_span / (100 * dt), 2),
    }
    if res.plant_input_bounds is not None:
        lo, hi = res.plant_input_bounds
        ex["U_thrust_lo_n"] = round(float(np.min(lo)), 4)
        ex["U_thrust_hi_n"] = round(float(np.max(hi)), 4)
    if mode == "velocity":
        v_max = float(inspect.signature(demo.QuadVelocityLoop).parameters["v_max"].default)
        ex["velocity_command_bound_m_s"] = v_max
        ex["min_steps_at_bound"] = int(np.ceil(x_span / (v_max * dt)))
    return ex


def run_scene_alg4(scene_name: str, *, seed: int = 0, max_steps: int | None = None,
                   with_homothety: bool = True, quad_mode: str | None = None) -> SceneRun:
    """Algorithm 4 on ``scene_name`` through the demo pipeline (``demo.run_demo``).

    Parameters
    ----------
    scene_name : {"quadcopter_walls", "six_obstacles"}
    seed : int
        Seeds data, env and planner.
    max_steps : int, optional
        Episode cap (default: the demo's).
    with_homothety : bool
        Also plan the paper's homothetic sets when the demo tracks another shape (set counts
        for the comparison with the paper).
    quad_mode : {"thrust", "velocity"}, optional
        ``quadcopter_walls`` only: the demo's quadcopter mode (default: the demo's,
        ``"thrust"``; ``"velocity"`` runs :data:`~.demo.QUAD_VELOCITY_SETTINGS`).

    Returns
    -------
    SceneRun
    """
    if scene_name not in SCENE_ENVS:
        raise ValueError(f"scene_name must be one of {sorted(SCENE_ENVS)}, got {scene_name!r}")
    env_id = SCENE_ENVS[scene_name]
    cfg = demo.DEMO_SETTINGS[env_id]
    if quad_mode is not None:
        if "quad_mode" not in cfg:
            raise ValueError(f"quad_mode is for quadcopter_walls only, not {scene_name!r}")
        if quad_mode not in demo.QUAD_MODES:
            raise ValueError(f"quad_mode must be one of {list(demo.QUAD_MODES)}, "
                             f"got {quad_mode!r}")
        if quad_mode == "velocity":
            cfg = demo.QUAD_VELOCITY_SETTINGS
    probe = gym.make(env_id, scene=scene_name)
    probe_base = unwrap_safe_env(probe)
    oi = list(probe_base.output_indices)
    dt = float(probe_base.dt)
    hover = float(getattr(probe_base, "hover_thrust_n", float("nan")))
    probe.close()
    t0 = time.perf_counter()
    res = demo.run_demo(env_id, seed=seed, out_dir=None, env_kwargs={"scene": scene_name},
                        max_steps=max_steps, quad_mode=quad_mode)
    wall = time.perf_counter() - t0
    offline = {k: float(v) for k, v in res.offline_s.items()}
    loop = max(wall - sum(offline.values()), 0.0)
    plan = res.plan
    shape = str(plan.info.get("set_shape", cfg.get("set_shape", "homothety")))
    pos = np.asarray(res.outputs, dtype=np.float64)[:, oi]
    clearance = np.asarray(plan.scene.clearance(pos), dtype=np.float64)
    hom = None
    if with_homothety:
        hom = (homothety_count(scene_name, seed=seed) if shape != "homothety" else
               HomothetyCount(int(plan.n_sets_before_simplification), len(plan.sets),
                              offline.get("plan", float("nan")), plan))
    extras: dict[str, Any] = {}
    if scene_name == "quadcopter_walls" and len(pos) > 1:
        extras = _quad_extras(res, pos, plan, dt, str(cfg.get("quad_mode", "thrust")), hover)
    settings = _jsonable({k: v for k, v in cfg.items()}) | {"seed": seed}
    return SceneRun(
        scene_name=scene_name, env_id=env_id, set_shape=shape, plan=plan,
        sets_before=int(plan.n_sets_before_simplification), sets_after=len(plan.sets),
        offline_s=offline, reached=bool(res.reached), steps=int(res.steps),
        min_clearance=float(np.min(clearance)), d_min=float(plan.scene.d_min),
        fallbacks=int(res.fallbacks), positions=pos, clearance=clearance,
        qp_s=np.asarray(res.solve_ms, dtype=np.float64)[: max(res.steps, 1)] / 1e3,
        loop_s=loop, dt=dt, settings=settings, homothety=hom,
        references=None if res.references is None else np.asarray(res.references),
        extras=extras,
    )


# ------------------------------------------------------------------------------ markdown
def scenes_markdown(sruns: list[SceneRun]) -> str:
    """Markdown table of the scene runs: **ours / paper** per cell."""
    head = ("| Scene | Tracked set shape | Homothetic sets before -> after Alg. 3 | Tracked "
            "sets before -> after | Offline time (s) | Online time (s) | Online time per step "
            "(s) | Control steps | Reached | Min clearance (m) / d_min |")
    sep = "| --- " * 10 + "|"
    rows = [head, sep]
    for s in sruns:
        p = PAPER_SCENES.get(s.scene_name, {})

        def pv(key: str, nd: int | None = None, _p: dict[str, Any] = p) -> str:
            v = _p.get(key)
            if v is None:
                return "n/a"
            return f"{v:.{nd}f}" if nd is not None else f"{int(v)}"

        h = s.homothety
        hom = "?" if h is None else f"{h.sets_before} -> {h.sets_after}"
        name = s.scene_name if s.pipeline is None else f"{s.scene_name}, {s.pipeline}"
        rows.append(
            f"| {name} | {s.set_shape} | {hom} / {pv('sets_before')} -> "
            f"{pv('sets_after')} | {s.sets_before} -> {s.sets_after} | "
            f"{s.offline_total:.3f} / {pv('offline_s', 3)} | {s.online_s:.3f} / "
            f"{pv('online_s', 2)} | {s.per_step:.5f} / {pv('online_per_step_s', 4)} | "
            f"{s.steps} / {pv('steps')} | {s.reached} | {s.min_clearance:.4f} / {s.d_min} |"
        )
    return "\n".join(rows) + "\n"


# ------------------------------------------------------------------------------- figures
def _panel_sets(ax: Any, scene: Any, sets: Any, dims: tuple[int, int], refs: Any,
                title: str) -> None:
    draw_scene(ax, scene, dims, obstacle_alpha=0.6)
    draw_sets(ax, sets, dims, "tab:blue", "safe sets (target: red)")
    if refs is not None:
        r = np.asarray(refs).reshape(-1, scene.dim)
        ax.plot(r[:, dims[0]], r[:, dims[1]], "*", color="tab:orange", ms=6,
                label="reference points", zorder=4)
    ax.set_xlabel("xyz"[dims[0]] + " (m)")
    ax.set_ylabel("xyz"[dims[1]] + " (m)")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=6, loc="upper left")


def plot_sets_before_after(srun: SceneRun, path: Path, fig_no: str) -> Path:
    """Figs. 6 / 9: the homothetic sets of Algorithm 2 (a) and of Algorithm 3 (b).

    A scene tracked on another shape also gets (c), the tracked sets.
    """
    plt = mpl()
    hom = srun.homothety
    scene = srun.plan.scene
    views = scene_views(scene)
    panels: list[tuple[str, Any, Any]] = []
    if hom is not None:
        raw = [s for s in hom.plan.sets_before if s is not scene.target]
        panels.append((f"(a) Algorithm 2, homothetic sets: {hom.sets_before}", raw, None))
        panels.append((f"(b) Algorithm 3, homothetic sets: {hom.sets_after}",
                       list(hom.plan.sets)[:-1], hom.plan.references))
    if hom is None or hom.plan is not srun.plan:
        panels.append((f"({'abc'[len(panels)]}) tracked by the demo: {srun.set_shape} sets, "
                       f"{srun.sets_before} -> {srun.sets_after}", list(srun.plan.sets)[:-1],
                       srun.plan.references))
    fig, axs = plt.subplots(len(views), len(panels), squeeze=False,
                            figsize=(5.6 * len(panels), (4.0 if scene.dim == 2 else 2.3)
                                     * len(views)))
    for c, (title, sets, refs) in enumerate(panels):
        for r, dims in enumerate(views):
            view = "" if scene.dim == 2 else f" ({'xyz'[dims[0]]}-{'xyz'[dims[1]]} view)"
            _panel_sets(axs[r][c], scene, sets, dims, refs, title + view)
    fig.suptitle(f"{srun.scene_name}: safe sets before and after simplification (cf. Fig. "
                 f"{fig_no}); counts include the target set", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _walls(scene: Any) -> list[tuple[float, float, list[Any]]]:
    """Group the obstacles of a 3-D scene by their x-slab: ``(x0, x1, obstacles)`` per wall."""
    groups: dict[tuple[float, float], list[Any]] = {}
    for o in scene.obstacles:
        lo, hi = o.bounds
        groups.setdefault((round(float(lo[0]), 6), round(float(hi[0]), 6)), []).append(o)
    return [(a, b, obs) for (a, b), obs in sorted(groups.items())]


def plot_tracking(srun: SceneRun, path: Path, fig_no: str) -> Path:
    """Figs. 7 / 10: the closed-loop trajectory of Algorithm 4 over the tracked safe sets.

    3-D scenes get x-y and x-z views plus a y-z cross-section at every wall showing the wall's
    blocks, its hole and where the trajectory passes it.
    """
    from matplotlib.patches import Polygon

    plt = mpl()
    scene = srun.plan.scene
    views = scene_views(scene)
    color = "tab:blue" if scene.dim == 2 else "tab:green"
    pos = srun.positions
    refs = srun.references if srun.references is not None else srun.plan.references
    refs = np.asarray(refs).reshape(-1, scene.dim)
    walls = _walls(scene) if scene.dim == 3 else []
    if scene.dim == 2:
        fig, axs = plt.subplots(1, 1, squeeze=False, figsize=(9, 4.4))
        main = [axs[0][0]]
    else:
        fig = plt.figure(figsize=(11, 8.2))
        gs = fig.add_gridspec(3, max(len(walls), 1), height_ratios=[1, 1, 1.25])
        main = [fig.add_subplot(gs[0, :]), fig.add_subplot(gs[1, :])]
    for ax, dims in zip(main, views, strict=True):
        draw_scene(ax, scene, dims, obstacle_alpha=0.45 if scene.dim == 3 else 1.0)
        draw_sets(ax, list(srun.plan.sets)[:-1], dims, "tab:blue",
                  f"{srun.set_shape} safe sets", 0.6, 0.5)
        ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=8,
                label="reference points", zorder=4)
        ax.plot(pos[::5 if scene.dim == 3 else 1, dims[0]],
                pos[::5 if scene.dim == 3 else 1, dims[1]], "-*", color=color, ms=2.5,
                lw=1, label="trajectory (Algorithm 4)" + (", every 5th step" if scene.dim == 3
                                                          else ""), zorder=5)
        ax.plot(*scene.start[list(dims)], "o", color="k", ms=4, label="start", zorder=6)
        ax.set_xlabel("xyz"[dims[0]] + " (m)")
        ax.set_ylabel("xyz"[dims[1]] + " (m)")
        ax.legend(fontsize=6, loc="upper left", ncol=2)
        if scene.dim == 3:
            ax.set_title(f"{'xyz'[dims[0]]}-{'xyz'[dims[1]]} view (walls drawn translucent: "
                         "the holes are in the y-z sections below)", fontsize=8)
    for w, (x0, x1, obs) in enumerate(walls):
        ax = fig.add_subplot(gs[2, w])
        lo, hi = scene.workspace.bounds
        for o in obs:
            ax.add_patch(Polygon(proj(o, (1, 2)), closed=True, color="0.65", zorder=1))
        inside = (pos[:, 0] >= x0) & (pos[:, 0] <= x1)
        near = (pos[:, 0] >= x0 - 0.3) & (pos[:, 0] <= x1 + 0.3)
        ax.plot(pos[near, 1], pos[near, 2], ".", color=color, ms=2, alpha=0.5,
                label="trajectory within 0.3 m of the wall", zorder=4)
        if inside.any():
            ax.plot(pos[inside, 1], pos[inside, 2], "*", color="k", ms=4,
                    label="trajectory inside the wall slab", zorder=5)
            cl = float(scene.clearance(pos[inside]).min())
            ax.set_title(f"wall {w + 1} (x in [{x0:g}, {x1:g}] m), y-z section: hole = white; "
                         f"min clearance in the slab {cl:.3f} m", fontsize=8)
        else:
            ax.set_title(f"wall {w + 1} (x in [{x0:g}, {x1:g}] m): not reached", fontsize=8)
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[2], hi[2])
        ax.set_aspect("equal")
        ax.set_xlabel("y (m)")
        ax.set_ylabel("z (m)")
        ax.legend(fontsize=6, loc="upper right")
    main[0].figure.suptitle(
        f"{srun.scene_name}: tracking under Algorithm 4"
        + ("" if srun.pipeline is None else f" ({srun.pipeline})")
        + f" (cf. Fig. {fig_no}); "
        f"{'reached' if srun.reached else 'NOT reached'} in {srun.steps} steps, min clearance "
        f"{srun.min_clearance:.3f} m (d_min {srun.d_min} m)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
