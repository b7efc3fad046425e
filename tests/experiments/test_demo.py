"""Closed loops of the main job (``safe-deepc demo``): reach the target safely, inputs in U."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from safe_deepc_gym.experiments.demo import DEMO_SETTINGS, QuadVelocityLoop, run_demo

# the tests that share the mecanum demo run stay on one pytest-xdist worker (--dist loadgroup)
mecanum_demo_group = pytest.mark.xdist_group("mecanum_demo")


@pytest.fixture(scope="module")
def mecanum_demo(tmp_path_factory):
    """The mecanum robot's ``safe-deepc demo`` run (seed 0, figures written), run once."""
    return run_demo("SafeDeePC-Mecanum-v0", seed=0, out_dir=tmp_path_factory.mktemp("demo"))


# the quadcopter's demo runs (seed 0, linear and nonlinear dynamics) are checked with the
# thrust-level assertions in tests/experiments/test_quad_thrust.py
@mecanum_demo_group
@pytest.mark.parametrize("env_id", ["SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0"])
def test_demo_reaches_target_safely(env_id, request):
    if env_id == "SafeDeePC-Mecanum-v0":
        r = request.getfixturevalue("mecanum_demo")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = run_demo(env_id, seed=0, out_dir=None)
    assert r.env_id == env_id
    assert r.reached, r.summary()
    assert r.min_clearance >= r.d_min, r.summary()
    assert r.input_bound_ok, r.summary()
    assert r.steps < DEMO_SETTINGS[env_id]["max_steps"]


@mecanum_demo_group
def test_demo_mecanum_summary_and_figures(mecanum_demo):
    r = mecanum_demo
    s = r.summary()
    for key in ("reached", "steps", "min_clearance_m", "max_abs_vx_plus_abs_vy",
                "solve_ms_median", "solve_ms_p95", "autoconf"):
        assert key in s
    # the demo is the from_env path: the tightening and weights are chosen from the data
    assert s["autoconf"]["autoconf"] is True and s["autoconf"]["T"] >= 200
    assert s["autoconf"]["output_margin_m"] >= 0.0
    assert s["max_abs_vx_plus_abs_vy"] <= 1.0 + 1e-9
    assert r.fallbacks == 0
    assert {p.split("/")[-1] for p in r.figures} == {"trajectory.png", "inputs.png"}
    assert all(Path(p).stat().st_size > 0 for p in r.figures)


def test_quad_velocity_loop_hovers_in_place():
    import gymnasium as gym

    import safe_deepc_gym  # noqa: F401

    env = QuadVelocityLoop(gym.make("SafeDeePC-Quadcopter-v0"))
    _, info = env.reset(seed=0)
    y0 = info["output"][:3].copy()
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(3))
    np.testing.assert_allclose(info["output"][:3], y0, atol=1e-6)
    np.testing.assert_allclose(info["thrust"], env.unwrapped.hover_thrust_n, atol=1e-6)


def test_unknown_env_id_raises():
    with pytest.raises(ValueError, match="no demo settings"):
        run_demo("SafeDeePC-Nope-v0", out_dir=None)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_demo_mecanum_other_seeds(seed):
    """Noisy data and measurements: every seed reaches the target with clearance >= 0.25 m."""
    r = run_demo("SafeDeePC-Mecanum-v0", seed=seed, out_dir=None)
    assert r.reached and r.safe and r.fallbacks == 0, r.summary()


def test_demo_plan_margin_keeps_more_room_and_rejects_bad_values():
    from safe_deepc_gym.experiments.demo import demo_plan
    from safe_deepc_gym.scenes import get_scene

    scene = get_scene("mecanum_lab")
    cfg = DEMO_SETTINGS["SafeDeePC-Mecanum-v0"]
    assert cfg["plan_margin"] > 0
    plan = demo_plan(scene, cfg, seed=0)
    # independent check on the env's scene: every set keeps d_min + plan_margin
    for s in plan.sets:
        gap = min(s.distance_to(o) for o in scene.obstacles)
        assert gap >= scene.d_min + cfg["plan_margin"] - 1e-6
    with pytest.raises(ValueError, match="plan_margin"):
        demo_plan(scene, {**cfg, "plan_margin": -0.01})
    with pytest.raises(ValueError, match="plan_margin .* too large"):
        demo_plan(scene, {**cfg, "plan_margin": 5.0})
