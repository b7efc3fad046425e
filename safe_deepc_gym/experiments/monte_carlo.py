"""A seeded Monte Carlo of the DeePC policy and the DeePC safety filter.

Grid: every env of :data:`~safe_deepc_gym.experiments.monte_carlo_runs.ENVS` (mecanum,
Workspace2D, the quadcopter with linear and nonlinear dynamics) at each of its measurement
noise levels, on the env's named scene and ``n_random_scenes`` random scenes (even ones with
rotated obstacles), for each seed.

- **policy** arm: :func:`~safe_deepc_gym.experiments.monte_carlo_runs.make_policy` (the
  tracker's ``from_env`` when it exists) in the closed loop from the scene's start until success,
  termination or the time limit: one run per ``(env, noise, scene, seed)``;
- **shield** arm: one :class:`~safe_deepc_gym.wrappers.SafetyFilter` per ``(env, noise, scene,
  seed)``, over the random, goal-seeking and adversarial agents, from the scene's start and from
  random starts, ``shield_episodes`` episodes each (every episode is a run).

Safety is judged on the true position (``info["clearance"]`` against ``d_min``), with
``info["cost"]`` counted too. The cells run through
:func:`~safe_deepc_gym.experiments.sweep.run_sweep` (Ray, a process pool of ``workers``, or
serially; one BLAS thread each); the records are sorted by run id, so equal arguments give an
equal JSON apart from its ``timing`` fields.
:mod:`~safe_deepc_gym.experiments.monte_carlo_report` writes the cell table and the bar.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .monte_carlo_report import summarize, write_markdown
from .monte_carlo_runs import AGENTS, CORE_ENVS, ENVS, run_task
from .sweep import Cell, run_sweep, write_parquet

__all__ = ["ARMS", "MonteCarloConfig", "default_config", "make_cells", "make_tasks",
           "quick_config", "run_cell", "run_monte_carlo", "task_of", "write_outputs"]

ARMS = ("policy", "shield")


@dataclass(frozen=True)
class MonteCarloConfig:
    """What the Monte Carlo runs (see :func:`default_config`, :func:`quick_config`)."""

    arms: tuple[str, ...] = ARMS
    envs: tuple[str, ...] = CORE_ENVS
    #: noise levels per env; an env missing here takes all of its ``ENVS`` levels
    noises: dict[str, tuple[float, ...]] = field(default_factory=dict)
    n_random_scenes: int = 30
    #: seeds of the policy arm (one run per scene and seed)
    policy_seeds: tuple[int, ...] = (0,)
    #: seeds of the shield arm (one shield per scene and seed)
    shield_seeds: tuple[int, ...] = (0,)
    #: episodes per (agent, start) on one shield (2: 12 episodes per shield, 372 per cell)
    shield_episodes: int = 2
    #: episode caps (steps) per env key; default: policy 600 / 800 / 3000, shield 150 / 1500
    policy_steps: dict[str, int] = field(default_factory=dict)
    shield_steps: dict[str, int] = field(default_factory=dict)
    workers: int = 2
    #: fnmatch pattern of run ids that raise deliberately (tests the exception accounting)
    inject_failure: str | None = None
    quick: bool = False

    def __post_init__(self) -> None:
        bad = [a for a in self.arms if a not in ARMS]
        if bad:
            raise ValueError(f"unknown arms {bad}; choose from {list(ARMS)}")
        bad = [e for e in self.envs if e not in ENVS]
        if bad:
            raise ValueError(f"unknown envs {bad}; choose from {list(ENVS)}")
        for name in ("n_random_scenes", "shield_episodes", "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < (0 if name[0] == "n" else 1):
                raise ValueError(f"{name} must be an integer >= "
                                 f"{0 if name[0] == 'n' else 1}, got {v!r}")


_POLICY_STEPS = {"mecanum": 600, "workspace2d": 800, "quadcopter-linear": 3000,
                 "quadcopter-nonlinear": 3000}
_SHIELD_STEPS = {"mecanum": 150, "workspace2d": 150, "quadcopter-linear": 400,
                 "quadcopter-nonlinear": 400}


def default_config(runs_per_cell: int | None = None) -> MonteCarloConfig:
    """The full grid, sized to finish in about 30 min on 2 cores (see the module's md output).

    ``runs_per_cell`` sets the shield episodes per (agent, start) (default 2: 12 episodes per
    shield, 31 shields per (env, noise) cell: 1,488 episodes noise-free, 744 at 5 mm, with the
    310 policy runs 2,170 runs in all).

    Run time, estimated from samples on a shared 2-core machine (load average ~9): on axis-aligned
    scenes a task (one policy run, or one shield with its 12 episodes) takes 2-12 s, about
    155 s of worker time per scene over the 10 (env, noise) cells of both arms, so 31 scenes
    take ~4,800 s / 2 workers = ~40 min there (less on an idle machine); on the 15 rotated
    scenes the demo's data collection (``roomiest_point``) took 80-260 s per 2-D task, which
    adds hours unless the builder avoids it. ``--random-scenes`` sizes the grid down.
    """
    return MonteCarloConfig(shield_episodes=int(runs_per_cell or 2))


def quick_config() -> MonteCarloConfig:
    """A seconds-long smoke grid: Workspace2D noise-free, 2 scenes, 1 seed, few steps, 1 worker."""
    return MonteCarloConfig(envs=("workspace2d",), noises={"workspace2d": (0.0,)},
                            shield_episodes=1,
                            n_random_scenes=1, policy_steps={"workspace2d": 15},
                            shield_steps={"workspace2d": 10}, workers=1, quick=True)


def make_cells(cfg: MonteCarloConfig, scenes: Sequence[str] | None = None) -> list[Cell]:
    """The grid's cells in a fixed order: arm, env, noise, scene, seed.

    ``scenes`` (default: ``"named"`` and ``random_1`` .. ``random_<n_random_scenes>``) may name
    any scene :func:`~safe_deepc_gym.experiments.monte_carlo_runs.make_scene` accepts.
    """
    names = (["named"] + [f"random_{i}" for i in range(1, cfg.n_random_scenes + 1)]
             if scenes is None else list(scenes))
    return [Cell(env_id=env, scene=scene, seed=int(seed), noise=float(noise), arm=arm)
            for arm in cfg.arms
            for env in cfg.envs
            for noise in cfg.noises.get(env, ENVS[env]["noises"])
            for scene in names
            for seed in (cfg.policy_seeds if arm == "policy" else cfg.shield_seeds)]


def task_of(cell: Cell, cfg: MonteCarloConfig) -> dict[str, Any]:
    """The task of one cell: its keys and the ids of its runs (one per shield episode)."""
    arm, env = cell.arm, cell.env_id
    caps = {**(_POLICY_STEPS if arm == "policy" else _SHIELD_STEPS),
            **(cfg.policy_steps if arm == "policy" else cfg.shield_steps)}
    key = f"{arm}/{env}/{cell.noise:g}/{cell.scene}/{cell.seed}"
    if arm == "policy":
        ids = [f"{key}/policy/start/0"]
    else:
        ids = [f"{key}/{a}/{s}/{k}" for a in ENVS[env].get("agents", AGENTS)
               for s in ("start", "random") for k in range(cfg.shield_episodes)]
    return {"arm": arm, "env": env, "noise": float(cell.noise), "scene": cell.scene,
            "seed": int(cell.seed), "run_ids": ids,
            "max_steps": int(caps[env] if env in caps else caps[env.split("-")[0]]),  # "-moving"
            "inject_failure": cfg.inject_failure}


def make_tasks(cfg: MonteCarloConfig) -> list[dict[str, Any]]:
    """The grid's tasks (:func:`task_of` of every cell of :func:`make_cells`), in order."""
    return [task_of(c, cfg) for c in make_cells(cfg)]


def run_cell(cell: Cell, cfg: MonteCarloConfig) -> dict[str, Any]:
    """Run one cell (the sweep's task): ``run_task(task_of(cell, cfg))``."""
    return run_task(task_of(cell, cfg))


def run_monte_carlo(cfg: MonteCarloConfig, *, progress: bool = False, backend: str = "auto",
                    address: str | None = None,
                    scenes: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the grid and return ``{"config", "runs", "cells", "timing"}`` (JSON-safe).

    The cells run through :func:`~safe_deepc_gym.experiments.sweep.run_sweep` (``backend``,
    ``address``; ``cfg.workers`` CPUs); ``scenes`` as in :func:`make_cells`. ``cells`` are the
    per (arm, env, noise) summaries of
    :func:`~safe_deepc_gym.experiments.monte_carlo_report.summarize`.
    """
    cells = make_cells(cfg, scenes)
    t0 = time.perf_counter()
    sweep = run_sweep(partial(run_cell, cfg=cfg), cells, backend=backend, address=address,
                      num_cpus=cfg.workers, progress=progress)
    results: list[dict[str, Any]] = []
    for cell, row in zip(cells, sweep.rows, strict=True):
        if row["error"] is None:
            results.append(row["result"])
            continue
        t = task_of(cell, cfg)  # a crashed worker: count its runs
        msg = f"{row['error']['type']}: {row['error']['message']}"
        results.append({"runs": [{"run_id": r, "exception": msg,
                                  **{k: t[k] for k in ("arm", "env", "noise", "scene", "seed")},
                                  "agent": r.split("/")[-3], "start": r.split("/")[-2]}
                                 for r in t["run_ids"]], "step_ms": [], "task_s": 0.0})
    runs = sorted((r for res in results for r in res["runs"]), key=lambda r: r["run_id"])
    step_ms: dict[str, list[float]] = {}
    task_s: dict[str, list[float]] = {}
    per_task: dict[str, float] = {}
    for res in results:
        if res["runs"]:
            r0 = res["runs"][0]
            ck = f"{r0['arm']}/{r0['env']}/{r0['noise']:g}"
            step_ms.setdefault(ck, []).extend(res["step_ms"])
            task_s.setdefault(ck, []).append(float(res["task_s"]))
            per_task[r0["run_id"].rsplit("/", 3)[0]] = round(float(res["task_s"]), 3)
    wall = time.perf_counter() - t0
    return {"config": _config_json(cfg), "n_runs": len(runs),
            "cells": summarize(runs, step_ms), "runs": runs,
            "timing": {"wall_s": round(wall, 2), "workers": cfg.workers,
                       "backend": sweep.backend,
                       "task_s_mean_per_cell": {k: round(float(np.mean(v)), 3)
                                                for k, v in sorted(task_s.items())},
                       "task_s": dict(sorted(per_task.items()))}}


def _config_json(cfg: MonteCarloConfig) -> dict[str, Any]:
    d = asdict(replace(cfg))
    return json.loads(json.dumps(d))


def write_outputs(result: dict[str, Any], out_dir: str | Path, command: str) -> list[Path]:
    """Write ``monte_carlo.json`` and ``monte_carlo.md`` (with ``command``) to ``out_dir``.

    With :mod:`pyarrow` installed, the run records also go to ``monte_carlo.parquet``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jp, mp = out / "monte_carlo.json", out / "monte_carlo.md"
    jp.write_text(json.dumps({"command": command, **result}, indent=1, sort_keys=True) + "\n")
    mp.write_text(write_markdown(result, command))
    pq = write_parquet(result["runs"], out / "monte_carlo.parquet")
    return [jp, mp] + ([] if pq is None else [pq])
