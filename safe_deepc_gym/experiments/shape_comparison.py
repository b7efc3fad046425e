"""Safe-set shapes in closed loop: the paper's homothetic sets vs boxes vs IRIS regions.

For each scene and seed one input-output data set is collected (model-free, at the roomiest
point, as in :func:`~safe_deepc_gym.experiments.demo.run_demo`); then, with that same data and
the same tracker settings, the scene is planned with every set shape and tracked by
:class:`~safe_deepc_gym.control.DeePCTracker` until the target is reached or the step cap.

Measured per run: number of sets, covered area/volume (Monte Carlo over the workspace box),
planning time, whether and after how many steps the target was reached, the minimum true
clearance against ``d_min`` and the median solve time of the tracker's QP.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from .._threads import limit_blas_threads
from ..envs import unwrap_safe_env
from ..envs.profiles import DEMO_SETTINGS
from ..planning import SET_SHAPES, SafeSetPlan, SetShape, is_set_shape, plan_safe_sets
from .demo import demo_data, demo_tracker
from .rollout import run_closed_loop

__all__ = ["CASES", "SHAPES", "ShapeRun", "compare_shapes", "covered_measure", "markdown_table",
           "run_scene"]

#: Shapes compared (``plan_safe_sets(set_shape=...)``).
SHAPES: tuple[SetShape, ...] = SET_SHAPES

#: Scene -> (env id, extra ``gym.make`` arguments). Workspace2D is noise-free by default;
#: the mecanum env keeps its default 5 mm measurement noise.
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "six_obstacles": ("SafeDeePC-Workspace2D-v0", {"scene": "six_obstacles"}),
    "two_obstacles": ("SafeDeePC-Workspace2D-v0", {"scene": "two_obstacles"}),
    "mecanum_lab": ("SafeDeePC-Mecanum-v0", {"scene": "mecanum_lab"}),
}


@dataclass(frozen=True)
class ShapeRun:
    """One closed-loop run of one shape on one scene and seed."""

    scene: str
    shape: str
    seed: int
    sets: int
    sets_before: int
    covered: float
    plan_s: float
    reached: bool
    steps: int
    min_clearance: float
    d_min: float
    solve_ms_median: float
    fallbacks: int
    dt: float = float("nan")
    error: str = ""

    @property
    def time_to_target(self) -> float:
        """Closed-loop time to the target in seconds (``nan`` if not reached)."""
        return self.steps * self.dt if self.reached else float("nan")

    @property
    def safe(self) -> bool:
        """True clearance at least ``d_min`` at every step."""
        return bool(self.min_clearance >= self.d_min - 1e-9)


def covered_measure(plan: SafeSetPlan, n: int = 20000, seed: int = 0) -> float:
    """Monte-Carlo area/volume (m^2 / m^3) of the union of the plan's sets.

    Parameters
    ----------
    plan : SafeSetPlan
    n : int
        Uniform points in the workspace's bounding box.
    seed : int
        Seed of the points (the same points for every shape).
    """
    sc = plan.scene
    lo, hi = (np.asarray(x, dtype=float) for x in sc.workspace.bounds)
    rng = np.random.default_rng(seed)
    P = lo + rng.random((n, sc.dim)) * (hi - lo)
    cov = np.zeros(n, dtype=bool)
    for S in plan.sets:
        cov |= np.asarray(S.contains(P), dtype=bool)
    return float(cov.mean() * np.prod(hi - lo))


def run_scene(
    scene: str,
    seed: int,
    shapes: Sequence[str] = SHAPES,
    max_steps: int | None = None,
    data_length: int | None = None,
) -> list[ShapeRun]:
    """Collect one data set for ``scene`` and ``seed``, then plan and track every shape.

    Parameters
    ----------
    scene : str
        A key of :data:`CASES`.
    seed : int
        Seeds the data collection and the env's noise (the same for every shape).
    shapes : sequence of str
        Set shapes to compare.
    max_steps : int, optional
        Step cap of each closed loop (default: the env's ``max_steps`` of ``DEMO_SETTINGS``).
    data_length : int, optional
        Override the data length ``T`` (default from ``DEMO_SETTINGS``).

    Returns
    -------
    list of ShapeRun
        One per shape. A planning or tracking error is recorded in ``error``, not raised.
    """
    if scene not in CASES:
        raise ValueError(f"unknown scene {scene!r}; choose one of {sorted(CASES)}")
    bad = [s for s in shapes if not is_set_shape(s)]
    if bad:
        raise ValueError(f"unknown shapes {bad}; choose from {list(SHAPES)}")
    cfg = DEMO_SETTINGS[CASES[scene][0]]
    cap = int(cfg["max_steps"] if max_steps is None else max_steps)
    T = int(cfg["T"] if data_length is None else data_length)
    with limit_blas_threads(1):  # for this call only: the caller's thread counts come back
        return _track_shapes(scene, seed, shapes, cap, T)


def _track_shapes(scene: str, seed: int, shapes: Sequence[str], cap: int,
                  T: int) -> list[ShapeRun]:  # noqa: N803
    """:func:`run_scene` with its arguments checked (one BLAS thread)."""
    env_id, env_kwargs = CASES[scene]
    cfg = DEMO_SETTINGS[env_id]
    env = gym.make(env_id, max_episode_steps=cap, **env_kwargs)
    base = unwrap_safe_env(env)
    sc = base.scene
    data = demo_data(env, {**cfg, "T": T}, seed=seed)
    runs = []
    nan = float("nan")
    for shape in filter(is_set_shape, shapes):  # all of them (checked above), typed SetShape
        # the fields of a run that did not track (yet): no steps, no clearance, no solve time
        run = ShapeRun(scene=scene, shape=shape, seed=seed, sets=0, sets_before=0, covered=nan,
                       plan_s=nan, reached=False, steps=0, min_clearance=nan,
                       d_min=float(sc.d_min), solve_ms_median=nan, fallbacks=0)
        t0 = time.perf_counter()
        try:
            plan = plan_safe_sets(sc, set_shape=shape, seed=seed)
        except ValueError as e:
            runs.append(dataclasses.replace(run, error=f"planning: {e}"))
            continue
        t_plan = time.perf_counter() - t0
        run = dataclasses.replace(run, sets=plan.n_sets,
                                  sets_before=plan.n_sets_before_simplification,
                                  covered=covered_measure(plan), plan_s=t_plan,
                                  dt=float(base.dt))
        try:
            tracker = demo_tracker(env, data, plan, cfg)
            roll = run_closed_loop(env, tracker, seed)
        except ValueError as e:
            runs.append(dataclasses.replace(run, error=f"tracking: {e}"))
            continue
        runs.append(dataclasses.replace(
            run, reached=roll.reached, steps=roll.steps,
            min_clearance=float(np.min(roll.clearance)),
            solve_ms_median=float(np.median(roll.solve_ms)) if roll.solve_ms else nan,
            fallbacks=int(tracker.stats["fallback_shifted"] + tracker.stats["fallback_stop"])))
    env.close()
    return runs


def compare_shapes(
    scenes: Iterable[str] = tuple(CASES),
    seeds: Iterable[int] = (0, 1, 2),
    shapes: Sequence[str] = SHAPES,
    max_steps: int | None = None,
    data_length: int | None = None,
) -> dict[str, Any]:
    """Run :func:`run_scene` over scenes and seeds; return per-run rows and per-shape summaries.

    Returns
    -------
    dict
        ``runs`` (one dict per run), ``summary`` (per scene and shape: sets, covered, plan time,
        reached count, median steps to target over the reached runs, worst clearance,
        median solve time), and ``settings`` (env ids and tracker options used).
    """
    seeds = [int(s) for s in seeds]
    runs: list[ShapeRun] = []
    for sc in scenes:
        for s in seeds:
            runs.extend(run_scene(sc, s, shapes, max_steps=max_steps, data_length=data_length))
    summary = []
    for sc in dict.fromkeys(r.scene for r in runs):
        for shape in shapes:
            rs = [r for r in runs if r.scene == sc and r.shape == shape]
            ok = [r for r in rs if not r.error]
            reached = [r for r in ok if r.reached]
            summary.append(
                {
                    "scene": sc,
                    "shape": shape,
                    "runs": len(rs),
                    "errors": len(rs) - len(ok),
                    "sets": _med([r.sets for r in ok]),
                    "covered": _med([r.covered for r in ok]),
                    "plan_s": _med([r.plan_s for r in ok]),
                    "reached": len(reached),
                    "steps_to_target": _med([r.steps for r in reached]),
                    "time_to_target_s": _med([r.time_to_target for r in reached]),
                    "steps_all": [r.steps if r.reached else None for r in ok],
                    "min_clearance": min((r.min_clearance for r in ok), default=float("nan")),
                    "d_min": rs[0].d_min if rs else float("nan"),
                    "safe": all(r.safe for r in ok),
                    "solve_ms_median": _med([r.solve_ms_median for r in ok]),
                    "fallbacks": sum(r.fallbacks for r in ok),
                }
            )
    settings = {
        sc: {
            "env_id": CASES[sc][0],
            "env_kwargs": CASES[sc][1],
            **{k: v for k, v in DEMO_SETTINGS[CASES[sc][0]].items() if k != "set_shape"},
        }
        for sc in dict.fromkeys(r.scene for r in runs)
    }
    return {
        "seeds": seeds,
        "shapes": list(shapes),
        "settings": settings,
        "summary": summary,
        "runs": [asdict(r) | {"time_to_target_s": r.time_to_target} for r in runs],
    }


def _med(x: Sequence[float]) -> float | None:
    vals = [float(v) for v in x if v is not None and np.isfinite(v)]
    return float(statistics.median(vals)) if vals else None


def markdown_table(result: dict[str, Any]) -> str:
    """The per-shape summary of :func:`compare_shapes` as a markdown table."""
    n = len(result["seeds"])
    lines = [
        "| scene | shape | sets | covered | plan s | reached | steps to target (median; per seed)"
        " | time to target s | min clearance / d_min | median solve ms |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def f(x: float | None, fmt: str) -> str:
        return "-" if x is None or not np.isfinite(x) else format(x, fmt)

    for row in result["summary"]:
        per = ", ".join("-" if s is None else str(s) for s in row["steps_all"])
        unit = "m³" if row["scene"] == "quadcopter_walls" else "m²"
        err = f" ({row['errors']} errors)" if row["errors"] else ""
        lines.append(
            f"| {row['scene']} | {row['shape']} | {f(row['sets'], '.0f')} | "
            f"{f(row['covered'], '.2f')} {unit} | {f(row['plan_s'], '.3f')} | "
            f"{row['reached']}/{n}{err} | {f(row['steps_to_target'], '.0f')} ({per}) | "
            f"{f(row['time_to_target_s'], '.2f')} | "
            f"{f(row['min_clearance'], '.4f')} / {row['d_min']} | "
            f"{f(row['solve_ms_median'], '.2f')} |"
        )
    return "\n".join(lines)
