"""``normalize_actions=True``: the quadcopter's actions in [-1, 1]^4, mapped onto the thrusts.

The physical thrusts stay the default (the paper's setting); with the option, the declared input
set, ``info["applied_action"]``, the equilibrium input and the data-collection hold are all in
the normalised units, so ``DeePCTracker.from_env`` and ``SafetyFilter`` work unchanged.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.control.from_env import collect_env_data, read_env
from safe_deepc_gym.data.hold import quad_hold_position
from safe_deepc_gym.envs.profiles import DEMO_SETTINGS
from safe_deepc_gym.wrappers.quad_velocity_loop import QuadVelocityLoop

QUAD = "SafeDeePC-Quadcopter-v0"


def _pair(**kw):
    return gym.make(QUAD, **kw), gym.make(QUAD, normalize_actions=True, **kw)


def test_spaces_input_set_and_equilibrium():
    phys, norm = (e.unwrapped for e in _pair())
    tmax = phys.robot.params.max_thrust_n
    assert phys.normalize_actions is False and norm.normalize_actions is True
    assert phys.action_space == gym.spaces.Box(0.0, tmax, (4,), np.float32)
    assert norm.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    np.testing.assert_allclose(norm.input_set.bounds[0], -np.ones(4))
    np.testing.assert_allclose(norm.input_set.bounds[1], np.ones(4))
    np.testing.assert_allclose(phys.equilibrium_input, np.full(4, phys.hover_thrust_n))
    np.testing.assert_allclose(norm.equilibrium_input, np.zeros(4), atol=1e-12)  # hover
    assert norm.hover_thrust_n == phys.hover_thrust_n  # still in N
    a = np.array([-1.0, -0.5, 0.0, 1.0])
    np.testing.assert_allclose(norm.thrust_from_action(a), tmax * np.array([0, 0.25, 0.5, 1]))
    np.testing.assert_allclose(norm.action_from_thrust(norm.thrust_from_action(a)), a)
    np.testing.assert_array_equal(phys.thrust_from_action(a), a)  # identity by default


def test_rejects_a_non_bool_option():
    with pytest.raises(ValueError, match="normalize_actions must be True or False"):
        gym.make(QUAD, normalize_actions="yes")


@pytest.mark.parametrize("dynamics", ["linear", "nonlinear"])
def test_same_flight_as_the_physical_thrusts(dynamics):
    phys, norm = _pair(dynamics=dynamics, measurement_noise_std=0.01, process_noise_std=0.01)
    (o1, i1), (o2, i2) = phys.reset(seed=5), norm.reset(seed=5)
    rng = np.random.default_rng(5)
    base = norm.unwrapped
    for _ in range(60):
        a = rng.uniform(-1.2, 1.2, 4)  # some outside [-1, 1]: clipped
        o1, r1, t1, _, i1 = phys.step(base.thrust_from_action(a))
        o2, r2, t2, _, i2 = norm.step(a)
        np.testing.assert_allclose(i2["output"], i1["output"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(o2, o1, atol=1e-5)
        assert (r1 == pytest.approx(r2, abs=1e-6)) and t1 == t2
        u = i2["applied_action"]
        assert np.all(np.abs(u) <= 1.0) and i2["action_clipped"] == bool(np.any(np.abs(a) > 1))
        np.testing.assert_allclose(base.thrust_from_action(u), i1["applied_action"], atol=1e-12)
        if t1:
            break


def test_hold_and_velocity_loop_speak_the_action_units():
    phys, norm = _pair()
    _, info = norm.reset(seed=0)
    y = np.asarray(info["output"]) + np.r_[0.1, -0.2, 0.05, np.zeros(9)]
    anchor = norm.unwrapped.scene.start
    u_n = quad_hold_position(norm, anchor)(y)
    u_p = quad_hold_position(phys, anchor)(y)
    np.testing.assert_allclose(norm.unwrapped.thrust_from_action(u_n), u_p, atol=1e-12)
    v1, v2 = QuadVelocityLoop(phys), QuadVelocityLoop(norm)
    v1.reset(seed=1), v2.reset(seed=1)
    for _ in range(20):
        _, _, _, _, j1 = v1.step(np.array([0.3, 0.0, 0.1]))
        _, _, _, _, j2 = v2.step(np.array([0.3, 0.0, 0.1]))
    np.testing.assert_allclose(j2["thrust"], j1["thrust"], atol=1e-9)
    np.testing.assert_allclose(j2["output"], j1["output"], atol=1e-9)


def test_from_env_reads_and_collects_in_action_units():
    env = gym.make(QUAD, normalize_actions=True)
    view = read_env(env)
    assert view.quadcopter
    np.testing.assert_allclose(view.equilibrium_input, np.zeros(4), atol=1e-12)
    data = collect_env_data(env, {**DEMO_SETTINGS[QUAD], "T": 300}, seed=0)
    assert data.u.shape == (300, 4) and np.all(np.abs(data.u) <= 1.0)
    assert data.metadata["terminations"] == 0  # the hold flies in these units
    assert np.ptp(data.u, axis=0).min() > 0.05  # excited, not saturated at one bound


@pytest.mark.expensive
def test_deepc_policy_and_shield_fly_the_normalised_quadcopter():
    from safe_deepc_gym.experiments.demo import run_demo
    from safe_deepc_gym.wrappers import SafetyFilter

    r = run_demo(QUAD, seed=0, out_dir=None, env_kwargs={"normalize_actions": True})
    assert r.reached and r.safe and r.input_bound_ok and r.fallbacks == 0
    assert np.all(np.abs(r.plant_inputs) <= 1.0)
    env = SafetyFilter(gym.make(QUAD, normalize_actions=True))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(100):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        assert info["clearance"] >= env.unwrapped.scene.d_min
        assert np.all(np.abs(info["safety_filter"]["applied"]) <= 1.0 + 1e-9)
        assert not (term or trunc)
