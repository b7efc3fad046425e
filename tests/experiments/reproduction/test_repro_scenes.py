"""Algorithm 4 on the paper's other scenes through the demo pipeline (short runs)."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.envs.profiles import DEMO_SETTINGS, QUAD_VELOCITY_SETTINGS
from safe_deepc_gym.experiments.reproduction import (
    NOT_COUNTED,
    QUAD_MODE_LABELS,
    SCENE_ENVS,
    homothety_count,
    plot_sets_before_after,
    plot_tracking,
    run_scene_alg4,
    scenes_markdown,
)


def test_six_obstacles_runs_the_demo_pipeline(tmp_path) -> None:
    s = run_scene_alg4("six_obstacles", seed=0)
    cfg = DEMO_SETTINGS[SCENE_ENVS["six_obstacles"]]
    assert s.set_shape == cfg["set_shape"] == "box"  # the demo's boxes; the paper's sets too
    assert s.settings["T_ini"] == cfg["T_ini"] and s.settings["N"] == cfg["N"]
    assert s.reached and s.min_clearance >= s.d_min - 1e-9
    # the demo tracks boxes; the paper's homothetic sets are planned beside them for the counts
    assert s.homothety is not None and s.homothety.plan is not s.plan
    assert s.homothety.plan.info.get("set_shape", "homothety") == "homothety"
    assert s.homothety.sets_before > s.homothety.sets_after >= 2
    assert s.sets_before >= s.sets_after >= 2
    assert np.all(np.isfinite(s.qp_s)) and s.per_step > 0 and s.loop_per_step >= 0  # wall-clock
    # the paper's offline time: planning + build; from_env's data and settings beside it
    assert set(s.offline_s) == {"plan", "deepc_build", NOT_COUNTED}
    assert s.offline_s["plan"] == s.plan.timings["total"]
    assert s.offline_total == s.offline_s["plan"] + s.offline_s["deepc_build"]
    md = scenes_markdown([s])
    assert "six_obstacles | box" in md and "56 -> 16" in md
    assert plot_sets_before_after(s, tmp_path / "s.png", "6").stat().st_size > 0
    assert plot_tracking(s, tmp_path / "t.png", "7").stat().st_size > 0


@pytest.mark.long(4)
def test_quadcopter_short_run_reports_tracked_and_homothetic_sets(tmp_path, monkeypatch) -> None:
    from safe_deepc_gym.experiments.reproduction import scenes

    made = []  # the env arguments of the tracked run: the paper's thrusts in N
    original = scenes.run_demo

    def run_demo(env_id, **kw):
        made.append(kw["env_kwargs"])
        res = original(env_id, **kw)
        made.append(res.inputs)
        return res

    monkeypatch.setattr(scenes, "run_demo", run_demo)
    s = run_scene_alg4("quadcopter_walls", seed=0, max_steps=150)
    assert made[0] == {"scene": "quadcopter_walls", "normalize_actions": False}
    assert made[1].min() >= 0.0 and made[1].max() > 1.0  # DeePC's inputs are thrusts in N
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
