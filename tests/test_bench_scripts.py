"""The benchmark scripts' helpers that touch library objects (the scripts run outside the suite)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401  (registers the ids)
from safe_deepc_gym.control import DeePCTracker

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"


def _benchlib(name: str) -> ModuleType:
    """``scripts/benchlib/<name>.py``, imported as the scripts do (``scripts/`` on the path)."""
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module(f"benchlib.{name}")


def test_bench_online_snapshots_a_tracker_that_refuses_pickling() -> None:
    # bench_online.py --predict keeps the problem each predict() call solved: a shallow copy
    # (copy.copy pickles, which a DeePCTracker refuses with a TypeError)
    predict = _benchlib("predict")
    env = gym.make("SafeDeePC-Workspace2D-v0")
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False, T=120)
    obs, info = env.reset(seed=0)
    policy.predict(obs, output=info["output"])
    view = predict._snapshot(policy)
    assert type(view) is DeePCTracker and view is not policy
    assert view.model is policy.model and view.aff is policy.aff and view.N == policy.N
    a, _ = policy.predict(obs, output=info["output"])  # the original still acts
    assert np.all(np.isfinite(a))


@pytest.mark.parametrize("module", ["report", "yardstick", "systems", "direct", "backends",
                                    "env_cases", "lockstep", "predict"])
def test_benchlib_modules_import(module: str) -> None:
    # the scripts' shared parts import without cvxpy (it is imported where a cvxpy form is built)
    assert _benchlib(module).__doc__


@pytest.mark.parametrize("script", sorted(p.stem for p in SCRIPTS.glob("bench_*.py")))
def test_bench_scripts_load(script: str) -> None:
    # every benchmark script's imports resolve (run as `python scripts/NAME.py`: scripts/ first)
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(f"_bench_{script}", SCRIPTS / f"{script}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert callable(mod.main)


def test_replay_gives_the_logged_run_its_own_first_inputs() -> None:
    # a replay of a closed loop's logged states with the same tracker settings returns the
    # inputs the loop applied: the cross-checks compare solvers on exactly these states
    systems = _benchlib("systems")
    cfg = systems.mecanum_system()
    data = systems.make_data(cfg, cfg["T"])
    tr = systems.tracker(cfg, data, True, solver="daqp", **systems.FIXED_MODEL)
    _, log = systems.closed_loop(cfg, tr, 15)
    applied = np.array([d.action for d in tr.diagnostics])
    u, ts, ok = systems.replay(systems.tracker(cfg, data, True, solver="daqp",
                                               **systems.FIXED_MODEL), log)
    assert ok.all() and len(ts) == 15
    cmp = systems.compare(u, ok, applied, np.ones(15, dtype=bool))
    assert cmp["agrees"] and cmp["n_compared"] == 15
