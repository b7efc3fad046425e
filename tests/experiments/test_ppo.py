"""End-to-end smoke test of the PPO comparison (quick mode) and a marked longer run."""

from __future__ import annotations

import importlib.util
import time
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
    t0 = time.perf_counter()
    assert _script().main(["--quick", "--out", str(tmp_path)]) == 0
    assert time.perf_counter() - t0 < 60
    md = (tmp_path / "ppo_comparison.md").read_text()
    assert "python scripts/compare_ppo.py --quick" in md
    for arm in ("ppo", "ppo_filtered", "ppo_eval_filtered", "deepc_tracker", "adversarial"):
        assert f"| {arm} |" in md
    assert (tmp_path / "ppo_mecanum_curves.png").exists()
    assert (tmp_path / "ppo_workspace2d_curves.png").exists()


@pytest.mark.expensive
def test_filtered_training_has_no_cost(tmp_path: Path) -> None:
    from dataclasses import replace

    from safe_deepc_gym.experiments.ppo import _job, quick_config

    cfg = replace(quick_config(), total_timesteps=4096, eval_episodes=1)
    out = _job(("ppo_filtered", "SafeDeePC-Workspace2D-v0", 0, cfg))
    assert sum(e["cost"] for e in out["train"]) == 0.0
    assert sum(e["cost"] for e in out["eval"]["ppo_filtered"]) == 0.0
