"""The arms of the safe-RL study: train PPO / PPO-Lagrangian (shielded or not), evaluate.

Every arm trains on, and is evaluated from, random starts (``reset(options={"random_start":
True})``: uniform in the workspace, at least ``d_min`` from every obstacle, outside the target).
Evaluation episode ``k`` of seed ``s`` resets with seed ``1000 s + k`` in every arm, so the arms
of one seed see the same starts (paired). Per episode the record of
:class:`~safe_deepc_gym.experiments.episode_stats.EpisodeStats` plus ``cost_rate`` (cost steps
per step) and, under the shield, the :class:`~.ppo_deadlock.DeadlockProbe` fields.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import gymnasium as gym
import numpy as np

from ..baselines.ppo_lagrangian import LagrangeMultiplier, ppo_lagrangian
from ..control import DeePCTracker
from ..control.from_env import env_profile, plan_env_sets, read_env
from ..envs import unwrap_safe_env
from ..wrappers import SafetyFilter
from .episode_stats import EpisodeStats, filter_time, filter_timings
from .ppo_deadlock import DeadlockProbe, GoalTieBreak

__all__ = ["RandomStarts", "deterministic_actor", "evaluate", "evaluate_tracker",
           "make_study_env", "train_agent"]

#: The noise-free variants (the safety bar of the shielded arms).
NOISE_FREE: dict[str, Any] = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}


class RandomStarts(gym.Wrapper[Any, Any, Any, Any]):
    """Every ``reset`` starts at a random free point (``options["random_start"] = True``)."""

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset with ``random_start`` added to the options."""
        opts = dict(kwargs.pop("options", None) or {})
        opts["random_start"] = True
        return self.env.reset(options=opts, **kwargs)


def make_study_env(env_id: str, *, noisy: bool, shield: bool, seed: int,
                   max_episode_steps: int, filter_kwargs: dict[str, Any],
                   tie_break: float = 0.0, tie_mode: str = "goal") -> gym.Env[Any, Any]:
    """``gym.make`` (noise-free unless ``noisy``), optionally shielded and tie-broken."""
    env = gym.make(env_id, max_episode_steps=max_episode_steps, **({} if noisy else NOISE_FREE))
    if shield:
        env = SafetyFilter(env, data_seed=seed, **filter_kwargs)
        if tie_break > 0:
            env = GoalTieBreak(env, tie_break, tie_mode)
    return env


def _recorder(stats: list[EpisodeStats]) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class TrainRecorder(BaseCallback):  # type: ignore[misc]
        """Per-episode training records (unshaped reward when the rewards are cost-shaped)."""

        def _on_training_start(self) -> None:
            stats[:] = [EpisodeStats() for _ in range(self.training_env.num_envs)]

        def _on_step(self) -> bool:
            infos, rewards, dones = self.locals["infos"], self.locals["rewards"], \
                self.locals["dones"]
            timings = filter_timings(self.training_env)
            for i, info in enumerate(infos):
                r = float(info.get("unshaped_reward", rewards[i]))
                stats[i].step(r, info, None if timings is None else
                              timings[i].last["filter_time"])
                if dones[i]:
                    stats[i].end(self.num_timesteps)
            return True

    return TrainRecorder()


def train_agent(envs: list[gym.Env[Any, Any]], *, seed: int, total_timesteps: int,
                ppo_kwargs: dict[str, Any], cost_limit: float | None,
                lagrange_kwargs: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """Train PPO (``cost_limit`` None) or PPO-Lagrangian on ``RandomStarts`` of ``envs``.

    ``envs`` are the parallel copies of one env (an SB3 ``DummyVecEnv``: one batched policy
    call per step of all copies). Returns the model and ``{"train": episode records,
    "lambda": multiplier history, "train_s": wall time, "train_filter_times": [s]}``.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    wrapped = [RandomStarts(e) for e in envs]
    stats: list[EpisodeStats] = []
    callbacks = [_recorder(stats)]
    mult = None
    fns: list[Any] = [lambda w=w: w for w in wrapped]
    if cost_limit is None:
        venv: Any = DummyVecEnv(fns)
        venv.seed(seed)
        model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **ppo_kwargs)
    else:
        mult = LagrangeMultiplier(cost_limit, **lagrange_kwargs)
        model, cb = ppo_lagrangian(fns, mult, seed=seed, **ppo_kwargs)
        callbacks.insert(0, cb)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total_timesteps, callback=callbacks)
    out = {"train": [e for s in stats for e in s.episodes],
           "lambda": [] if mult is None else mult.history,
           "train_s": time.perf_counter() - t0,
           "train_filter_times": [t for s in stats for t in s.filter_times]}
    return model, out


def deterministic_actor(model: Any) -> Any:
    """``act(obs, info)``: the policy's deterministic action, clipped to the action box.

    What ``model.predict(obs, deterministic=True)`` returns for one ``Box`` observation,
    without its per-call checks (the evaluation's per-step overhead).
    """
    import torch

    policy = model.policy
    low, high = model.action_space.low, model.action_space.high

    def act(obs: Any, info: Any) -> Any:
        with torch.no_grad():
            t = torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(1, -1)
            a = policy._predict(t, deterministic=True).cpu().numpy().reshape(low.shape)
        return np.clip(a, low, high)

    return act


def _finish(st: EpisodeStats, probe: DeadlockProbe | None, terminated: bool) -> None:
    rec = st.end()
    rec["cost_rate"] = rec["cost"] / max(rec["length"], 1)
    if probe is not None:
        probe.end(rec, terminated)


def _is_shielded(env: gym.Env[Any, Any]) -> bool:
    e: Any = env
    while isinstance(e, gym.Wrapper):
        if isinstance(e, SafetyFilter):
            return True
        e = e.env
    return False


def evaluate(env: gym.Env[Any, Any], act: Any, n: int, seed: int
             ) -> tuple[list[dict[str, Any]], list[float]]:
    """``n`` episodes of ``act(obs, info)`` from random starts; records and filter times."""
    st = EpisodeStats()
    shielded = _is_shielded(env)
    probe = DeadlockProbe(env) if shielded else None
    for ep in range(n):
        obs, info = env.reset(seed=seed * 1000 + ep, options={"random_start": True})
        st.start(info)
        if probe is not None:
            probe.start()
        term = trunc = False
        while not (term or trunc):
            obs, r, term, trunc, info = env.step(act(obs, info))
            st.step(float(r), info, filter_time(env))
            if probe is not None:
                probe.step(info)
        _finish(st, probe, bool(term))
    return st.episodes, st.filter_times


class _Stop:
    """A stand-in controller when no plan exists from a start (stop input, counted)."""

    def __init__(self, n_u: int) -> None:
        self.u = np.zeros(n_u, dtype=np.float32)

    def act(self, obs: Any, info: Any) -> Any:
        return self.u


def evaluate_tracker(env: gym.Env[Any, Any], n: int, seed: int
                     ) -> tuple[list[dict[str, Any]], list[float], dict[str, Any]]:
    """The standalone :class:`DeePCTracker` (``from_env``) from the same random starts.

    ``DeePCTracker.from_env`` collects the data, plans from the scene's start and configures
    itself once per seed; every episode then replans the safe-set chain from its random start
    (the same planner and planning margin, :func:`~safe_deepc_gym.control.from_env.
    plan_env_sets`) and tracks it with a tracker on the same data and configuration. A start
    the planner cannot connect to the target (or that violates the planning margin) is retried
    without the planning margin, else the episode runs with the stop input (counted in
    ``plan_failures``).
    """
    t0 = time.perf_counter()
    base = unwrap_safe_env(env)
    tracker0 = DeePCTracker.from_env(base, seed=seed)  # its data are never cut by a time limit
    prof = env_profile(read_env(env))
    auto = getattr(tracker0, "autoconf", {})
    margin = float(auto.get("plan_margin_m", prof.get("plan_margin", 0.0)))
    setup_s = time.perf_counter() - t0
    st = EpisodeStats()
    times: list[float] = []
    failures = 0
    for ep in range(n):
        obs, info = env.reset(seed=seed * 1000 + ep, options={"random_start": True})
        start = np.asarray(info["output"], dtype=np.float64)[np.asarray(base.output_indices)]
        plan = None
        for m in (margin, 0.0):
            try:
                scene = dataclasses.replace(base.scene, start=start)
                plan = plan_env_sets(scene, {**prof, "plan_margin": m}, seed=seed)
                break
            except Exception:  # noqa: BLE001 - a start the planner cannot use: next option
                continue
        tracker = None if plan is None else DeePCTracker(tracker0.data, plan, tracker0.config)
        failures += int(tracker is None)
        stop = _Stop(int(np.prod(base.action_space.shape or (1,))))
        st.start(info)
        term = trunc = False
        while not (term or trunc):
            if tracker is None:
                a = stop.act(obs, info)
            else:
                if "applied_action" in info:
                    tracker.observe(info["applied_action"], info["output"])
                a, _ = tracker.predict(obs, output=info["output"])
                d = tracker.last_diagnostics
                if d is not None:
                    times.append(float(d.total_time))
            obs, r, term, trunc, info = env.step(a)
            st.step(float(r), info)
        _finish(st, None, bool(term))
    return st.episodes, times, {"plan_failures": failures, "setup_s": setup_s}
