"""``scripts/compare_ppo.py`` is the safe-RL study: quick run, re-render, united results."""

from __future__ import annotations

import importlib.util
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
W2D, MEC = "SafeDeePC-Workspace2D-v0", "SafeDeePC-Mecanum-v0"


def _script():
    spec = importlib.util.spec_from_file_location("compare_ppo", ROOT / "scripts" /
                                                  "compare_ppo.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.long(6)
def test_compare_ppo_quick_runs_the_study(tmp_path: Path) -> None:
    # the study's --quick mode cut to two trained arms, one env and one evaluation episode (the
    # suite's smoke run; the full quick study is the expensive test below)
    out, js = tmp_path / "r", tmp_path / "r.json.gz"
    args = ["--quick", "--envs", W2D, "--arms", "ppo", "ppolag", "--eval-episodes", "1",
            "--out", str(out), "--json", str(js)]
    assert _script().main(args) == 0
    md = (out / "ppo_comparison.md").read_text()
    assert "`python scripts/compare_ppo.py --quick --envs" in md
    for arm in ("ppo", "ppolag", "ppo_eval_shield", "ppo_eval_shield_tangent"):
        assert f"| {arm} | 1 x 1 |" in md, arm
    assert "FAILED" not in md and "QUICK MODE" in md
    assert "eval cost steps under the shield, `ppo_eval_shield` | 0 in 1 episodes | yes" in md
    assert "`ppolag` episodic cost <= limit" in md
    assert (out / "ppo_workspace2d_curves.png").exists()
    from safe_deepc_gym.experiments.ppo_study_results import load_json

    result = load_json(js)
    if (ROOT / ".git").exists():  # a git checkout (not an unpacked sdist): its commit is recorded
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        assert result["commit"] == head and isinstance(result["dirty"], bool)
        assert f"code commit `{head[:12]}`" in md
    # the saved result re-renders to the same tables, and says which command rendered it
    assert _script().main(["--from-json", str(js), "--out", str(tmp_path / "again")]) == 0
    again = (tmp_path / "again" / "ppo_comparison.md").read_text()
    assert again.split("## The bar")[1] == md.split("## The bar")[1]
    assert "Report rendered from the saved results by `python scripts/compare_ppo.py " \
           "--from-json" in again


@pytest.mark.expensive
def test_compare_ppo_quick_every_arm(tmp_path: Path) -> None:
    # the study's --quick mode on one env: every arm trains 512 steps, 2 evaluation episodes
    # (about 30 s on a quiet machine; 140 s on a loaded one: marked)
    out = tmp_path / "r"
    assert _script().main(["--quick", "--envs", W2D, "--out", str(out)]) == 0
    md = (out / "ppo_comparison.md").read_text()
    for arm in ("ppo", "ppolag_0", "ppolag", "ppo_shield", "ppolag_shield", "ppo_eval_shield",
                "ppo_eval_shield_tb", "ppo_eval_shield_tangent", "ppo_shield_tb",
                "ppo_shield_tangent", "deepc", "greedy_shield", "greedy_shield_tangent"):
        assert f"| {arm} | 1 x 2 |" in md, arm
    assert "FAILED" not in md


def _result(env_id: str, seeds: tuple[int, ...], *, workers: int = 1, command: str | None = None,
            commit: str | None = None, **cfg_changes: object) -> dict:
    """A small saved result (two arms without training; the report's code paths only)."""
    cfg = {"env_ids": [env_id], "noise": [False], "seeds": list(seeds), "arms": ["deepc"],
           "total_timesteps": 100, "eval_episodes": 2, "max_episode_steps": 300, "n_envs": 4,
           "ppo": [["n_steps", 256]], "lagrange": [["lr", 0.1]],
           "filter_kwargs": [["T_ini", 20]], "tie_break": 0.5, "workers": workers,
           "quick": False, "cost_limit": 7.5, **cfg_changes}
    eps = [{"return": 1.0 + s, "cost": 0.0, "cost_rate": 0.0, "success": 1.0, "length": 50,
            "min_clearance": 0.3} for s in range(2)]
    cells = [{"arm": "deepc", "env_id": env_id, "noisy": False, "seed": s,
              "eval": {"deepc": eps}, "times": {}, "wall_s": 2.0} for s in seeds]
    r = {"config": cfg, "cells": cells, "wall_s": 10.0 * len(seeds)}
    if command:
        r["command"] = command
    if commit:
        r.update(commit=commit, dirty=False)
    return r


def _save(tmp_path: Path, name: str, r: dict) -> str:
    from safe_deepc_gym.experiments.ppo_study_results import save_json

    p = tmp_path / name
    save_json(r, p)
    return str(p)


def test_from_json_unites_results_run_apart(tmp_path: Path) -> None:
    a = _save(tmp_path, "mec.json", _result(MEC, (0, 1), command="python a.py --envs mec"))
    b = _save(tmp_path, "w2d.json.gz", _result(W2D, (0, 1), workers=2, command="run b",
                                               commit="0123456789abcdef0123"))
    united = tmp_path / "both.json.gz"
    assert _script().main(["--from-json", a, b, "--out", str(tmp_path / "o"),
                           "--json", str(united)]) == 0
    md = (tmp_path / "o" / "ppo_comparison.md").read_text()
    assert "Sources (2 results):" in md
    assert (f"- `python a.py --envs mec`: envs ['{MEC}'], wall time 20 s (1 workers), code "
            f"commit not recorded, file `{a}`.") in md
    assert (f"- `run b`: envs ['{W2D}'], wall time 20 s (2 workers), code commit "
            f"`0123456789ab`, file `{b}`.") in md
    assert f"## {MEC} (noise-free)" in md and f"## {W2D} (noise-free)" in md
    assert f"Envs ['{MEC}', '{W2D}']" in md and "total wall time 40 s" in md
    assert "Missing cells" not in md
    # the united result keeps its sources: rendered again it lists the same runs
    assert _script().main(["--from-json", str(united), "--out", str(tmp_path / "o2")]) == 0
    md2 = (tmp_path / "o2" / "ppo_comparison.md").read_text()
    assert md2.split("Report rendered")[0] == md.split("Report rendered")[0]


def test_from_json_refuses_results_that_do_not_compare(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    from safe_deepc_gym.experiments.ppo_study_results import merge_results

    a = _result(MEC, (0, 1))
    with pytest.raises(ValueError, match=r"different settings \(seeds: \[0, 1\] vs \[0, 1, 2\]; "
                                         r"total_timesteps: 100 vs 512\)"):
        merge_results([a, _result(W2D, (0, 1, 2), total_timesteps=512)], ["a", "b"])
    with pytest.raises(ValueError, match=r"quick: false vs \(missing\)"):
        b = _result(W2D, (0, 1))
        del b["config"]["quick"]
        merge_results([a, b], ["a", "b"])
    with pytest.raises(ValueError, match=r"2 cells are in more than one result, e\.g\. deepc "
                                         r"SafeDeePC-Mecanum-v0 noisy=False seed 0 \(a and b\)"):
        merge_results([a, _result(MEC, (0, 1), workers=3)], ["a", "b"])
    # through the script: a clear message and exit code 2, nothing written
    pa, pb = _save(tmp_path, "a.json", a), _save(tmp_path, "b.json", _result(W2D, (0,), n_envs=2))
    assert _script().main(["--from-json", pa, pb, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "n_envs: 4 vs 2" in err and pb in err
    assert not (tmp_path / "x").exists()
    assert _script().main(["--from-json", str(tmp_path / "nope.json")]) == 2
    assert "no result file" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text(json.dumps({"rows": []}))
    assert _script().main(["--from-json", str(tmp_path / "bad.json")]) == 2
    assert "not a study result" in capsys.readouterr().err
    assert _script().main(["--from-json", pa, "--seeds", "3"]) == 2
    assert "runs nothing: drop ['--seeds']" in capsys.readouterr().err


def test_sweep_ppo_is_the_same_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from safe_deepc_gym.cli import main

    p = _save(tmp_path, "mec.json", _result(MEC, (0, 1)))
    assert main(["sweep", "ppo", "--from-json", p, "--out", str(tmp_path / "o")]) == 0
    md = (tmp_path / "o" / "ppo_comparison.md").read_text()
    assert "Report rendered from the saved results by `safe-deepc sweep ppo --from-json" in md
    assert "(command not recorded)" in md and "code commit not recorded" in md
    assert main(["sweep", "ppo", "--arms", "sac", "--out", str(tmp_path / "o")]) == 2
    assert "unknown arms ['sac']" in capsys.readouterr().err


@pytest.mark.expensive
def test_shielded_training_has_no_cost() -> None:
    from dataclasses import replace

    from safe_deepc_gym.experiments.ppo_study import StudyCell, quick_study, run_cell

    cfg = replace(quick_study(), total_timesteps=4096, eval_episodes=2, max_episode_steps=100)
    for env_id in (W2D, MEC):
        out = run_cell(StudyCell("ppo_shield", env_id, False, 0, cfg))
        assert "error" not in out, out.get("error")
        assert sum(e["cost"] for e in out["train"]) == 0.0
        assert sum(e["cost"] for e in out["eval"]["ppo_shield"]) == 0.0


@pytest.mark.expensive
def test_demo_tracker_reaches_the_target() -> None:
    from safe_deepc_gym.experiments.episode_stats import run_episodes
    from safe_deepc_gym.experiments.ppo import build_demo_tracker
    from safe_deepc_gym.experiments.ppo_arms import make_study_env

    env = make_study_env(W2D, noisy=False, shield=False, seed=0, max_episode_steps=300,
                         filter_kwargs={})
    tracker = build_demo_tracker(env, W2D, 0)

    def act(obs, info):
        if "applied_action" in info:
            tracker.observe(info["applied_action"], info["output"])
        else:
            tracker.reset()
        return tracker.predict(obs, output=info["output"])[0]

    (ep,) = run_episodes(env, act, 1, 0).episodes
    assert ep["success"] == 1.0 and ep["cost"] == 0.0  # the demo reaches it in 83 steps


def test_report_lists_the_cells_a_result_lacks(tmp_path: Path) -> None:
    from safe_deepc_gym.experiments.ppo_study_report import missing_cells, write_study_report

    full = _result(MEC, (0, 1, 2))
    assert missing_cells(full) == []
    full["cells"] = [c for c in full["cells"] if c["seed"] != 1]  # a run stopped part-way
    lines = missing_cells(full)
    assert lines[0] == (f"**Missing cells**: 1 of the 3 cells of these settings are not in the "
                        f"result (arm: seeds missing): {MEC} (noise-free): `deepc` 1.")
    md = write_study_report(full, tmp_path, rendered_by="x").read_text()
    assert lines[0] in md and "| deepc | 2 x 2 |" in md
