"""The main job: Algorithm 4 end to end on one environment.

1. collect one persistently exciting input-output trajectory through the env (no model,
   :func:`demo_data`);
2. plan the chain of safe sets offline (Algorithms 1-3, :func:`demo_plan`);
3. track it online with (robust) DeePC and set contraction (:func:`demo_tracker` in the closed
   loop of :func:`~safe_deepc_gym.experiments.rollout.run_closed_loop`), measuring clearance and
   inputs;
4. write the equivalents of Figs. 14-15 (:func:`~safe_deepc_gym.experiments.figures.write_figures`:
   trajectory over the sets; inputs and ``|v_x| + |v_y|``).

The per-env settings are :data:`~safe_deepc_gym.envs.profiles.DEMO_SETTINGS`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .._progress import StepProgress
from .._threads import limit_blas_threads
from .._typing import FloatArray
from ..control import DeePCTracker
from ..control.from_env import collect_env_data, plan_env_sets, tracker_from_data
from ..data import IOData
from ..data.hold import hold_position, quad_hold_position
from ..envs.profiles import (
    DEMO_SETTINGS,
    QUAD_MODES,
    QUAD_NOISY_SETTINGS,
    QUAD_VELOCITY_SETTINGS,
    demo_settings,
)
from ..planning import SafeSetPlan
from ..scenes import roomiest_point
from ..wrappers.quad_velocity_loop import QuadVelocityLoop
from .figures import input_box_bounds, write_figures
from .rollout import run_closed_loop

_log = logging.getLogger(__name__)

__all__ = [
    "DEMO_SETTINGS",
    "QUAD_MODES",
    "QUAD_NOISY_SETTINGS",
    "QUAD_VELOCITY_SETTINGS",
    "DemoResult",
    "QuadVelocityLoop",
    "demo_data",
    "demo_plan",
    "demo_settings",
    "demo_tracker",
    "hold_position",
    "limit_blas_threads",
    "quad_hold_position",
    "roomiest_point",
    "run_demo",
    "seed_table",
    "write_figures",
]


@dataclass
class DemoResult:
    """What a demo run measured."""

    env_id: str
    reached: bool
    steps: int
    min_clearance: float
    d_min: float
    max_input_l1: float
    input_bound_ok: bool
    solve_ms: FloatArray
    fallbacks: int
    offline_s: dict[str, float]
    plan: SafeSetPlan
    outputs: FloatArray
    inputs: FloatArray
    figures: list[str] = field(default_factory=list)
    #: inputs as applied to the plant (the rotor thrusts in N for the quadcopter, in any action
    #: units), checked against U in those units (the quadcopter's ``thrust_set``)
    plant_inputs: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    references: FloatArray | None = None
    #: bounding box ``(lower, upper)`` of the plant's input set U (for the figures)
    plant_input_bounds: tuple[FloatArray, FloatArray] | None = None
    #: what :meth:`DeePCTracker.from_env` chose from the data (``T``, weights, rank, margin)
    autoconf: dict[str, Any] = field(default_factory=dict)

    @property
    def safe(self) -> bool:
        """Clearance at least ``d_min`` at every step and every input in ``U``."""
        return bool(self.min_clearance >= self.d_min - 1e-9 and self.input_bound_ok)

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {
            "env_id": self.env_id,
            "reached": self.reached,
            "steps": self.steps,
            "min_clearance_m": round(self.min_clearance, 4),
            "d_min_m": self.d_min,
            "max_abs_vx_plus_abs_vy": round(self.max_input_l1, 4),
            "plant_input_min": round(float(self.plant_inputs.min(initial=np.inf)), 4),
            "plant_input_max": round(float(self.plant_inputs.max(initial=-np.inf)), 4),
            "inputs_in_U": self.input_bound_ok,
            "solve_ms_median": round(float(np.median(self.solve_ms)), 4),
            "solve_ms_p95": round(float(np.percentile(self.solve_ms, 95)), 4),
            "fallbacks": self.fallbacks,
            "n_safe_sets": len(self.plan.sets),
            "offline_s": {k: round(v, 4) for k, v in self.offline_s.items()},
            "autoconf": self.autoconf,
            "figures": self.figures,
        }

    def report(self) -> str:
        """Human-readable summary."""
        s = self.summary()
        lines = [
            f"{self.env_id}: {'reached the target' if self.reached else 'did NOT reach the target'}"
            f" in {self.steps} steps",
            f"  minimum clearance {s['min_clearance_m']} m (d_min {self.d_min} m)"
            f" -> {'safe' if self.min_clearance >= self.d_min - 1e-9 else 'UNSAFE'}",
            (
                f"  max |v_x|+|v_y| {s['max_abs_vx_plus_abs_vy']} (bound 1), inputs in U: "
                f"{self.input_bound_ok}"
                if self.plant_inputs.shape[1] == 2
                else f"  DeePC inputs = rotor thrusts in [{s['plant_input_min']}, "
                f"{s['plant_input_max']}] N, all in U: {self.input_bound_ok}"
                if self.inputs.shape[1] == self.plant_inputs.shape[1]
                else f"  DeePC velocity commands max |v_x|+|v_y| {s['max_abs_vx_plus_abs_vy']}; "
                f"rotor thrusts in [{s['plant_input_min']}, {s['plant_input_max']}] N, "
                f"all in U: {self.input_bound_ok}"
            ),
            f"  DeePC solve time median {s['solve_ms_median']} ms, p95 {s['solve_ms_p95']} ms,"
            f" fallbacks {self.fallbacks}",
            f"  offline: {s['offline_s']}  ({s['n_safe_sets']} safe sets)",
            f"  from the data: T = {self.autoconf.get('T')}, output_margin "
            f"{self.autoconf.get('output_margin_m', 0.0):.4f} m, lambda_g "
            f"{self.autoconf.get('lambda_g')}, lambda_sigma {self.autoconf.get('lambda_sigma')}, "
            f"rank {self.autoconf.get('rank')}",
        ]
        lines += [f"  wrote {f}" for f in self.figures]
        return "\n".join(lines)


def run_demo(
    env_id: str = "SafeDeePC-Mecanum-v0",
    *,
    seed: int = 0,
    out_dir: str | Path | None = "demo_output",
    gif: bool = False,
    set_shape: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    tracker_kwargs: dict[str, Any] | None = None,
    max_steps: int | None = None,
    quad_mode: str | None = None,
    noise_settings: bool | None = None,
    progress: bool = False,
) -> DemoResult:
    """Run Algorithm 4 on ``env_id`` and return what was measured.

    Parameters
    ----------
    env_id : str
        A registered ``SafeDeePC-*`` id.
    seed : int
        Seeds data collection, the env's noise and the planner.
    out_dir : path or None
        Where the figures go; ``None`` writes nothing.
    gif : bool
        Also write ``trajectory.gif`` from the env's ``rgb_array`` frames.
    set_shape : {"homothety", "box", "iris"}, optional
        Override the per-env safe-set shape of :data:`DEMO_SETTINGS`.
    env_kwargs : dict, optional
        Extra ``gym.make`` arguments (e.g. ``dynamics="nonlinear"``, ``measurement_noise_std``).
    tracker_kwargs : dict, optional
        Override :class:`~safe_deepc_gym.control.DeePCTracker` options of :data:`DEMO_SETTINGS`.
    max_steps : int, optional
        Episode cap (default from :data:`DEMO_SETTINGS`).
    quad_mode : {"thrust", "velocity"}, optional
        Quadcopter only: "thrust" (default, :data:`DEMO_SETTINGS`) runs DeePC directly on the
        rotor thrusts; "velocity" (:data:`QUAD_VELOCITY_SETTINGS`) runs it on the velocity
        commands of :class:`QuadVelocityLoop`.
    noise_settings : bool, optional
        Quadcopter thrust mode: True runs the hand-set :data:`QUAD_NOISY_SETTINGS` as they are
        (no data-driven choices); ``None`` (default): the tracker is
        :meth:`DeePCTracker.from_env` at every noise level (tightening, weights, rank and data
        length from the data, ``docs/self_configuring.md``).
    progress : bool
        Show a progress bar of the env steps (data collection, then the episode) on stderr.
    """
    if env_id not in DEMO_SETTINGS:
        raise ValueError(f"no demo settings for {env_id!r}; choose one of {sorted(DEMO_SETTINGS)}")
    # the tightening, weights and data length come from the data (the README's one-line path)
    cfg = demo_settings(env_id, quad_mode, noise_settings=noise_settings)
    with limit_blas_threads(1):  # for this run only: the caller's thread counts come back
        return _run(env_id, cfg, seed=seed, out_dir=out_dir, gif=gif, set_shape=set_shape,
                    env_kwargs=env_kwargs, tracker_kwargs=tracker_kwargs,
                    max_steps=max_steps, noise_settings=noise_settings, progress=progress)


def _run(env_id: str, cfg: dict[str, Any], *, seed: int, out_dir: str | Path | None, gif: bool,
         set_shape: str | None, env_kwargs: dict[str, Any] | None,
         tracker_kwargs: dict[str, Any] | None, max_steps: int | None,
         noise_settings: bool | None, progress: bool) -> DemoResult:
    """:func:`run_demo` with its settings ``cfg`` chosen (one BLAS thread)."""
    steps_cap = int(cfg["max_steps"] if max_steps is None else max_steps)
    render_mode = "rgb_array" if gif else None
    env: Any = gym.make(env_id, render_mode=render_mode, max_episode_steps=steps_cap,
                        **(env_kwargs or {}))
    base = env.unwrapped
    scene = base.scene
    env = bar = StepProgress(env, "collecting data, planning", enabled=progress)
    if cfg.get("velocity_loop"):
        env = QuadVelocityLoop(env)

    t0 = time.perf_counter()
    # the README's one-line path; the hand-set noisy quadcopter profile (asked for) keeps its values
    tracker = DeePCTracker.from_env(env, seed=seed, profile=cfg, set_shape=set_shape,
                                    autoconf=not noise_settings, **(tracker_kwargs or {}))
    t_from_env = time.perf_counter() - t0
    _log.info("%s: data, safe sets and settings in %.1f s", env_id, t_from_env)
    plan: SafeSetPlan = tracker.plan  # type: ignore[attr-defined]
    report = plan.verify()
    if not report.ok:
        raise ValueError(f"the planned safe sets failed verification: {report.failures}")
    if render_mode is not None:
        base.set_safe_sets(plan.sets)

    bar.phase("tracking", steps_cap)
    roll = run_closed_loop(env, tracker, seed, render=render_mode is not None)
    env.close()

    inputs = roll.inputs
    plant_u = roll.plant_inputs
    # the quadcopter's plant inputs are its thrusts in N (info["thrust"]) in any action units
    plant_set = getattr(base, "thrust_set", base.input_set)
    in_u = bool(np.all(plant_u @ plant_set.A.T <= plant_set.b + 1e-9)) if roll.steps \
        else True
    l1 = float(np.max(np.abs(inputs[:, :2]).sum(axis=1))) if roll.steps else 0.0
    result = DemoResult(
        env_id=env_id,
        reached=roll.reached,
        steps=roll.steps,
        min_clearance=float(np.min(roll.clearance)),
        d_min=scene.d_min,
        max_input_l1=l1,
        plant_inputs=plant_u,
        input_bound_ok=in_u,
        solve_ms=np.array(roll.solve_ms) if roll.solve_ms else np.zeros(1),
        fallbacks=int(tracker.stats["fallback_shifted"] + tracker.stats["fallback_stop"]),
        offline_s={"from_env": t_from_env, "deepc_build": tracker.build_time},
        plan=plan,
        outputs=roll.outputs,
        inputs=inputs,
        references=np.asarray(tracker.qp_references[:-1], dtype=np.float64),
        plant_input_bounds=input_box_bounds(plant_set),
        autoconf=dict(tracker.autoconf),  # type: ignore[attr-defined]
    )
    if out_dir is not None:
        result.figures = write_figures(result, Path(out_dir), base.output_indices, roll.frames)
    return result


def demo_data(env: Any, settings: dict[str, Any], *, seed: int = 0) -> IOData:
    """The demo's data collection through ``env`` (model-free, only the recorded data are used).

    Parameters
    ----------
    env : gymnasium.Env
        The env (a :class:`QuadVelocityLoop` for the quadcopter's velocity mode).
    settings : dict
        An entry of :data:`DEMO_SETTINGS` (``T``, ``dither``, ``quad_mode``, ``hold_gain``).
    seed : int

    Returns
    -------
    IOData
        Velocity loop: uniform velocity commands through the PD loop. Quadcopter thrust mode:
        excitation around hover on the thrusts under a position hold at the start. Otherwise:
        excitation under a position hold at :func:`roomiest_point` of the scene.
    """
    return collect_env_data(env, settings, seed=seed)


def demo_tracker(env: Any, data: IOData, plan: SafeSetPlan, settings: dict[str, Any],
                 **overrides: Any) -> DeePCTracker:
    """The demo's :class:`~safe_deepc_gym.control.DeePCTracker` for ``env``.

    Parameters
    ----------
    env : gymnasium.Env
        The env the tracker will drive (its ``unwrapped`` gives ``U`` and the output indices;
        a :class:`QuadVelocityLoop` gives its velocity box as ``U``).
    data : IOData
    plan : SafeSetPlan
    settings : dict
        An entry of :data:`DEMO_SETTINGS`: horizons, ``robust``, ``tracker`` options, ``n_x``.
    **overrides
        Tracker options replacing the settings' ones (``robust`` included).

    Returns
    -------
    DeePCTracker
        In quadcopter thrust mode ``u_ref`` and ``stop_input`` default to the hover thrust;
        with ``n_x`` in the settings the exact-rank data checks are off (12 outputs of very
        different sizes make them numerically unreliable).
    """
    tracker: DeePCTracker = tracker_from_data(env, DeePCTracker, data, plan, settings,
                                              **overrides)
    return tracker


def demo_plan(scene: Any, settings: dict[str, Any], *, seed: int = 0,
              set_shape: str | None = None) -> SafeSetPlan:
    """The demo's offline phase: Algorithms 1-3 with the settings' shape and planning margin.

    Parameters
    ----------
    scene : Scene
        The env's scene (its ``d_min`` is the safety requirement).
    settings : dict
        An entry of :data:`DEMO_SETTINGS`: ``set_shape`` (default "homothety") and
        ``plan_margin`` (m, default 0): the sets are planned for ``d_min + plan_margin``, so the
        tracked sets keep that much more room for measurement noise; the env's cost, the
        clearance checks and the reports still use the scene's ``d_min``.
    seed : int
    set_shape : str, optional
        Overrides ``settings["set_shape"]``.

    Returns
    -------
    SafeSetPlan
    """
    return plan_env_sets(scene, settings, seed=seed, set_shape=set_shape)


def seed_table(env_id: str = "SafeDeePC-Mecanum-v0", seeds: Any = range(10),
               **kwargs: Any) -> list[dict[str, Any]]:
    """Run :func:`run_demo` for several seeds (no figures) and return one summary row each.

    Parameters
    ----------
    env_id : str
    seeds : iterable of int
    **kwargs
        Passed to :func:`run_demo`.

    Returns
    -------
    list of dict
        ``seed``, ``reached``, ``steps``, ``min_clearance_m``, ``safe``, ``fallbacks``,
        ``solve_ms_median``, ``solve_ms_p95``.
    """
    rows = []
    for s in seeds:
        r = run_demo(env_id, seed=int(s), out_dir=None, **kwargs)
        summ = r.summary()
        rows.append({"seed": int(s), "reached": r.reached, "steps": r.steps,
                     "min_clearance_m": summ["min_clearance_m"], "safe": r.safe,
                     "fallbacks": r.fallbacks, "solve_ms_median": summ["solve_ms_median"],
                     "solve_ms_p95": summ["solve_ms_p95"]})
    return rows
