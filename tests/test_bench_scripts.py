"""The benchmark scripts' helpers that touch library objects (the scripts run outside the suite)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import gymnasium as gym
import numpy as np

import safe_deepc_gym  # noqa: F401  (registers the ids)
from safe_deepc_gym.control import DeePCTracker

ROOT = Path(__file__).resolve().parents[1]


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_bench_online_snapshots_a_tracker_that_refuses_pickling() -> None:
    # bench_online.py --predict keeps the problem each predict() call solved: a shallow copy
    # (copy.copy pickles, which a DeePCTracker refuses with a TypeError)
    bench = _script("bench_online")
    env = gym.make("SafeDeePC-Workspace2D-v0")
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False, T=120)
    obs, info = env.reset(seed=0)
    policy.predict(obs, output=info["output"])
    view = bench._snapshot(policy)
    assert type(view) is DeePCTracker and view is not policy
    assert view.model is policy.model and view.aff is policy.aff and view.N == policy.N
    a, _ = policy.predict(obs, output=info["output"])  # the original still acts
    assert np.all(np.isfinite(a))
