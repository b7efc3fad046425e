"""The Monte Carlo script: the quick grid's JSON and Markdown, exceptions counted, not raised."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import pytest

from safe_deepc_gym.experiments.monte_carlo import (
    MonteCarloConfig,
    make_tasks,
    quick_config,
    run_monte_carlo,
    write_outputs,
)
from safe_deepc_gym.experiments.monte_carlo_runs import run_task

ROOT = Path(__file__).resolve().parents[2]
RUN_KEYS = {"run_id", "arm", "env", "noise", "scene", "seed", "agent", "start", "exception"}
OK_KEYS = {"steps", "success", "violation_steps", "cost_steps", "min_clearance_minus_d_min",
           "interventions", "fallback_steps", "timing"}
CELL_KEYS = {"cell", "arm", "env", "noise", "runs", "successes", "success_rate", "steps",
             "violation_steps", "violation_runs", "cost_steps", "min_clearance_minus_d_min",
             "interventions", "fallback_steps", "fallback_rate", "exceptions",
             "exception_messages", "timing"}


@pytest.fixture(scope="module")
def quick_result(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    # one deliberately failing shield episode: it must be counted, not raised
    cfg = dataclasses.replace(quick_config(), inject_failure="shield/*/named/0/goal/random/*")
    res = run_monte_carlo(cfg)
    out = tmp_path_factory.mktemp("mc")
    write_outputs(res, out, "python scripts/monte_carlo.py --quick")
    return res, out


def test_quick_grid_structure(quick_result: tuple[dict, Path]) -> None:
    res, out = quick_result
    tasks = make_tasks(quick_config())
    assert len(tasks) == 4  # 2 arms x 1 env x 1 noise x 2 scenes x 1 seed
    assert res["n_runs"] == len(res["runs"]) == 2 + 2 * 6
    ids = [r["run_id"] for r in res["runs"]]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    for r in res["runs"]:
        assert RUN_KEYS <= set(r)
        if r["exception"] is None:
            assert OK_KEYS <= set(r)
            assert r["violation_steps"] >= 0 and r["steps"] >= 1
    assert {c["cell"] for c in res["cells"]} == {"policy/workspace2d/0", "shield/workspace2d/0"}
    for c in res["cells"]:
        assert CELL_KEYS <= set(c)
    data = json.loads((out / "monte_carlo.json").read_text())
    assert data["command"] == "python scripts/monte_carlo.py --quick"
    assert data["n_runs"] == res["n_runs"]
    md = (out / "monte_carlo.md").read_text()
    assert "python scripts/monte_carlo.py --quick" in md
    assert "## Bar (safe by default" in md and "| shield | workspace2d | 0 |" in md


def test_injected_failure_is_counted(quick_result: tuple[dict, Path]) -> None:
    res, _ = quick_result
    failed = [r for r in res["runs"] if r["exception"] is not None]
    injected = [r for r in failed if "injected failure" in r["exception"]]
    assert [r["run_id"] for r in injected] == ["shield/workspace2d/0/named/0/goal/random/0"]
    shield = next(c for c in res["cells"] if c["arm"] == "shield")
    assert shield["exceptions"] >= 1
    assert any("injected failure" in m for m in shield["exception_messages"])


def test_run_task_never_raises() -> None:
    # a scene that cannot be made: every run of the task is an exception, nothing escapes
    task = {"arm": "policy", "env": "workspace2d", "noise": 0.0, "scene": "random_x",
            "seed": 0, "run_ids": ["policy/workspace2d/0/random_x/0/policy/start/0"],
            "max_steps": 5, "inject_failure": None}
    out = run_task(task)
    assert len(out["runs"]) == 1 and "ValueError" in out["runs"][0]["exception"]


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="unknown arms"):
        MonteCarloConfig(arms=("ppo",))
    with pytest.raises(ValueError, match="unknown envs"):
        MonteCarloConfig(envs=("cartpole",))
    with pytest.raises(ValueError, match="shield_episodes"):
        MonteCarloConfig(shield_episodes=0)


def test_script_parses_and_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import monte_carlo as script  # type: ignore[import-not-found]
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    calls = {}

    def fake_run(cfg: MonteCarloConfig, progress: bool = False, **kw: object) -> dict:
        calls["cfg"], calls["kw"] = cfg, kw
        return {"config": {}, "n_runs": 0, "cells": [], "runs": [],
                "timing": {"wall_s": 0.0, "workers": cfg.workers}}

    import safe_deepc_gym.experiments.monte_carlo as mc

    monkeypatch.setattr(mc, "run_monte_carlo", fake_run)
    assert script.main(["--arms", "shield", "--envs", "mecanum", "--runs-per-cell", "3",
                        "--backend", "serial", "--out", str(tmp_path)]) == 0
    cfg = calls["cfg"]
    assert cfg.arms == ("shield",) and cfg.envs == ("mecanum",) and cfg.shield_episodes == 3
    assert calls["kw"] == {"backend": "serial", "address": None, "scenes": None}
    assert (tmp_path / "monte_carlo.md").exists()


def test_every_env_key_has_an_episode_cap() -> None:
    """The quadcopter keys and the ``-moving`` / ``-body`` variants resolve their step caps."""
    from safe_deepc_gym.experiments.monte_carlo_runs import ENVS

    for arm in ("policy", "shield"):
        cfg = MonteCarloConfig(arms=(arm,), envs=tuple(ENVS), n_random_scenes=0)
        caps = {t["env"]: t["max_steps"] for t in make_tasks(cfg)}
        assert set(caps) == set(ENVS)
        assert caps["quadcopter-linear"] == (3000 if arm == "policy" else 400)
        assert all(c > 0 for c in caps.values())


@pytest.mark.parametrize("normalize_actions", [True, False])
def test_quadcopter_agents_act_in_the_env_action_units(normalize_actions):
    """The shield's goal-seeking agent flies its PD thrusts as the env's actions."""
    import gymnasium as gym
    import numpy as np

    from safe_deepc_gym.data.hold import QuadAttitudeLoop
    from safe_deepc_gym.experiments.monte_carlo_runs import agent_action

    env = gym.make("SafeDeePC-Quadcopter-v0", normalize_actions=normalize_actions)
    _, info = env.reset(seed=0)
    base = env.unwrapped
    loop = QuadAttitudeLoop(base.robot.params)
    a = agent_action("goal", env, np.random.default_rng(0), info, loop)
    assert env.action_space.contains(a)
    v = base.scene.target.center - info["output"][:3]
    thrust = loop.thrust_at(info["output"], 0.5 * (v / np.abs(v).sum()) / np.linalg.norm(
        v / np.abs(v).sum()))
    np.testing.assert_allclose(base.thrust_from_action(a), thrust, atol=1e-6)
    assert 0.5 < thrust.min() and thrust.max() < 2.0  # around hover (1.226 N)
