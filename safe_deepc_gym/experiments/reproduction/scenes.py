"""Algorithm 4 on the paper's other scenes: ``quadcopter_walls`` (Sec. 6.1) and ``six_obstacles``.

The tracked runs are *the demo's pipeline*, not a second tuning: :func:`run_scene_alg4` calls
:func:`safe_deepc_gym.experiments.demo.run_demo` with the env's
:data:`~safe_deepc_gym.envs.profiles.DEMO_SETTINGS` (data collection, safe-set shape, DeePC
horizons and :class:`~safe_deepc_gym.control.DeePCTracker` options). For the quadcopter the
demo's default (``quad_mode="thrust"``, the paper's Sec. 6.1 setting) flies DeePC directly on
the four rotor thrusts in N (``normalize_actions=False``, :data:`SCENE_ENV_KWARGS`: the paper's
units, not the env's default ``[-1, 1]`` actions), the env's own input set ``U``, with the full
measured 12-state as output;
``quad_mode="velocity"`` runs DeePC over the PD velocity loop
:class:`~safe_deepc_gym.wrappers.quad_velocity_loop.QuadVelocityLoop`. The paper's set counts
(Sec. 6.1: 77 -> 25, Example 4.6: 56 -> 16) are about its *homothetic* sets, so the homothetic
plan of the same scene is computed alongside (:func:`homothety_count`) and reported next to the
tracked plan.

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

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import safe_deepc_gym.envs  # noqa: F401  (registers the environments)

from ..._typing import FloatArray
from ...envs import unwrap_safe_env
from ...envs.profiles import DEMO_SETTINGS, QUAD_MODES, QUAD_VELOCITY_SETTINGS
from ...planning import plan_safe_sets
from ...wrappers.quad_velocity_loop import QuadVelocityLoop
from ..demo import run_demo

__all__ = [
    "NOT_COUNTED",
    "PAPER_SCENES",
    "QUAD_MODE_LABELS",
    "SCENE_ENVS",
    "SCENE_ENV_KWARGS",
    "HomothetyCount",
    "SceneRun",
    "homothety_count",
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
#: Env arguments of each scene beyond the scene itself: the quadcopter flies the paper's rotor
#: thrusts in N (``U = [0, T_max]^4``), not the env's default normalised actions.
SCENE_ENV_KWARGS: dict[str, dict[str, Any]] = {
    "quadcopter_walls": {"normalize_actions": False},
    "six_obstacles": {},
}
#: ``SceneRun.offline_s`` key of what ``DeePCTracker.from_env`` spent beyond planning and the
#: build: collecting the data and choosing the settings from them (reported, not counted).
NOT_COUNTED = "data_and_settings"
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
        """Planning + DeePC build (s); not :data:`NOT_COUNTED`, the rest of ``from_env``.

        The data collection is an experiment and not counted, nor is choosing the settings from
        the data.
        """
        return float(sum(v for k, v in self.offline_s.items() if k != NOT_COUNTED))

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
                 hover_thrust: float, v_max: float | None) -> dict[str, Any]:
    """What the quadcopter run flew: speeds, attitudes, thrusts vs ``U`` (see the module doc).

    ``v_max`` is the bound (m/s) of the velocity command in velocity mode (else ``None``).
    """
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
    if mode == "velocity" and v_max is not None:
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
        ``"thrust"``; ``"velocity"`` runs :data:`~.QUAD_VELOCITY_SETTINGS`).

    Returns
    -------
    SceneRun
    """
    if scene_name not in SCENE_ENVS:
        raise ValueError(f"scene_name must be one of {sorted(SCENE_ENVS)}, got {scene_name!r}")
    env_id = SCENE_ENVS[scene_name]
    cfg = DEMO_SETTINGS[env_id]
    if quad_mode is not None:
        if "quad_mode" not in cfg:
            raise ValueError(f"quad_mode is for quadcopter_walls only, not {scene_name!r}")
        if quad_mode not in QUAD_MODES:
            raise ValueError(f"quad_mode must be one of {list(QUAD_MODES)}, "
                             f"got {quad_mode!r}")
        if quad_mode == "velocity":
            cfg = QUAD_VELOCITY_SETTINGS
    env_kwargs = {"scene": scene_name, **SCENE_ENV_KWARGS[scene_name]}
    probe = gym.make(env_id, **env_kwargs)
    probe_base = unwrap_safe_env(probe)
    oi = list(probe_base.output_indices)
    dt = float(probe_base.dt)
    hover = float(getattr(probe_base, "hover_thrust_n", float("nan")))
    # the command bound of the demo's velocity loop (run_demo wraps the env the same way)
    v_max = QuadVelocityLoop(probe).v_max if cfg.get("velocity_loop") else None
    probe.close()
    t0 = time.perf_counter()
    res = run_demo(env_id, seed=seed, out_dir=None, env_kwargs=env_kwargs,
                   max_steps=max_steps, quad_mode=quad_mode)
    wall = time.perf_counter() - t0
    plan = res.plan
    # from_env collects the data, chooses the settings from them, plans and builds: the paper's
    # offline time is the planning and the build, the rest is reported beside it, not counted
    offline = {"plan": float(plan.timings["total"]),
               "deepc_build": float(res.offline_s["deepc_build"])}
    offline[NOT_COUNTED] = max(float(res.offline_s["from_env"]) - sum(offline.values()), 0.0)
    loop = max(wall - sum(offline.values()), 0.0)
    shape = str(plan.info.get("set_shape", cfg.get("set_shape", "homothety")))
    pos = np.asarray(res.outputs, dtype=np.float64)[:, oi]
    clearance = np.asarray(plan.scene.clearance(pos), dtype=np.float64)
    hom = None
    if with_homothety:
        hom = (homothety_count(scene_name, seed=seed) if shape != "homothety" else
               HomothetyCount(int(plan.n_sets_before_simplification), len(plan.sets),
                              offline["plan"], plan))
    extras: dict[str, Any] = {}
    if scene_name == "quadcopter_walls" and len(pos) > 1:
        extras = _quad_extras(res, pos, plan, dt, str(cfg.get("quad_mode", "thrust")), hover,
                              v_max)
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
