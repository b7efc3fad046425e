"""End-to-end smoke test of the PPO comparison (quick mode) and a marked longer run."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("compare_ppo", ROOT / "scripts" /
                                                  "compare_ppo.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_compare_ppo_quick(tmp_path: Path) -> None:
    # small enough for the suite (timing belongs to benchmarks, not to assertions here)
    assert _script().main(["--quick", "--out", str(tmp_path)]) == 0
    md = (tmp_path / "ppo_comparison.md").read_text()
    assert "python scripts/compare_ppo.py --quick" in md
    for arm in ("ppo", "ppo_filtered", "ppo_eval_filtered", "deepc_tracker", "adversarial"):
        assert f"| {arm} |" in md
    assert (tmp_path / "ppo_mecanum_curves.png").exists()
    assert (tmp_path / "ppo_workspace2d_curves.png").exists()


@pytest.mark.expensive
@pytest.mark.parametrize("env_id", ["SafeDeePC-Workspace2D-v0", "SafeDeePC-Mecanum-v0"])
def test_filtered_training_has_no_cost(tmp_path: Path, env_id: str) -> None:
    from dataclasses import replace

    from safe_deepc_gym.experiments.ppo import _job, quick_config

    cfg = replace(quick_config(), total_timesteps=4096, eval_episodes=1)
    out = _job(("ppo_filtered", env_id, 0, cfg))
    assert "error" not in out, out.get("error")
    assert sum(e["cost"] for e in out["train"]) == 0.0
    assert sum(e["cost"] for e in out["eval"]["ppo_filtered"]) == 0.0


@pytest.mark.expensive
def test_tracker_arm_is_the_demo_tracker() -> None:
    from dataclasses import replace

    from safe_deepc_gym.experiments.ppo import _job, quick_config

    cfg = replace(quick_config(), max_episode_steps=300)
    out = _job(("deepc_tracker", "SafeDeePC-Workspace2D-v0", 0, cfg))
    assert "error" not in out, out.get("error")
    for arm in ("deepc_tracker", "deepc_tracker (default env)"):
        (ep,) = out["eval"][arm]
        assert ep["success"] == 1.0 and ep["cost"] == 0.0  # the demo reaches it in 83 steps
        t = out["eval_filter_times"][arm]
        assert 0.0 < t["median_ms"] <= t["p95_ms"] <= t["max_ms"] < float("inf")
