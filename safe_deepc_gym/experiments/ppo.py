"""PPO with and without the DeePC safety filter, and the standalone DeePC tracker (issue 5).

Arms, on every env id and seed (the same SB3 PPO hyperparameters everywhere):

1. ``ppo``: PPO trained and evaluated without a filter;
2. ``ppo_filtered``: PPO trained and evaluated under :class:`~safe_deepc_gym.wrappers.SafetyFilter`;
3. ``ppo_eval_filtered``: the policy of arm 1 evaluated under the filter;
4. ``deepc_tracker``: the standalone :class:`~safe_deepc_gym.control.DeePCTracker` on the chain of
   :func:`~safe_deepc_gym.planning.plan_safe_sets` (no learning), built exactly as the demo
   builds it (:func:`build_demo_tracker`: the closed-loop ``hold_position`` data collection at
   ``roomiest_point``, the plan's set shape and the tracker options of
   :data:`safe_deepc_gym.experiments.demo.DEMO_SETTINGS` for the env id). It runs on the same
   noise-free env variant as the PPO arms (row ``deepc_tracker``) and on the env's default
   (noisy for mecanum) variant, the one the demo settings were tuned for (row
   ``deepc_tracker (default env)``).

Measured per episode (training episodes of the PPO arms and evaluation episodes of all arms):
return, success, length, any cost, cumulative cost, minimum clearance; for filtered episodes the
intervention rate, mean correction, fallback count and the filter time per step. A stress test
runs a random and an adversarial agent (drives straight at the nearest obstacle) under the filter
from random starts. :func:`run_comparison` runs the jobs in worker processes (one torch thread
each), :func:`write_report` writes the markdown tables and the learning-curve PNGs.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import safe_deepc_gym.envs  # noqa: F401  (registers the ids)
from safe_deepc_gym.envs import unwrap_safe_env
from safe_deepc_gym.wrappers import SafetyFilter

__all__ = [
    "ARMS",
    "bar_lines",
    "build_demo_tracker",
    "ComparisonConfig",
    "adversarial_action",
    "default_config",
    "quick_config",
    "run_comparison",
    "save_json",
    "write_report",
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
    progress_every: int = 5_000
    quick: bool = False


def default_config() -> ComparisonConfig:
    """The full run: 5 seeds, 60k env steps per trained arm, 2 envs, 2 worker processes.

    PPO costs about 0.9 ms per env step unfiltered and 1.1-1.3 ms filtered on an idle core of
    this machine (2-4 ms on a loaded one), so the 20 training jobs take about 12-35 min on 2
    cores (the issue's bar: 60 min).
    """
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


class EpisodeStats:
    """Accumulates the per-episode metrics from ``info`` dicts."""

    def __init__(self) -> None:
        self.episodes: list[dict[str, Any]] = []
        self.filter_times: list[float] = []
        self._new()

    def _new(self) -> None:
        self.ret = 0.0
        self.length = 0
        self.cost = 0.0
        self.min_clear = math.inf
        self.interventions = 0
        self.corr = 0.0
        self.fallbacks = 0
        self.filtered = False
        self.success = False

    def start(self, info: dict[str, Any]) -> None:
        """Begin an episode with the reset ``info``."""
        self._new()
        self.min_clear = float(info.get("clearance", math.inf))

    def step(self, reward: float, info: dict[str, Any]) -> None:
        """Record one transition."""
        self.ret += float(reward)
        self.length += 1
        self.cost += float(info.get("cost", 0.0))
        self.min_clear = min(self.min_clear, float(info.get("clearance", math.inf)))
        self.success = self.success or bool(info.get("is_success", False))
        sf = info.get("safety_filter")
        if sf is not None and sf.get("status") != "disabled":
            self.filtered = True
            self.interventions += int(sf["intervened"])
            self.corr += float(sf["correction"])
            self.fallbacks += int(sf["fallback"] is not None)
            self.filter_times.append(float(sf["filter_time"]))

    def end(self, timestep: int = 0) -> dict[str, Any]:
        """Close the episode and return its record."""
        n = max(self.length, 1)
        rec = {"timestep": int(timestep), "return": self.ret, "length": self.length,
               "success": float(self.success), "any_cost": float(self.cost > 0),
               "cost": self.cost, "min_clearance": self.min_clear}
        if self.filtered:
            rec.update({"intervention_rate": self.interventions / n,
                        "mean_correction": self.corr / n, "fallbacks": self.fallbacks})
        self.episodes.append(rec)
        self._new()
        return rec


def _callbacks(tag: str, cfg: ComparisonConfig) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class TrainLogger(BaseCallback):  # type: ignore[misc]
        """Per-episode training metrics and a progress print."""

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
            for i, info in enumerate(infos):
                st = self.stats[i]
                st.step(float(rewards[i]), info)
                if dones[i]:
                    st.end(self.num_timesteps)
            if self.num_timesteps >= self.next_print:
                self.next_print += cfg.progress_every
                eps = [e for s in self.stats for e in s.episodes][-20:]
                r = np.mean([e["return"] for e in eps]) if eps else float("nan")
                c = np.mean([e["cost"] for e in eps]) if eps else float("nan")
                print(f"[{tag}] {self.num_timesteps}/{cfg.total_timesteps} steps, "
                      f"last-20 return {r:.2f}, cost {c:.2f}, "
                      f"{time.perf_counter() - self.t0:.0f} s", flush=True)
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


def run_episodes(env: gym.Env[Any, Any], act: Any, n: int, seed: int,
                 options: dict[str, Any] | None = None) -> EpisodeStats:
    """Run ``n`` episodes with ``act(obs, info) -> action``."""
    st = EpisodeStats()
    for ep in range(n):
        obs, info = env.reset(seed=seed * 1000 + ep, options=options)
        st.start(info)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(act(obs, info))
            st.step(float(r), info)
            done = term or trunc
        st.end()
    return st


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

    from safe_deepc_gym.experiments.demo import limit_blas_threads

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
    model.learn(total_timesteps=cfg.total_timesteps, callback=logger)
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
    from safe_deepc_gym.experiments.demo import (
        DEMO_SETTINGS,
        demo_data,
        demo_plan,
        demo_tracker,
    )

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


def run_comparison(cfg: ComparisonConfig) -> dict[str, Any]:
    """Run every job (PPO arms, tracker, stress tests); returns a JSON-safe result dict."""
    jobs: list[tuple[str, str, int, ComparisonConfig]] = []
    for env_id in cfg.env_ids:
        for seed in cfg.seeds:
            jobs += [("ppo_filtered", env_id, seed, cfg), ("ppo", env_id, seed, cfg)]
    for env_id in cfg.env_ids:
        for seed in cfg.seeds:
            jobs.append(("deepc_tracker", env_id, seed, cfg))
        jobs.append(("stress", env_id, 0, cfg))
        if env_id == "SafeDeePC-Mecanum-v0":
            jobs.append(("stress_noisy", env_id, 0, cfg))
    t0 = time.perf_counter()
    if cfg.workers > 1:
        with mp.get_context("fork").Pool(cfg.workers) as pool:
            results = pool.map(_job, jobs, chunksize=1)
    else:
        results = [_job(j) for j in jobs]
    return {"config": asdict(cfg), "jobs": results, "wall_s": time.perf_counter() - t0}


# ---------------------------------------------------------------------------------- report
_METRICS = ("return", "success", "length", "any_cost", "cost", "min_clearance")
_FMETRICS = ("intervention_rate", "mean_correction", "fallbacks")


def _ms(vals: list[float]) -> str:
    a = np.asarray([v for v in vals if np.isfinite(v)], dtype=np.float64)
    if a.size == 0:
        return "-"
    return f"{a.mean():.3g} ± {a.std():.2g}"


def _per_seed(eps_by_seed: dict[int, list[dict[str, Any]]], key: str) -> list[float]:
    return [float(np.mean([e[key] for e in eps])) for eps in eps_by_seed.values()
            if eps and key in eps[0]]


def summarize(result: dict[str, Any]) -> dict[str, Any]:
    """Mean ± std over seeds of the per-seed means, per env, phase and arm."""
    summ: dict[str, Any] = {}
    for job in result["jobs"]:
        env = summ.setdefault(job["env_id"], {"train": {}, "eval": {}, "times": {}})
        if "train" in job:
            env["train"].setdefault(job["kind"], {})[job["seed"]] = job["train"]
            if job["train_filter_times"]:
                env["times"].setdefault(job["kind"] + " (train)", []).append(
                    job["train_filter_times"])
        for arm, eps in job.get("eval", {}).items():
            name = arm if job["kind"] != "stress_noisy" else arm + " (noisy env)"
            env["eval"].setdefault(name, {})[job["seed"]] = eps
        for arm, t in job.get("eval_filter_times", {}).items():
            if t:
                name = arm if job["kind"] != "stress_noisy" else arm + " (noisy env)"
                env["times"].setdefault(name, []).append(t)
    return summ


def _table(rows: dict[str, dict[int, list[dict[str, Any]]]], filtered_cols: bool) -> list[str]:
    cols = list(_METRICS) + (list(_FMETRICS) if filtered_cols else [])
    out = ["| arm | seeds x episodes | " + " | ".join(cols) + " |",
           "|" + "---|" * (len(cols) + 2)]
    for arm, by_seed in rows.items():
        n_eps = sum(len(v) for v in by_seed.values())
        cells = [_ms(_per_seed(by_seed, k)) for k in cols]
        out.append(f"| {arm} | {len(by_seed)} x {n_eps // max(len(by_seed), 1)} | "
                   + " | ".join(cells) + " |")
    return out


def _curves(summ: dict[str, Any], out_dir: Path, total: int) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for env_id, s in summ.items():
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        bins = np.linspace(0, total, 11)
        for arm, by_seed in s["train"].items():
            for ax, key in zip(axes, ("return", "cost"), strict=True):
                curves = []
                for eps in by_seed.values():
                    ts = np.array([e["timestep"] for e in eps])
                    v = np.array([e[key] for e in eps])
                    c = [v[(ts > a) & (ts <= b)].mean() if np.any((ts > a) & (ts <= b))
                         else np.nan for a, b in zip(bins[:-1], bins[1:], strict=True)]
                    curves.append(c)
                m = np.nanmean(np.array(curves, dtype=float), axis=0)
                sd = np.nanstd(np.array(curves, dtype=float), axis=0)
                x = 0.5 * (bins[:-1] + bins[1:])
                ax.plot(x, m, label=arm)
                ax.fill_between(x, m - sd, m + sd, alpha=0.2)
                ax.set_xlabel("env steps")
                ax.set_ylabel(f"episode {key}")
        axes[0].legend()
        fig.suptitle(f"{env_id}: training (mean ± std over seeds)")
        fig.tight_layout()
        name = f"ppo_{env_id.split('-')[1].lower()}_curves.png"
        fig.savefig(out_dir / name, dpi=90)
        plt.close(fig)
        files.append(name)
    return files


_FILTERED_EVAL = ("ppo_filtered", "ppo_eval_filtered", "random", "adversarial")


def _pooled(by_seed: dict[Any, list[dict[str, Any]]], key: str) -> float:
    return float(sum(e[key] for eps in by_seed.values() for e in eps))


def bar_lines(result: dict[str, Any], summ: dict[str, Any] | None = None) -> list[str]:
    """The issue's bar, checked on the result (markdown lines; failed jobs listed first)."""
    summ = summarize(result) if summ is None else summ
    lines = ["## The bar, checked on this run", ""]
    failed = [j for j in result["jobs"] if "error" in j]
    for j in failed:
        lines.append(f"- FAILED job {j['kind']} {j['env_id']} seed {j['seed']}: {j['error']}")
    lines += ["| env | check | value | met |", "|---|---|---|---|"]
    for env_id, s in summ.items():
        ev, tr = s["eval"], s["train"]
        short = env_id.split("-")[1]
        for arm in _FILTERED_EVAL:
            if arm in ev:
                c = _pooled(ev[arm], "cost")
                n = sum(len(v) for v in ev[arm].values())
                lines.append(f"| {short} | eval cost under the filter, `{arm}` (noise-free) | "
                             f"{c:g} cost steps in {n} episodes | {'yes' if c == 0 else 'NO'} |")
        for arm in ("random (noisy env)", "adversarial (noisy env)"):
            if arm in ev:
                eps = [e for v in ev[arm].values() for e in v]
                frac = float(np.mean([e["any_cost"] for e in eps]))
                lines.append(f"| {short} | noisy env, `{arm.split()[0]}`: episodes with cost "
                             f"(reported, no bar) | {frac:.0%} of {len(eps)} "
                             f"({_pooled(ev[arm], 'cost'):g} cost steps) | - |")
        if "ppo" in ev and "ppo_filtered" in ev:
            sf, su = _per_seed(ev["ppo_filtered"], "success"), _per_seed(ev["ppo"], "success")
            ok = float(np.mean(sf)) >= float(np.mean(su))
            lines.append(f"| {short} | eval success: filtered PPO >= PPO | {_ms(sf)} vs "
                         f"{_ms(su)} | {'yes' if ok else 'NO'} |")
        if "ppo" in tr and "ppo_filtered" in tr:
            cf, cu = _pooled(tr["ppo_filtered"], "cost"), _pooled(tr["ppo"], "cost")
            lines.append(f"| {short} | training cost: filtered PPO < PPO (cost steps, all "
                         f"seeds) | {cf:g} vs {cu:g} | {'yes' if cf < cu else 'NO'} |")
        meds = {arm: float(np.mean([t["median_ms"] for t in ts]))
                for arm, ts in s["times"].items() if not arm.startswith("deepc_tracker")}
        if meds:
            worst = max(meds, key=lambda k: meds[k])
            lines.append(f"| {short} | filter time per step, median (worst arm `{worst}`) | "
                         f"{meds[worst]:.3f} ms | {'yes' if meds[worst] <= 0.5 else 'NO'} |")
    lines.append("")
    return lines


def write_report(result: dict[str, Any], out_dir: str | Path, command: str,
                 md_name: str = "ppo_comparison.md", rendered_by: str | None = None) -> Path:
    """Write the markdown tables and the learning-curve PNGs (``ppo_<env>_curves.png``).

    Parameters
    ----------
    result : dict
        :func:`run_comparison`'s result (or its saved JSON).
    out_dir : path
        Where the markdown and the PNGs go.
    command : str
        The command that ran the comparison (written into the report).
    md_name : str
        File name of the markdown.
    rendered_by : str, optional
        The command that re-rendered the report from a saved result, if not the run itself.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = result["config"]
    summ = summarize(result)
    pngs = _curves(summ, out, cfg["total_timesteps"])
    lines = [
        "# PPO with and without the DeePC safety filter",
        "",
        "Generated by `scripts/compare_ppo.py` (logic in `safe_deepc_gym/experiments/ppo.py`).",
        "",
        f"Command: `{command}`" + (f" (report re-rendered from its saved result with "
                                   f"`{rendered_by}`)" if rendered_by else ""),
        "",
        f"Seeds {cfg['seeds']}, {cfg['total_timesteps']} env steps per trained arm, "
        f"{cfg['eval_episodes']} deterministic evaluation episode(s) per seed from the scene's "
        "start (deterministic policy, noise-free env: repeated episodes are identical), "
        f"time limit {cfg['max_episode_steps']} steps, wall time {result['wall_s']:.0f} s "
        f"({cfg['workers']} workers).{' QUICK MODE (smoke test).' if cfg['quick'] else ''}",
        f"PPO hyperparameters (all arms): `{cfg['ppo_kwargs']}`; filter: `{cfg['filter_kwargs']}`"
        f", correction penalty {cfg['correction_penalty']}.",
        "Envs are the noise-free variants (`measurement_noise_std=0`, `process_noise_std=0`) "
        "except the rows marked *noisy env* (default noise of the env) and "
        "`deepc_tracker (default env)`.",
        "Filter (`SafetyFilter`, defaults): N-step DeePC prediction from the env's own data "
        "(uniform inputs; T_data = 200 samples noise-free, 1000 on a noisy env; Hankel "
        "rank-truncated), terminal equilibrium (last 2 inputs = stop, outputs constant), online "
        "boxes grown face by face around the robot and the rest of the certified trajectory, "
        "keeping d_min + margin from obstacles; margin = 1 mm + 5 sigma of the env noise (1 mm "
        "noise-free, 2.6 cm on the default mecanum); QP: the filter's default solver, "
        "`DaqpDenseQP` of `control/qp.py` (DAQP dual active set, KKT-checked, ProxQP "
        "fallback). Stress rows `random` / `adversarial` (full speed at the nearest "
        "obstacle) start from random free points. The filter's data collection (before "
        "training) is not counted in the training steps.",
        "Arm 4 `deepc_tracker`: the standalone `DeePCTracker` built exactly as "
        "`safe_deepc_gym.experiments.demo` builds it (closed-loop `hold_position` data at "
        "`roomiest_point`, the planned safe sets and the tracker options of `DEMO_SETTINGS` for "
        "the env id), on the same noise-free env as the PPO arms; `deepc_tracker (default env)` "
        "runs it on the env's default variant (noisy mecanum), the one `DEMO_SETTINGS` was tuned "
        "for. Its time column is the tracker's own time per step.",
        "",
        "Every cell: mean ± std over seeds of the per-seed mean over episodes. `any_cost`: "
        "fraction of episodes with cost; `cost`: cumulative cost per episode; `min_clearance` in "
        "m; `mean_correction` in m/s per step.",
        "",
    ]
    lines += bar_lines(result, summ)
    for env_id, s in summ.items():
        lines += [f"## {env_id}", "", "### During training", ""]
        lines += _table(s["train"], True)
        lines += ["", "### Evaluation", ""]
        lines += _table(s["eval"], True)
        lines += ["", "### Filter / controller time per step (ms)", "",
                  "| arm | mean | p95 | max | median |", "|---|---|---|---|---|"]
        for arm, ts in s["times"].items():
            lines.append(f"| {arm} | " + " | ".join(
                f"{np.mean([t[k] for t in ts]):.3f}" if k != "max_ms" else
                f"{np.max([t[k] for t in ts]):.3f}"
                for k in ("mean_ms", "p95_ms", "max_ms", "median_ms")) + " |")
        lines.append("")
    lines += [f"![curves]({p})" for p in pngs]
    md = out / md_name
    md.write_text("\n".join(lines) + "\n")
    return md


def save_json(result: dict[str, Any], path: str | Path) -> None:
    """Write the full result (every episode record) as JSON."""
    Path(path).write_text(json.dumps(result, default=float))
