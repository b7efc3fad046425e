"""Two agents the safety experiments share: the adversarial agent and the demo's tracker.

:func:`adversarial_action` drives full speed straight at the nearest obstacle point (the
safety filter's stress agent in the tests, the Monte Carlo, ``scripts/bench_filter.py`` and
``scripts/record_behaviour.py``); :func:`build_demo_tracker` builds the standalone
:class:`~safe_deepc_gym.control.DeePCTracker` exactly as the demo does (the behaviour record).

The safe-RL study (PPO, PPO-Lagrangian, the shield, the standalone DeePC) that
``scripts/compare_ppo.py`` runs is :mod:`~safe_deepc_gym.experiments.ppo_study`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..envs import unwrap_safe_env
from ..envs.profiles import DEMO_SETTINGS
from .demo import demo_data, demo_plan, demo_tracker

__all__ = ["adversarial_action", "build_demo_tracker"]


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
