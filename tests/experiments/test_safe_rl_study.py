"""The safe-RL study (PPO, PPO-Lagrangian, the shield): quick mode, cells, statistics."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("safe_rl_study", ROOT / "scripts" /
                                                  "safe_rl_study.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.expensive
def test_safe_rl_study_quick(tmp_path: Path) -> None:
    # the study's --quick mode on one env: every arm trains 512 steps, 2 evaluation episodes
    # (about 30 s on a quiet machine; 140 s on a loaded one: marked)
    out = tmp_path / "r"
    js = tmp_path / "r.json"
    assert _script().main(["--quick", "--envs", "SafeDeePC-Workspace2D-v0", "--out", str(out),
                           "--json", str(js)]) == 0
    md = (out / "safe_rl_study.md").read_text()
    assert "python scripts/safe_rl_study.py --quick" in md
    for arm in ("ppo", "ppolag_0", "ppolag", "ppo_shield", "ppolag_shield", "ppo_eval_shield",
                "ppo_eval_shield_tb", "ppo_eval_shield_tangent", "ppo_shield_tb",
                "ppo_shield_tangent", "deepc", "greedy_shield", "greedy_shield_tangent"):
        assert f"| {arm} | 1 x 2 |" in md, arm
    assert "FAILED" not in md
    assert "eval cost steps under the shield, `ppo_eval_shield` | 0 in 2 episodes | yes" in md
    assert (out / "safe_rl_study_workspace2d_curves.png").exists()
    # the saved result re-renders to the same tables
    assert _script().main(["--from-json", str(js), "--out", str(tmp_path / "again")]) == 0
    again = (tmp_path / "again" / "safe_rl_study.md").read_text()
    assert again.split("## The bar")[1] == md.split("## The bar")[1]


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
