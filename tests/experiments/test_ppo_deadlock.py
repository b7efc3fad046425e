"""The eval-under-shield deadlock detector and the goal tie-break wrapper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.experiments.ppo_deadlock import (
    DeadlockProbe,
    GoalTieBreak,
    nearest_obstacle_direction,
)


def _env() -> gym.Env:
    return gym.make("SafeDeePC-Workspace2D-v0", max_episode_steps=60,
                    measurement_noise_std=0.0, process_noise_std=0.0)


def _info(p: list[float], intervened: bool, proposed: list[float], applied: list[float],
          clearance: float) -> dict:
    return {"output": np.array(p), "clearance": clearance,
            "safety_filter": {"intervened": intervened, "proposed": np.array(proposed),
                              "applied": np.array(applied)}}


def test_probe_flags_a_robot_held_at_the_boundary_only() -> None:
    env = _env()
    d_min = env.unwrapped.scene.d_min
    probe = DeadlockProbe(env, window=10)
    p = [0.5, 0.5]
    toward = nearest_obstacle_direction(env, np.array(p))
    probe.start()
    for _ in range(10):
        probe.step(_info(p, True, list(toward), [0.0, 0.0], d_min + 0.001))
    rec = probe.end({"success": 0.0}, terminated=False)
    assert rec["deadlock"] == 1.0
    assert rec["deadlock_cos"] == pytest.approx(1.0)  # the proposal points at the obstacle
    assert rec["deadlock_ratio"] == pytest.approx(0.0)  # and the shield stops the robot
    # moving, not intervened, successful, terminated or short: no deadlock
    for case in ("moving", "free", "success", "terminated", "short"):
        probe.start()
        for k in range(5 if case == "short" else 10):
            q = [0.5 + 0.02 * k, 0.5] if case == "moving" else p
            probe.step(_info(q, case != "free", [1.0, 0.0], [0.0, 0.0], d_min + 0.001))
        rec = probe.end({"success": float(case == "success")}, terminated=case == "terminated")
        assert rec["deadlock"] == 0.0, case


def test_tie_break_blends_only_after_an_intervention() -> None:
    from safe_deepc_gym.experiments.ppo import adversarial_action
    from safe_deepc_gym.wrappers import SafetyFilter

    w = 0.5
    env = GoalTieBreak(SafetyFilter(_env(), data_seed=0), weight=w)
    obs, info = env.reset(seed=3, options={"random_start": True})
    seen_blend = False
    prev_intervened = False
    for _ in range(60):
        a = adversarial_action(env, info["output"])
        g = obs[-2:] / np.max(np.abs(obs[-2:]))  # full speed toward the target (box [-1, 1])
        obs, _, term, trunc, info = env.step(a)
        sf = info["safety_filter"]
        expect = (a + w * g) / (1 + w) if prev_intervened else a
        assert info["tie_break"] == prev_intervened
        np.testing.assert_allclose(sf["proposed"], expect, atol=1e-6)
        seen_blend = seen_blend or prev_intervened
        prev_intervened = sf["intervened"]
        if term or trunc:
            break
    assert seen_blend and env.blended_steps > 0
    with pytest.raises(ValueError, match="weight"):
        GoalTieBreak(env.env, weight=0.0)


def test_tangent_mode_follows_the_boundary_toward_the_target() -> None:
    from safe_deepc_gym.wrappers import SafetyFilter

    env = GoalTieBreak(SafetyFilter(_env(), data_seed=0), weight=0.5, mode="tangent")
    obs, info = env.reset(seed=0)
    p = np.asarray(info["output"], dtype=float)[:2]
    n = nearest_obstacle_direction(env, p)
    out = env._blend(n.copy())  # straight into the obstacle
    assert abs(float(out @ n)) < 1e-9  # the component into the obstacle is dropped
    assert np.linalg.norm(out) == pytest.approx(0.5)  # w times full speed along the tangent
    goal = obs[-2:]
    t = np.array([-n[1], n[0]])
    assert float(out @ goal) >= 0.0 or abs(float(t @ goal)) < 1e-9  # the side of the target
    side = env._side
    assert env._blend(-n) @ (side * t) > 0  # the side is kept for the episode
    with pytest.raises(ValueError, match="mode"):
        GoalTieBreak(env.env, mode="spiral")
