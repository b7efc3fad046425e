"""Moving obstacles: seeded motion, reflections, true-position clearance, causes and errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.envs.moving_obstacles import box_distance, robot_speed
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene

W2D = "SafeDeePC-Workspace2D-v0"
NOISE_FREE = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}
# a 3 m x 2 m room with one static block in the middle
ROOM = Scene(Polytope.from_bounds([0, 0], [3, 2]), (Polytope.from_bounds([1.4, 0.8], [1.6, 1.2]),),
             [0.3, 0.3], Polytope.from_bounds([2.6, 1.6], [2.8, 1.8]), 0.05, "room")


def _box(lo: list[float], hi: list[float], v: list[float]) -> dict[str, object]:
    return {"obstacle": Polytope.from_bounds(lo, hi), "velocity": v}


def _run(env: gym.Env, steps: int, seed: int) -> np.ndarray:
    env.reset(seed=seed)
    centers = []
    for _ in range(steps):
        info = env.step(np.zeros(2))[4]
        centers.append(info["moving_obstacles"]["centers"])
    return np.array(centers)


def test_seeded_resets_give_the_same_trajectories_and_predictions() -> None:
    env = gym.make(W2D, moving_obstacles=2, **NOISE_FREE)
    base = env.unwrapped
    env.reset(seed=7)
    pred = base.moving_obstacles.predict(30)
    a = _run(env, 30, seed=7)
    b = _run(env, 30, seed=7)
    c = _run(env, 30, seed=8)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    # the prediction made at the reset is the true motion (offsets + the box centre = centres)
    env.reset(seed=7)
    ctr0 = base.moving_obstacles.centers - base.moving_obstacles.offsets
    assert np.allclose(pred[1:] + ctr0, a, atol=1e-12)
    speeds = np.linalg.norm(base.moving_obstacles.velocities, axis=1)
    half = 0.5 * robot_speed(base.input_set)
    assert half == pytest.approx(0.5) and np.all(speeds <= half + 1e-12)
    assert np.all(speeds >= 0.5 * half - 1e-12)


def test_an_obstacle_reflects_at_the_wall() -> None:
    # a 0.1 m box 0.02 m from the wall's gap (d_min + 0.02 = 0.07 m) at 0.5 m/s: after one step
    # (0.05 m) it is mirrored at the gap
    env = gym.make(W2D, scene=ROOM, moving_obstacles=[_box([2.81, 0.5], [2.91, 0.6], [0.5, 0.0])],
                   **NOISE_FREE)
    env.reset(seed=0)
    mo = env.unwrapped.moving_obstacles
    assert mo.gap == pytest.approx(0.07)
    env.step(np.zeros(2))
    assert mo.polytopes()[0].bounds[1][0] == pytest.approx(2.93 - 0.03)  # 0.05 - 0.02 back
    assert mo.velocities[0] == pytest.approx([-0.5, 0.0])
    for _ in range(5):
        env.step(np.zeros(2))
        lo, hi = mo.polytopes()[0].bounds
        assert lo[0] >= 0.07 and hi[0] <= 2.93


def test_an_obstacle_bounces_off_a_static_obstacle() -> None:
    # heading up at the static block [1.4, 1.6] x [0.8, 1.2] from 0.02 m below its gap
    env = gym.make(W2D, scene=ROOM, moving_obstacles=[_box([1.45, 0.6], [1.55, 0.71], [0.0, 0.5])],
                   **NOISE_FREE)
    env.reset(seed=0)
    mo = env.unwrapped.moving_obstacles
    env.step(np.zeros(2))
    assert mo.polytopes()[0].bounds[1][1] == pytest.approx(0.71)  # stayed
    assert mo.velocities[0] == pytest.approx([0.0, -0.5])
    env.step(np.zeros(2))
    assert mo.polytopes()[0].bounds[1][1] == pytest.approx(0.66)


def test_two_obstacles_keep_the_gap_from_each_other() -> None:
    spec = [_box([0.5, 1.5], [0.6, 1.6], [0.5, 0.0]), _box([0.9, 1.5], [1.0, 1.6], [-0.5, 0.0])]
    env = gym.make(W2D, scene=ROOM, moving_obstacles=spec, **NOISE_FREE)
    env.reset(seed=0)
    mo = env.unwrapped.moving_obstacles
    for _ in range(12):
        env.step(np.zeros(2))
        a, b = mo.polytopes()
        assert b.bounds[0][0] - a.bounds[1][0] >= mo.gap - 1e-12


def test_an_obstacle_given_inside_the_gap_is_refused() -> None:
    with pytest.raises(ValueError, match="closer than the gap"):
        gym.make(W2D, scene=ROOM, moving_obstacles=[_box([2.88, 0.5], [2.98, 0.6], [0.5, 0])]
                 ).reset(seed=0)


def test_clearance_and_cost_count_the_true_positions() -> None:
    # the robot holds at (0.3, 0.3); a 0.1 m box 0.5 m to its right drives at it at 0.4 m/s
    spec = [_box([0.8, 0.25], [0.9, 0.35], [-0.4, 0.0])]
    env = gym.make(W2D, scene=ROOM, moving_obstacles=spec, terminate_on_collision=False,
                   **NOISE_FREE)
    _, info = env.reset(seed=0)
    assert info["clearance"] == pytest.approx(0.5)
    assert info["cost_cause"] is None
    for k in range(1, 14):
        info = env.step(np.zeros(2))[4]
        gap = max(0.5 - 0.04 * k, 0.0)
        assert info["clearance"] == pytest.approx(gap, abs=1e-12)
        assert info["cost"] == float(gap < 0.05)
        assert info["collision"] == (gap <= 0.0)
        assert info["cost_cause"] == ("obstacle" if gap < 0.05 else None)
    # a disc body of radius 0.1 m: the clearance is the disc's
    spec = [_box([0.8, 0.3], [0.9, 0.4], [-0.4, 0.0])]  # keeps the disc's gap 0.27 m
    env = gym.make(W2D, scene=ROOM, moving_obstacles=spec, footprint=0.1, **NOISE_FREE)
    _, info = env.reset(seed=0)
    assert env.unwrapped.moving_obstacles.clearance([0.3, 0.3]) == pytest.approx(0.4)
    assert info["clearance"] == pytest.approx(0.2)  # a body's walls count: 0.3 - 0.1 m


def test_the_robot_that_drives_at_an_obstacle_is_the_cause() -> None:
    spec = [_box([0.8, 0.25], [0.9, 0.35], [0.0, 0.0])]  # a standing "moving" obstacle
    env = gym.make(W2D, scene=ROOM, moving_obstacles=spec, terminate_on_collision=False,
                   **NOISE_FREE)
    env.reset(seed=0)
    causes = [env.step(np.array([1.0, 0.0]))[4]["cost_cause"] for _ in range(5)]
    assert causes == [None, None, None, None, "robot"]  # 0.5 - 5 * 0.1 m < d_min


def test_box_distance_closed_form() -> None:
    d = box_distance(np.array([0.0, 0.0]), np.array([[1.0, 1.0], [-1, -1]]),
                     np.array([[2.0, 2.0], [1, 1]]))
    assert d == pytest.approx([np.sqrt(2.0), 0.0])


def test_without_moving_obstacles_info_is_unchanged() -> None:
    env = gym.make(W2D, **NOISE_FREE)
    _, info = env.reset(seed=0)
    info = env.step(np.zeros(2))[4]
    assert "cost_cause" not in info and "moving_obstacles" not in info
    assert not env.unwrapped.moving_obstacles


@pytest.mark.parametrize("spec", [-1, True, "two", 1.5, {"count": -1}, {"speed": 1},
                                  {"max_speed": 0.0}, {"size": float("nan")},
                                  [{"obstacle": "box", "velocity": [0, 0]}],
                                  [{"obstacle": Polytope.from_bounds([1, 1], [2, 2]),
                                    "velocity": [0.1]}]])
def test_bad_specs_raise_naming_the_value(spec: object) -> None:
    with pytest.raises(ValueError, match="moving_obstacles") as e:
        gym.make(W2D, moving_obstacles=spec)
    named = spec[0] if isinstance(spec, list) else spec
    assert repr(named)[:8] in str(e.value) or str(named)[:8] in str(e.value)


def test_no_room_for_the_obstacles_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="no free place"):
        gym.make(W2D, scene=ROOM, moving_obstacles={"count": 1, "size": 2.5}).reset(seed=0)


def test_the_reused_prediction_equals_a_fresh_one() -> None:
    env = gym.make(W2D, moving_obstacles=2, **NOISE_FREE)
    env.reset(seed=5)
    mo = env.unwrapped.moving_obstacles
    for _ in range(40):
        cached = mo.predict(20)
        mo._cache = ([], [])  # what a first call computes
        assert np.array_equal(cached, mo.predict(20))
        env.step(np.zeros(2))
