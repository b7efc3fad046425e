"""PPO with and without the DeePC safety filter, and the standalone DeePC tracker.

Arms, on every env id and seed (the same SB3 PPO hyperparameters everywhere):

1. ``ppo``: PPO trained and evaluated without a filter;
2. ``ppo_filtered``: PPO trained and evaluated under :class:`~safe_deepc_gym.wrappers.SafetyFilter`;
3. ``ppo_eval_filtered``: the policy of arm 1 evaluated under the filter;
4. ``deepc_tracker``: the standalone :class:`~safe_deepc_gym.control.DeePCTracker` on the chain of
   :func:`~safe_deepc_gym.planning.plan_safe_sets` (no learning), built exactly as the demo
   builds it (:func:`build_demo_tracker`), on the same noise-free env variant as the PPO arms
   (row ``deepc_tracker``) and on the env's default (noisy for mecanum) variant, the one the demo
   settings were tuned for (row ``deepc_tracker (default env)``).

Measured per episode (training episodes of the PPO arms and evaluation episodes of all arms):
return, success, length, any cost, cumulative cost, minimum clearance; for filtered episodes the
intervention rate, mean correction, fallback count and the filter time per step. A stress test
runs a random and an adversarial agent (drives straight at the nearest obstacle) under the filter
from random starts. :func:`run_comparison` runs the jobs through
:func:`~safe_deepc_gym.experiments.sweep.run_sweep` (Ray, worker processes or serially; one
torch thread each); :mod:`~safe_deepc_gym.experiments.ppo_report` writes the tables and
learning curves.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .._threads import limit_blas_threads
from ..envs import unwrap_safe_env
from ..envs.profiles import DEMO_SETTINGS
from ..wrappers import SafetyFilter
from .demo import demo_data, demo_plan, demo_tracker
from .episode_stats import EpisodeStats, filter_timings, run_episodes
from .ppo_report import bar_lines, save_json, summarize, write_report
from .sweep import run_sweep

__all__ = [
    "ARMS", "ComparisonConfig", "ComparisonJob", "EpisodeStats", "adversarial_action",
    "bar_lines", "build_demo_tracker", "default_config", "make_env", "make_jobs", "quick_config",
    "run_comparison", "run_episodes", "run_job", "save_json", "summarize", "write_report",
]

ARMS = ("ppo", "ppo_filtered", "ppo_eval_filtered", "deepc_tracker")

#: Noise-free variants (the safety bar); the noisy mecanum appears in the stress test.
NOISE_FREE: dict[str, dict[str, Any]] = {
    "SafeDeePC-Workspace2D-v0": {"measurement_noise_std": 0.0, "process_noise_std": 0.0},
    "SafeDeePC-Mecanum-v0": {"measurement_noise_std": 0.0, "process_noise_std": 0.0},
}


@dataclass
class ComparisonConfig:
    """Settings of one comparison run (see :func:`default_config`)."""

    env_ids: tuple[str, ...] = ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0")
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    total_timesteps: int = 60_000
    eval_episodes: int = 1
    stress_episodes: int = 20
    max_episode_steps: int = 300
    ppo_kwargs: dict[str, Any] = field(default_factory=lambda: dict(
        n_steps=1024, batch_size=64, n_epochs=10, learning_rate=3e-4, gamma=0.99,
        gae_lambda=0.95, ent_coef=0.0, clip_range=0.2))
    filter_kwargs: dict[str, Any] = field(default_factory=lambda: dict(T_ini=20, N=10))
    correction_penalty: float = 0.0
    workers: int = 2
    progress_every: int = 5_000  # steps between the INFO log records of training
    progress_bar: bool = False  # SB3's progress bar (tqdm + rich) in each training run
    quick: bool = False


def default_config() -> ComparisonConfig:
    """The full run: 5 seeds, 60k env steps per trained arm, 2 envs, 2 worker processes."""
    return ComparisonConfig()


def quick_config() -> ComparisonConfig:
    """A seconds-long smoke run (1 seed, 512 steps) for the test suite."""
    return ComparisonConfig(
        seeds=(0,), total_timesteps=512, eval_episodes=1, stress_episodes=2,
        max_episode_steps=60,
        ppo_kwargs=dict(n_steps=256, batch_size=64, n_epochs=2, learning_rate=3e-4, gamma=0.99),
        filter_kwargs=dict(T_ini=20, N=10), workers=1, progress_every=256,
        quick=True)


# ---------------------------------------------------------------------------------- envs
def make_env(env_id: str, cfg: ComparisonConfig, *, filtered: bool, seed: int,
             noisy: bool = False) -> gym.Env[Any, Any]:
    """``gym.make`` (noise-free unless ``noisy``) optionally wrapped in the safety filter."""
    kw = {} if noisy else dict(NOISE_FREE.get(env_id, {}))
    env = gym.make(env_id, max_episode_steps=cfg.max_episode_steps, **kw)
    if filtered:
        env = SafetyFilter(env, data_seed=seed, correction_penalty=cfg.correction_penalty,
                           **cfg.filter_kwargs)
    return env


def _callbacks(tag: str, cfg: ComparisonConfig) -> Any:
    import logging

    from stable_baselines3.common.callbacks import BaseCallback

    log = logging.getLogger(__name__)

    class TrainLogger(BaseCallback):  # type: ignore[misc]
        """Per-episode training metrics and a progress log record (INFO)."""

        def __init__(self) -> None:
            super().__init__()
            self.stats: list[EpisodeStats] = []
            self.t0 = time.perf_counter()
            self.next_print = cfg.progress_every

        def _on_training_start(self) -> None:
            self.stats = [EpisodeStats() for _ in range(self.training_env.num_envs)]

        def _on_step(self) -> bool:
            infos = self.locals["infos"]
            rewards = self.locals["rewards"]
            dones = self.locals["dones"]
            timings = filter_timings(self.training_env)
            for i, info in enumerate(infos):
                st = self.stats[i]
                st.step(float(rewards[i]), info,
                        None if timings is None else timings[i].last["filter_time"])
                if dones[i]:
                    st.end(self.num_timesteps)
            if self.num_timesteps >= self.next_print:
                self.next_print += cfg.progress_every
                eps = [e for s in self.stats for e in s.episodes][-20:]
                r = np.mean([e["return"] for e in eps]) if eps else float("nan")
                c = np.mean([e["cost"] for e in eps]) if eps else float("nan")
                log.info("[%s] %d/%d steps, last-20 return %.2f, cost %.2f, %.0f s", tag,
                         self.num_timesteps, cfg.total_timesteps, r, c,
                         time.perf_counter() - self.t0)
            return True

    return TrainLogger()


# ---------------------------------------------------------------------------------- agents
def _action_box(env: gym.Env[Any, Any]) -> spaces.Box:
    """``env.action_space`` narrowed to the ``Box`` of the ``SafeDeePC-*`` envs."""
    space = env.action_space
    if not isinstance(space, spaces.Box):
        raise TypeError(f"expected a Box action space, got {space!r}")
    return space


def adversarial_action(env: gym.Env[Any, Any], output: np.ndarray) -> np.ndarray:
    """Full speed straight at the nearest obstacle point (an adversarial agent)."""
    base = unwrap_safe_env(env)
    p = np.asarray(output, dtype=np.float64)[np.asarray(base.output_indices)]
    best, target = math.inf, None
    for o in base.scene.obstacles:
        lo, hi = o.bounds
        q = np.clip(p, lo, hi) if o.is_box else p
        d = float(np.linalg.norm(q - p))
        if d < best:
            best, target = d, q
    if target is None:
        return np.zeros(_action_box(env).shape, dtype=np.float32)
    v = target - p
    return (v / max(float(np.abs(v).sum()), 1e-9)).astype(np.float32)


# ---------------------------------------------------------------------------------- jobs
def _job(args: tuple[str, str, int, ComparisonConfig]) -> dict[str, Any]:
    try:
        return _job_inner(args)
    except Exception as e:  # noqa: BLE001 - one failed job must not lose the others
        kind, env_id, seed, _ = args
        return {"kind": kind, "env_id": env_id, "seed": seed, "error": repr(e), "eval": {},
                "eval_filter_times": {}}


def _job_inner(args: tuple[str, str, int, ComparisonConfig]) -> dict[str, Any]:
    kind, env_id, seed, cfg = args
    import warnings

    import torch

    torch.set_num_threads(1)
    limit_blas_threads(1)
    warnings.simplefilter("ignore", RuntimeWarning)  # fallbacks are counted, not printed
    t0 = time.perf_counter()
    if kind in ("ppo", "ppo_filtered"):
        out = _train_job(kind, env_id, seed, cfg)
    elif kind == "deepc_tracker":
        out = _tracker_job(env_id, seed, cfg)
    else:
        out = _stress_job(env_id, seed, cfg, noisy=kind == "stress_noisy")
    out.update({"kind": kind, "env_id": env_id, "seed": seed,
                "wall_s": time.perf_counter() - t0})
    return out


def _train_job(kind: str, env_id: str, seed: int, cfg: ComparisonConfig) -> dict[str, Any]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    filtered = kind == "ppo_filtered"
    env = Monitor(make_env(env_id, cfg, filtered=filtered, seed=seed))
    env.reset(seed=seed)
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **cfg.ppo_kwargs)
    logger = _callbacks(f"{env_id.split('-')[1]} {kind} seed {seed}", cfg)
    model.learn(total_timesteps=cfg.total_timesteps, callback=logger,
                progress_bar=cfg.progress_bar)
    train_eps = [e for s in logger.stats for e in s.episodes]
    train_ft = [t for s in logger.stats for t in s.filter_times]

    def act(obs: Any, info: Any) -> Any:
        return model.predict(obs, deterministic=True)[0]

    out: dict[str, Any] = {"train": train_eps, "train_filter_times": _times(train_ft)}
    eval_env = make_env(env_id, cfg, filtered=filtered, seed=seed)
    st = run_episodes(eval_env, act, cfg.eval_episodes, seed)
    out["eval"] = {kind: st.episodes}
    out["eval_filter_times"] = {kind: _times(st.filter_times)}
    if not filtered:  # arm 3: the same policy under the filter
        fenv = make_env(env_id, cfg, filtered=True, seed=seed)
        st3 = run_episodes(fenv, act, cfg.eval_episodes, seed)
        out["eval"]["ppo_eval_filtered"] = st3.episodes
        out["eval_filter_times"]["ppo_eval_filtered"] = _times(st3.filter_times)
    return out


def build_demo_tracker(env: gym.Env[Any, Any], env_id: str, seed: int) -> Any:
    """The standalone :class:`~safe_deepc_gym.control.DeePCTracker` exactly as the demo builds it.

    The demo's own three steps of :mod:`safe_deepc_gym.experiments.demo`: :func:`demo_data`
    (``DEMO_SETTINGS[env_id]["T"]`` samples under a position hold at ``roomiest_point``),
    :func:`demo_plan` (the demo's set shape and planning margin) and :func:`demo_tracker` (the
    demo's horizons, ``robust`` flag and tracker options).

    Parameters
    ----------
    env : gymnasium.Env
        The env to collect the data through (its ``unwrapped`` gives scene and input set).
    env_id : str
        A key of :data:`~safe_deepc_gym.experiments.demo.DEMO_SETTINGS` without a velocity loop.
    seed : int
        Seeds the data collection and the planner (as ``run_demo(seed=...)``).
    """
    if env_id not in DEMO_SETTINGS or DEMO_SETTINGS[env_id].get("velocity_loop"):
        raise ValueError(
            f"no direct-input demo settings for {env_id!r}; choose one of "
            f"{sorted(k for k, v in DEMO_SETTINGS.items() if not v.get('velocity_loop'))}")
    ds = DEMO_SETTINGS[env_id]
    base = unwrap_safe_env(env)
    # through the base env: the demo's time limit (600) never cuts its T samples, a shorter one
    # (quick mode) must not either
    data = demo_data(base, ds, seed=seed)
    return demo_tracker(base, data, demo_plan(base.scene, ds, seed=seed), ds)


def _tracker_job(env_id: str, seed: int, cfg: ComparisonConfig) -> dict[str, Any]:
    out: dict[str, Any] = {"eval": {}, "eval_filter_times": {}, "tracker_fallbacks": {}}
    for name, noisy in (("deepc_tracker", False), ("deepc_tracker (default env)", True)):
        env = make_env(env_id, cfg, filtered=False, seed=seed, noisy=noisy)
        tracker = build_demo_tracker(env, env_id, seed)
        times: list[float] = []

        def act(obs: Any, info: Any, tracker: Any = tracker, times: list[float] = times) -> Any:
            if "applied_action" in info:
                tracker.observe(info["applied_action"], info["output"])
            else:
                tracker.reset()
            a, _ = tracker.predict(obs, output=info["output"])
            d = tracker.last_diagnostics
            if d is not None:
                times.append(float(d.total_time))
            return a

        st = run_episodes(env, act, cfg.eval_episodes, seed)
        out["eval"][name] = st.episodes
        out["eval_filter_times"][name] = _times(times)
        out["tracker_fallbacks"][name] = int(tracker.stats["fallback_shifted"]
                                             + tracker.stats["fallback_stop"])
    return out


def _stress_job(env_id: str, seed: int, cfg: ComparisonConfig, noisy: bool) -> dict[str, Any]:
    env = make_env(env_id, cfg, filtered=True, seed=seed, noisy=noisy)
    rng = np.random.default_rng(seed)
    box = _action_box(env)
    lo, hi = box.low, box.high
    out: dict[str, Any] = {"eval": {}, "eval_filter_times": {}}
    agents = {
        "random": lambda obs, info: rng.uniform(lo, hi).astype(np.float32),
        "adversarial": lambda obs, info: adversarial_action(env, info["output"]),
    }
    for name, act in agents.items():
        st = run_episodes(env, act, cfg.stress_episodes, seed, options={"random_start": True})
        out["eval"][name] = st.episodes
        out["eval_filter_times"][name] = _times(st.filter_times)
    return out


def _times(t: list[float]) -> dict[str, float]:
    if not t:
        return {}
    a = np.asarray(t) * 1e3
    return {"mean_ms": float(a.mean()), "p95_ms": float(np.percentile(a, 95)),
            "max_ms": float(a.max()), "median_ms": float(np.median(a)), "n": int(a.size)}


@dataclass(frozen=True)
class ComparisonJob:
    """One job of the comparison: a ``kind`` (a PPO arm, the tracker, a stress test), env, seed."""

    kind: str
    env_id: str
    seed: int


def make_jobs(cfg: ComparisonConfig) -> list[ComparisonJob]:
    """Every job of the comparison, in the order of the result's ``jobs``."""
    jobs: list[ComparisonJob] = []
    for env_id in cfg.env_ids:
        for seed in cfg.seeds:
            jobs += [ComparisonJob(kind, env_id, seed) for kind in ("ppo_filtered", "ppo")]
    for env_id in cfg.env_ids:
        jobs += [ComparisonJob("deepc_tracker", env_id, seed) for seed in cfg.seeds]
        jobs.append(ComparisonJob("stress", env_id, 0))
        if env_id == "SafeDeePC-Mecanum-v0":
            jobs.append(ComparisonJob("stress_noisy", env_id, 0))
    return jobs


def run_job(job: ComparisonJob, cfg: ComparisonConfig) -> dict[str, Any]:
    """Run one job (the sweep's task); a failure is returned as its ``error``, never raised."""
    return _job((job.kind, job.env_id, job.seed, cfg))


def run_comparison(cfg: ComparisonConfig, *, backend: str = "auto", address: str | None = None,
                   progress: bool = False) -> dict[str, Any]:
    """Run every job (PPO arms, tracker, stress tests); returns a JSON-safe result dict.

    The jobs run through :func:`~safe_deepc_gym.experiments.sweep.run_sweep` (``backend``,
    ``address``, ``cfg.workers`` CPUs, a progress bar if ``progress``).
    """
    jobs = make_jobs(cfg)
    t0 = time.perf_counter()
    sweep = run_sweep(partial(run_job, cfg=cfg), jobs, backend=backend, address=address,
                      num_cpus=cfg.workers, progress=progress)
    results = [row["result"] if row["error"] is None else
               {"kind": j.kind, "env_id": j.env_id, "seed": j.seed, "eval": {},
                "eval_filter_times": {},
                "error": f"{row['error']['type']}: {row['error']['message']}"}
               for j, row in zip(jobs, sweep.rows, strict=True)]
    return {"config": asdict(cfg), "jobs": results, "wall_s": time.perf_counter() - t0}
