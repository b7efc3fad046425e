"""The Monte Carlo cells with moving obstacles: cost causes per run and cell, the bar line."""

from __future__ import annotations

from safe_deepc_gym.experiments.monte_carlo import MonteCarloConfig, run_monte_carlo
from safe_deepc_gym.experiments.monte_carlo_moving import CAUSES, count_cause, moving_bar
from safe_deepc_gym.experiments.monte_carlo_report import write_markdown
from safe_deepc_gym.experiments.monte_carlo_runs import CORE_ENVS, ENVS


def test_moving_cells_are_opt_in() -> None:
    assert "workspace2d-moving" in ENVS and "workspace2d-moving" not in CORE_ENVS
    assert MonteCarloConfig().envs == CORE_ENVS


def test_count_cause() -> None:
    c = count_cause(None, {"cost_cause": "obstacle", "collision": False,
                           "safety_filter": {"status": "recovery"}})
    c = count_cause(c, {"cost_cause": "robot", "collision": True})
    c = count_cause(c, {"cost_cause": None, "collision": False})
    assert c == {"robot": 1, "obstacle": 1, "obstacle_recovery": 1, "collision_steps": 1}
    assert tuple(c) == CAUSES


def test_a_small_moving_grid_reports_causes_and_the_bar() -> None:
    cfg = MonteCarloConfig(arms=("shield",), envs=("workspace2d-moving",), n_random_scenes=0,
                           shield_episodes=1, shield_steps={"workspace2d-moving": 12},
                           workers=1)
    res = run_monte_carlo(cfg, backend="serial")
    assert res["n_runs"] == 4 and all(r["exception"] is None for r in res["runs"])
    assert {r["agent"] for r in res["runs"]} == {"random", "adversarial"}
    assert all(set(r["cost_causes"]) == set(CAUSES) for r in res["runs"])
    (cell,) = res["cells"]
    assert cell["cell"] == "shield/workspace2d-moving/0" and "cost_causes" in cell
    (line,) = moving_bar(res["runs"])
    assert not line[1] and line[2].startswith("4 episodes")  # 4 random + adversarial < 200
    md = write_markdown(res, "python scripts/monte_carlo.py --envs workspace2d-moving")
    assert "## Cost steps by cause (moving obstacles)" in md and "NOT met: shield, 2 moving" in md
    assert ">= 1,000 runs" not in md  # a grid of moving cells only: only their bar


def test_the_policy_line_of_the_bar_counts_collisions_reach_and_overrides() -> None:
    run = {"arm": "policy", "env": "mecanum-moving", "noise": 0.0, "exception": None,
           "success": True, "violation_steps": 0, "short_stops": 2, "waits": 3, "evasions": 1,
           "cost_causes": {"robot": 0, "obstacle": 1, "obstacle_recovery": 0,
                           "collision_steps": 0}}
    (line, met, measured), = moving_bar([run, {**run, "success": False}])
    assert line.startswith("policy") and met
    assert "2 episodes, reached 1, collision steps 0" in measured
    assert "short stops 4, waits 6, evasions 2" in measured and "obstacle 2" in measured
    (_, met, _), = moving_bar([{**run, "cost_causes": {**run["cost_causes"],
                                                         "collision_steps": 1}}])
    assert not met
