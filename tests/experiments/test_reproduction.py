"""Quick, small reproduction runs: Table 1 (four methods), the J_p bound, the scene runs."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.experiments.demo import DEMO_SETTINGS, QUAD_VELOCITY_SETTINGS
from safe_deepc_gym.experiments.repro_scenes import (
    QUAD_MODE_LABELS,
    SCENE_ENVS,
    homothety_count,
    plot_sets_before_after,
    plot_tracking,
    run_scene_alg4,
    scenes_markdown,
)
from safe_deepc_gym.experiments.reproduction import (
    METHODS,
    PAPER_TABLE1,
    TABLE1_WEIGHTS,
    bar_check,
    jp_lower_bound,
    plot_fig11,
    plot_fig12,
    run_table1,
    table1_markdown,
)


def test_quick_table1_run_has_four_methods(tmp_path) -> None:
    res = run_table1(seed=0, max_steps=80)
    rows = res.rows()
    assert [r["method"] for r in rows] == list(METHODS) and len(rows) == 4
    md = table1_markdown(res)
    lines = md.strip().splitlines()
    assert all(m in lines[0] for m in METHODS)
    assert len(lines) == 2 + 7  # header, separator, seven quantities (J_p twice)
    assert f"{PAPER_TABLE1['Algorithm 4'][0]:.3f}" in md
    assert "dt * J_p" in md
    assert res.settings["set_shape"] == "homothety"
    assert res.settings["alg4_weights"] == TABLE1_WEIGHTS
    alg4 = res.runs["Algorithm 4"]
    # Algorithm 4 never leaves the safe sets: clearance >= d_min at every step, and it arrives
    assert alg4.reached and alg4.min_clearance >= res.scene.d_min - 1e-9
    # the homothetic chain is passed at about one set per step
    assert alg4.extras["steps_with_switch"] >= 1
    assert alg4.steps * alg4.extras["max_sets_advanced_per_step"] >= res.settings["n_sets"] - 1
    assert 0 < alg4.extras["mean_reference_spacing_m"] < alg4.extras["planned_path_length_m"]
    lb = res.settings["jp_lower_bound"]
    for r in res.runs.values():
        assert r.steps > 0 and np.isfinite(r.cost)
        assert np.all(np.abs(r.inputs).sum(axis=1) <= 1.0 + 1e-6)
        assert r.cost_dt == pytest.approx(0.1 * r.cost)
        if r.reached:
            assert r.cost >= lb
    assert res.runs["MIP-based DeePC"].extras["waypoint_min_clearance"] >= res.scene.d_min - 1e-6
    assert len(bar_check(res)) == 4
    assert plot_fig11(res, tmp_path / "f11.png").stat().st_size > 0
    assert plot_fig12(res, tmp_path / "f12.png").stat().st_size > 0


def test_unknown_method_raises() -> None:
    with pytest.raises(ValueError, match="unknown methods"):
        run_table1(methods=("RL",))


def test_jp_lower_bound_values_and_validation() -> None:
    # one step of 0.1 m from 0.25 m away: 30 * (0.15^2 + 0.05^2)
    assert jp_lower_bound([0.0, 0.0], [0.25, 0.0]) == pytest.approx(30 * (0.15**2 + 0.05**2))
    lb = jp_lower_bound([0.05, 0.15], [1.4, 0.8])
    # above the first summand, far above the paper's 42-48: the literal formula cannot give those
    assert lb > 30 * (np.hypot(1.35, 0.65) - 0.1) ** 2 > 48.29
    assert 0.1 * lb < min(v[4] for v in PAPER_TABLE1.values())
    with pytest.raises(ValueError, match="step must be > 0"):
        jp_lower_bound([0, 0], [1, 1], step=0.0)


def test_six_obstacles_runs_the_demo_pipeline(tmp_path) -> None:
    s = run_scene_alg4("six_obstacles", seed=0)
    cfg = DEMO_SETTINGS[SCENE_ENVS["six_obstacles"]]
    assert s.set_shape == cfg["set_shape"] == "homothety"
    assert s.settings["T_ini"] == cfg["T_ini"] and s.settings["N"] == cfg["N"]
    assert s.reached and s.min_clearance >= s.d_min - 1e-9
    assert s.homothety is not None and s.homothety.plan is s.plan
    assert (s.sets_before, s.sets_after) == (s.homothety.sets_before, s.homothety.sets_after)
    assert s.sets_before > s.sets_after >= 2
    assert np.all(np.isfinite(s.qp_s)) and s.per_step > 0 and s.loop_per_step >= s.per_step
    md = scenes_markdown([s])
    assert "six_obstacles | homothety" in md and "56 -> 16" in md
    assert plot_sets_before_after(s, tmp_path / "s.png", "6").stat().st_size > 0
    assert plot_tracking(s, tmp_path / "t.png", "7").stat().st_size > 0


def test_quadcopter_short_run_reports_tracked_and_homothetic_sets(tmp_path) -> None:
    s = run_scene_alg4("quadcopter_walls", seed=0, max_steps=150)
    cfg = DEMO_SETTINGS[SCENE_ENVS["quadcopter_walls"]]
    assert s.set_shape == cfg["set_shape"]
    # the demo's default: DeePC directly on the rotor thrusts, labelled as such
    assert s.quad_mode == cfg["quad_mode"] == "thrust"
    assert s.pipeline == QUAD_MODE_LABELS["thrust"]
    assert s.steps == 150 and not s.reached  # 8 m in 1.5 s would need > 5 m/s
    assert s.min_clearance >= s.d_min
    ex = s.extras
    assert ex["quad_mode"] == "thrust" and ex["x_distance_m"] == pytest.approx(8.0)
    assert ex["paper_steps_speed_m_s"] == pytest.approx(8.0)
    # no velocity command exists in thrust mode: its bound is not reported
    assert "velocity_command_bound_m_s" not in ex and "min_steps_at_bound" not in ex
    # the applied thrusts are the DeePC inputs, inside U = [0, 2.4525]^4 N, around hover
    assert ex["thrusts_in_U"] is True
    assert (ex["U_thrust_lo_n"], ex["U_thrust_hi_n"]) == pytest.approx((0.0, 2.4525))
    assert ex["U_thrust_lo_n"] <= ex["thrust_min_n"] <= ex["hover_thrust_n"]
    assert ex["hover_thrust_n"] <= ex["thrust_max_n"] <= ex["U_thrust_hi_n"]
    assert ex["hover_thrust_n"] == pytest.approx(2.4525 / 2, rel=1e-3)
    assert 0 < ex["mean_speed_m_s"] <= ex["max_speed_m_s"] < 2.0
    assert 0 < ex["max_abs_attitude_rad"] < 0.5
    assert s.summary()["thrusts_in_U"] is True and s.summary()["quad_mode"] == "thrust"
    h = s.homothety
    assert h is not None and h.plan is not s.plan
    assert h.sets_before > h.sets_after >= 2
    assert h.plan.info.get("set_shape", "homothety") == "homothety"
    md = scenes_markdown([s])
    assert f"{h.sets_before} -> {h.sets_after} / 77 -> 25" in md
    assert "quadcopter_walls, DeePC on the rotor thrusts | box" in md
    assert plot_sets_before_after(s, tmp_path / "s.png", "9").stat().st_size > 0
    assert plot_tracking(s, tmp_path / "t.png", "10").stat().st_size > 0


def test_quadcopter_velocity_mode_reports_the_command_bound() -> None:
    s = run_scene_alg4("quadcopter_walls", seed=0, max_steps=60, with_homothety=False,
                       quad_mode="velocity")
    assert s.quad_mode == "velocity" and s.pipeline == QUAD_MODE_LABELS["velocity"]
    assert s.settings["tracker"] == QUAD_VELOCITY_SETTINGS["tracker"]
    ex = s.extras
    # 8 m at <= 0.5 m/s (the PD loop's command box) needs >= 1600 steps of 0.01 s
    assert ex["velocity_command_bound_m_s"] == 0.5 and ex["min_steps_at_bound"] == 1600
    assert ex["max_x_speed_m_s"] <= 0.5 + 1e-6
    assert ex["thrusts_in_U"] is True
    assert "quadcopter_walls, PD velocity loop | box" in scenes_markdown([s])
    with pytest.raises(ValueError, match="quad_mode must be one of"):
        run_scene_alg4("quadcopter_walls", max_steps=5, quad_mode="attitude")
    with pytest.raises(ValueError, match="quadcopter_walls only"):
        run_scene_alg4("six_obstacles", quad_mode="thrust")


def test_homothety_count_and_unknown_scene() -> None:
    h = homothety_count("two_obstacles", seed=0)
    assert h.sets_before >= h.sets_after == len(h.plan.sets)
    with pytest.raises(ValueError, match="scene_name must be one of"):
        run_scene_alg4("mecanum_lab")
