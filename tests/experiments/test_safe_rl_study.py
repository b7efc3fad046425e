"""The safe-RL study (PPO, PPO-Lagrangian, the shield): cells, statistics, resume, commit.

Its command line, ``scripts/compare_ppo.py``, is tested in ``test_ppo.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_quick_ppo_cell_is_evaluated_with_and_without_the_shield() -> None:
    from dataclasses import replace

    from safe_deepc_gym.experiments.ppo_study import StudyCell, quick_study, run_cell

    cfg = replace(quick_study(), total_timesteps=256, eval_episodes=1, max_episode_steps=30)
    out = run_cell(StudyCell("ppo", "SafeDeePC-Workspace2D-v0", False, 0, cfg))
    assert "error" not in out, out.get("error")
    assert set(out["eval"]) == {"ppo", "ppo_eval_shield", "ppo_eval_shield_tb",
                                "ppo_eval_shield_tangent"}
    assert len(out["train"]) >= 256 // 30 and out["train_s"] > 0
    for arm in ("ppo_eval_shield", "ppo_eval_shield_tb", "ppo_eval_shield_tangent"):
        (ep,) = out["eval"][arm]
        assert ep["cost"] == 0.0 and "deadlock" in ep and "intervention_rate" in ep
    assert "deadlock" not in out["eval"]["ppo"][0]


def test_study_cells_are_frozen_and_ordered() -> None:
    import dataclasses

    from safe_deepc_gym.experiments.ppo_study import StudyConfig, study_cells

    cfg = StudyConfig(seeds=(0, 1), noise=(False,), env_ids=("SafeDeePC-Mecanum-v0",))
    cells = study_cells(cfg)
    assert len(cells) == 7 * 2 and cells[0].arm == "ppo_shield" and cells[-1].arm == "greedy"
    with pytest.raises(dataclasses.FrozenInstanceError):
        cells[0].seed = 3  # type: ignore[misc]
    assert cfg.cost_limit == pytest.approx(7.5)  # 25 per 1000 steps, at 300 steps
    with pytest.raises(ValueError, match="unknown arm"):
        study_cells(dataclasses.replace(cfg, arms=("sac",)))


def test_ci95_is_the_student_t_interval() -> None:
    from safe_deepc_gym.experiments.ppo_study_report import ci95

    m, h = ci95([1.0, 2.0, 3.0, 4.0, 5.0])
    assert m == 3.0 and h == pytest.approx(2.7764451 * np.std([1, 2, 3, 4, 5], ddof=1) / 5 ** 0.5)
    assert np.isnan(ci95([2.0])[1]) and np.isnan(ci95([])[0])


def test_resume_runs_only_the_cells_the_partial_file_lacks(tmp_path: Path, monkeypatch) -> None:
    import json

    from safe_deepc_gym.experiments import ppo_study

    ran: list[tuple[str, int]] = []

    def fake(cell):  # the bookkeeping only: no training
        ran.append((cell.arm, cell.seed))
        return {"arm": cell.arm, "env_id": cell.env_id, "noisy": cell.noisy, "seed": cell.seed,
                "eval": {}, "wall_s": 1.0}

    monkeypatch.setattr(ppo_study, "run_cell", fake)
    cfg = ppo_study.StudyConfig(seeds=(0, 1), noise=(False,), env_ids=("SafeDeePC-Mecanum-v0",),
                                arms=("ppo", "deepc"), workers=1)
    part = tmp_path / "cells.jsonl"
    first = ppo_study.study_cells(cfg)[:2]
    ppo_study.run_study(cfg, cells=first, partial=str(part))
    with open(part, "a") as fh:  # a failed cell and a line cut off by a stop: run again
        fh.write(json.dumps({"arm": "deepc", "env_id": "SafeDeePC-Mecanum-v0", "noisy": False,
                             "seed": 0, "error": "boom"}) + "\n{\"arm\": \"dee")
    ran.clear()
    res = ppo_study.run_study(cfg, partial=str(part), resume=True)
    assert ran == [("deepc", 0), ("deepc", 1)]
    assert [(c["arm"], c["seed"]) for c in res["cells"]] == [("ppo", 0), ("ppo", 1),
                                                            ("deepc", 0), ("deepc", 1)]
    assert res["wall_s"] >= 2.0  # the reused cells keep their time
    with pytest.raises(ValueError, match="partial"):
        ppo_study.run_study(cfg, resume=True)


def test_code_commit_is_the_checkout_the_package_runs_from() -> None:
    import subprocess

    from safe_deepc_gym.experiments.ppo_study import code_commit

    if not (ROOT / ".git").exists():
        assert code_commit() == {"commit": None, "dirty": None}
        return
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    got = code_commit()
    assert got["commit"] == head and isinstance(got["dirty"], bool)


def test_study_config_refuses_bad_settings() -> None:
    from safe_deepc_gym.experiments.ppo_study import StudyConfig

    with pytest.raises(ValueError, match="total_timesteps must be an int >= 1, got 0"):
        StudyConfig(total_timesteps=0)
    with pytest.raises(ValueError, match="seeds is empty"):
        StudyConfig(seeds=())
    with pytest.raises(ValueError, match=r"unknown env ids \['SafeDeePC-Mecanum-v9'\]; "
                                         r"registered: \[.*'SafeDeePC-Mecanum-v0'"):
        StudyConfig(env_ids=("SafeDeePC-Mecanum-v9",))
