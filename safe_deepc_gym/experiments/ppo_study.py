"""The safe-RL study: PPO, PPO-Lagrangian and the DeePC shield, as a list of sweep cells.

Arms (one cell trains one agent and evaluates it; the SB3 PPO settings are the same in all):

===================== ===================================================================
``ppo``               PPO, no shield (its cell also evaluates the same policy under the
                      shield: ``ppo_eval_shield``, and under the shield with the goal
                      tie-break / boundary following: ``ppo_eval_shield_tb`` /
                      ``_tangent``, :mod:`~.ppo_deadlock`)
``ppolag_0``          PPO-Lagrangian, cost limit 0
``ppolag``            PPO-Lagrangian, cost limit ``25 * max_episode_steps / 1000`` (Safety-
                      Gymnasium's 25 per 1000-step episode at the same cost rate: 7.5 for 300)
``ppo_shield``        PPO trained and evaluated under the shield (also ``_tb``, ``_tangent``)
``ppolag_shield``     PPO-Lagrangian (cost limit 0) trained and evaluated under the shield
``deepc``             the standalone ``DeePCTracker.from_env`` (no learning), replanned from
                      every random start (:func:`~.ppo_arms.evaluate_tracker`)
``greedy``            the deadlock probe without learning: full speed at the target under the
                      shield, plain (``greedy_shield``), with the goal tie-break (``_tb``) and
                      with boundary following (``_tangent``, :class:`~.ppo_deadlock.GoalTieBreak`)
===================== ===================================================================

on every env id, noise setting (noise-free, or the env's default noise) and seed. A cell is a
frozen dataclass; :func:`run_cell` is the top-level task (cell -> JSON-safe dict), and
:func:`run_study` runs the cells through :func:`~safe_deepc_gym.experiments.sweep.run_sweep`
(Ray, a local process pool or serially: the same results) and records the git commit of the
code that ran (:func:`code_commit`). ``python scripts/compare_ppo.py`` and ``safe-deepc sweep
ppo`` are its command line (:func:`~.sweep_commands.ppo_command`).
"""

from __future__ import annotations

import json
import logging
import subprocess
import time
from dataclasses import asdict, dataclass, field, replace
from functools import partial as bind
from pathlib import Path
from typing import Any

import numpy as np

from .._threads import limit_blas_threads
from ..baselines.ppo_lagrangian import scaled_cost_limit
from .ppo_arms import (
    deterministic_actor,
    evaluate,
    evaluate_tracker,
    make_study_env,
    train_agent,
)
from .ppo_deadlock import greedy_action
from .sweep import run_sweep

try:
    import fcntl  # POSIX: one lock around each partial-file line
except ImportError:  # pragma: no cover - Windows: lines are appended without the lock
    fcntl = None  # type: ignore[assignment]

_log = logging.getLogger(__name__)

__all__ = ["ARMS", "StudyCell", "StudyConfig", "code_commit", "default_study", "finished_cells",
           "quick_study", "run_cell", "run_study", "study_cells"]

ARMS = ("ppo", "ppolag_0", "ppolag", "ppo_shield", "ppolag_shield", "deepc", "greedy")


@dataclass(frozen=True)
class StudyConfig:
    """Settings of one study (see :func:`default_study`; every field is recorded)."""

    env_ids: tuple[str, ...] = ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0")
    noise: tuple[bool, ...] = (False, True)  # noisy = the env's default noise
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    arms: tuple[str, ...] = ARMS
    total_timesteps: int = 20_000
    eval_episodes: int = 20
    max_episode_steps: int = 300
    n_envs: int = 4
    ppo: tuple[tuple[str, Any], ...] = (
        ("n_steps", 256), ("batch_size", 128), ("n_epochs", 5), ("learning_rate", 3e-4),
        ("gamma", 0.99), ("gae_lambda", 0.95), ("ent_coef", 0.0), ("clip_range", 0.2))
    #: OmniSafe's PPOLag multiplier (Adam, init 0.001) with a larger step: this budget has
    #: ~total_timesteps / 1024 multiplier updates, OmniSafe's default run 500
    lagrange: tuple[tuple[str, Any], ...] = (("lr", 0.1), ("init", 0.001),
                                             ("optimizer", "adam"))
    filter_kwargs: tuple[tuple[str, Any], ...] = (("T_ini", 20), ("N", 10))
    tie_break: float = 0.5
    workers: int = 2
    quick: bool = False

    def __post_init__(self) -> None:
        for name in ("total_timesteps", "eval_episodes", "max_episode_steps", "n_envs",
                     "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"StudyConfig.{name} must be an int >= 1, got {v!r}")
        for name in ("env_ids", "noise", "seeds", "arms"):
            if not getattr(self, name):
                raise ValueError(f"StudyConfig.{name} is empty: the study would have no cells")
        bad = [a for a in self.arms if a not in ARMS]
        if bad:
            raise ValueError(f"unknown arms {bad}; the arms are {list(ARMS)}")
        import gymnasium as gym

        unknown = [e for e in self.env_ids if e not in gym.registry]
        if unknown:
            raise ValueError(f"unknown env ids {unknown}; registered: "
                             f"{sorted(k for k in gym.registry if k.startswith('SafeDeePC'))}")

    @property
    def cost_limit(self) -> float:
        """The scaled Safety-Gymnasium limit of the ``ppolag`` arm."""
        return scaled_cost_limit(self.max_episode_steps)


@dataclass(frozen=True)
class StudyCell:
    """One arm on one env, noise setting and seed."""

    arm: str
    env_id: str
    noisy: bool
    seed: int
    cfg: StudyConfig = field(default_factory=StudyConfig, compare=False)


def default_study() -> StudyConfig:
    """The study of ``docs/results/ppo_comparison.md`` (its commands are in that file)."""
    return StudyConfig()


def quick_study() -> StudyConfig:
    """A smoke run for the test suite: 1 seed, 512 steps, 2 short evaluation episodes."""
    return StudyConfig(seeds=(0,), noise=(False,), total_timesteps=512, eval_episodes=2,
                       max_episode_steps=40, n_envs=2,
                       ppo=(("n_steps", 128), ("batch_size", 64), ("n_epochs", 1)),
                       workers=1, quick=True)


def study_cells(cfg: StudyConfig) -> list[StudyCell]:
    """Every (arm, env, noise, seed) cell of ``cfg``, trained arms first (longest first)."""
    for a in cfg.arms:
        if a not in ARMS:
            raise ValueError(f"unknown arm {a!r}; the arms are {ARMS}")
    order = [a for a in ("ppo_shield", "ppolag_shield", "ppo", "ppolag_0", "ppolag", "deepc",
                         "greedy") if a in cfg.arms]
    return [StudyCell(a, e, n, s, cfg) for a in order for e in cfg.env_ids
            for n in cfg.noise for s in cfg.seeds]


def _times(t: list[float]) -> dict[str, float]:
    if not t:
        return {}
    a = np.asarray(t) * 1e3
    return {"mean_ms": float(a.mean()), "p95_ms": float(np.percentile(a, 95)),
            "median_ms": float(np.median(a)), "max_ms": float(a.max()), "n": int(a.size)}


def run_cell(cell: StudyCell) -> dict[str, Any]:
    """The task: train and evaluate one cell; never raises (a failure is an ``error`` entry)."""
    head = {"arm": cell.arm, "env_id": cell.env_id, "noisy": cell.noisy, "seed": cell.seed}
    try:
        return {**head, **_run(cell)}
    except Exception as e:  # noqa: BLE001 - one failed cell must not lose the others
        return {**head, "error": f"{type(e).__name__}: {e}"[:500], "eval": {}}


def _run(cell: StudyCell) -> dict[str, Any]:
    import warnings

    import torch

    torch.set_num_threads(1)
    limit_blas_threads(1)
    warnings.simplefilter("ignore", RuntimeWarning)  # fallbacks are counted, not printed
    cfg, t0 = cell.cfg, time.perf_counter()
    fk = dict(cfg.filter_kwargs)

    def env(shield: bool, tie_break: float = 0.0, k: int = 0, mode: str = "goal") -> Any:
        return make_study_env(cell.env_id, noisy=cell.noisy, shield=shield,
                              seed=cell.seed + 100 * k, max_episode_steps=cfg.max_episode_steps,
                              filter_kwargs=fk, tie_break=tie_break, tie_mode=mode)

    tb = cfg.tie_break
    if cell.arm == "greedy":
        out: dict[str, Any] = {"eval": {}, "times": {}}
        for name, w, mode in (("greedy_shield", 0.0, "goal"), ("greedy_shield_tb", tb, "goal"),
                              ("greedy_shield_tangent", tb, "tangent")):
            e = env(True, w, mode=mode)
            eps, ft = evaluate(e, lambda obs, info, e=e: greedy_action(e, obs),
                               cfg.eval_episodes, cell.seed)
            out["eval"][name], out["times"][name] = eps, _times(ft)
        out["wall_s"] = time.perf_counter() - t0
        return out

    if cell.arm == "deepc":
        eps, times, extra = evaluate_tracker(env(False), cfg.eval_episodes, cell.seed)
        return {"eval": {"deepc": eps}, "times": {"deepc": _times(times)}, **extra,
                "wall_s": time.perf_counter() - t0}
    shield = cell.arm.endswith("_shield")
    limit = {"ppolag_0": 0.0, "ppolag_shield": 0.0, "ppolag": cfg.cost_limit}.get(cell.arm)
    model, out = train_agent([env(shield, k=k) for k in range(cfg.n_envs)], seed=cell.seed,
                             total_timesteps=cfg.total_timesteps, ppo_kwargs=dict(cfg.ppo),
                             cost_limit=limit, lagrange_kwargs=dict(cfg.lagrange))
    out["times"] = {f"{cell.arm} (train)": _times(out.pop("train_filter_times"))}
    out["cost_limit"] = limit

    act = deterministic_actor(model)

    evals = [(cell.arm, shield, 0.0, "goal")]
    if cell.arm == "ppo":
        evals += [("ppo_eval_shield", True, 0.0, "goal"), ("ppo_eval_shield_tb", True, tb, "goal"),
                  ("ppo_eval_shield_tangent", True, tb, "tangent")]
    elif cell.arm == "ppo_shield":
        evals += [("ppo_shield_tb", True, tb, "goal"), ("ppo_shield_tangent", True, tb, "tangent")]
    out["eval"] = {}
    for name, sh, w, mode in evals:
        eps, ft = evaluate(env(sh, w, mode=mode), act, cfg.eval_episodes, cell.seed)
        out["eval"][name] = eps
        if ft:
            out["times"][name] = _times(ft)
    out["wall_s"] = time.perf_counter() - t0
    return out


def _record_cell(cell: StudyCell, partial: str | None = None) -> dict[str, Any]:
    """The sweep's task: :func:`run_cell`, one log line and, with ``partial``, one JSON line.

    The line is appended by the worker that ran the cell, under an exclusive lock (workers
    finish at the same time), so the file records every finished cell even if the study stops
    before the end (on a Ray cluster ``partial`` must be on a file system the workers share).
    """
    r = run_cell(cell)
    status = r.get("error") or f"{r.get('wall_s', 0.0):.0f} s"
    _log.info("[study] %s %s noisy=%s seed %s: %s", r["arm"], r["env_id"], r["noisy"],
              r["seed"], status)
    if partial:
        line = json.dumps(r, default=float) + "\n"
        with open(partial, "a") as fh:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_EX)  # released when the file closes
            fh.write(line)
    return r


def _cell_key(r: Any) -> tuple[str, str, bool, int]:
    if isinstance(r, StudyCell):
        return r.arm, r.env_id, bool(r.noisy), int(r.seed)
    return str(r["arm"]), str(r["env_id"]), bool(r["noisy"]), int(r["seed"])


def finished_cells(partial: str) -> list[dict[str, Any]]:
    """The cells a ``partial`` file records as finished without an error (last record wins).

    A missing file has none; a line that is not JSON (a run stopped while writing it) is skipped.
    """
    try:
        with open(partial) as fh:
            lines = fh.read().splitlines()
    except FileNotFoundError:
        return []
    done: dict[tuple[str, str, bool, int], dict[str, Any]] = {}
    for line in lines:
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(r, dict) and "arm" in r and "error" not in r:
            done[_cell_key(r)] = r
    return list(done.values())


def code_commit() -> dict[str, Any]:
    """``{"commit": sha, "dirty": bool}`` of the git checkout the package runs from.

    ``dirty``: the checkout has uncommitted changes to tracked files. Both ``None`` when the
    package does not run from a git checkout (e.g. an installed wheel) or git is missing.
    """
    root = Path(__file__).resolve().parents[2]

    def git(*a: str) -> str:
        return subprocess.run(["git", "-C", str(root), *a], capture_output=True, text=True,
                              timeout=30, check=True).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return {"commit": None, "dirty": None}
        return {"commit": git("rev-parse", "HEAD"),
                "dirty": bool(git("status", "--porcelain", "--untracked-files=no"))}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


def run_study(cfg: StudyConfig, cells: list[StudyCell] | None = None,
              partial: str | None = None, resume: bool = False, *, backend: str = "auto",
              address: str | None = None, progress: bool = False) -> dict[str, Any]:
    """Run every cell (``study_cells(cfg)`` by default); returns a JSON-safe result dict.

    The cells run through :func:`~safe_deepc_gym.experiments.sweep.run_sweep` on ``backend``
    (``address``: a Ray cluster) with ``cfg.workers`` workers; ``progress`` shows its bar.
    ``partial``: a file that gets one JSON line per finished cell (a record of a long run).
    ``resume``: reuse the cells ``partial`` already records (:func:`finished_cells`) and run
    only the others, so that a study stopped part-way goes on where it stopped. The caller
    keeps the settings of the first run (the records do not repeat them).

    Returns ``{"config", "cells", "wall_s", "commit", "dirty"}`` (:func:`code_commit` as the
    run starts; cells reused with ``resume`` ran at the first run's commit, not recorded).
    """
    cells = study_cells(cfg) if cells is None else cells
    if resume and not partial:
        raise ValueError("resume=True needs the partial file of the first run (partial=...)")
    wanted = {_cell_key(c) for c in cells}
    reused = ([r for r in finished_cells(partial) if _cell_key(r) in wanted]
              if resume and partial else [])
    have = {_cell_key(r) for r in reused}
    todo = [c for c in cells if _cell_key(c) not in have]
    if reused:
        _log.info("[study] resuming: %d of %d cells recorded in %s", len(reused), len(cells),
                  partial)
    commit = code_commit()  # the code as the run starts (an edit during a long run is not it)
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    if todo:
        sweep = run_sweep(bind(_record_cell, partial=partial), todo, backend=backend,
                          address=address, num_cpus=cfg.workers, progress=progress)
        for c, row in zip(todo, sweep.rows, strict=True):
            if row["error"] is None:
                results.append(row["result"])
            else:  # a worker that died (run_cell itself never raises)
                results.append({"arm": c.arm, "env_id": c.env_id, "noisy": c.noisy,
                                "seed": c.seed, "eval": {},
                                "error": f"{row['error']['type']}: {row['error']['message']}"})
    order = {k: i for i, k in enumerate(_cell_key(c) for c in cells)}
    results = sorted(reused + results, key=lambda r: order[_cell_key(r)])
    conf = asdict(cfg)
    conf["cost_limit"] = cfg.cost_limit
    wall = time.perf_counter() - t0 + sum(float(r.get("wall_s", 0.0)) for r in reused)
    return {"config": conf, "cells": results, "wall_s": wall, **commit}


def replace_config(cfg: StudyConfig, **changes: Any) -> StudyConfig:
    """``dataclasses.replace`` for the command line (tuples kept as tuples)."""
    return replace(cfg, **changes)
