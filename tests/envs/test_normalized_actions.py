"""The quadcopter's actions: ``[-1, 1]^4`` mapped onto the thrusts (default), or thrusts in N.

``normalize_actions=True`` is the default (the symmetric box the checkers recommend); the
physical thrusts ``[0, T_max]^4`` N are ``normalize_actions=False``, the paper's setting. With
the default, the declared input set, ``info["applied_action"]``, the equilibrium input and the
data-collection hold are all in the normalised units, ``info["thrust"]`` is in N in both, and
``DeePCTracker.from_env`` expresses the profile's input weight (per N^2) in the action units, so
the DeePC policy and the shield solve the same problem in either units.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.from_env import collect_env_data, read_env
from safe_deepc_gym.control.weights import affine_slope, plant_weight_in_actions
from safe_deepc_gym.data.hold import quad_hold_position
from safe_deepc_gym.envs.profiles import DEMO_SETTINGS
from safe_deepc_gym.wrappers.quad_velocity_loop import QuadVelocityLoop

QUAD = "SafeDeePC-Quadcopter-v0"
S = 2.4525 / 2  # N of thrust per action unit


def _pair(**kw):
    """(physical, default) envs."""
    return gym.make(QUAD, normalize_actions=False, **kw), gym.make(QUAD, **kw)


def test_default_is_normalised_and_the_physical_thrusts_are_an_option():
    phys, norm = (e.unwrapped for e in _pair())
    tmax = phys.robot.params.max_thrust_n
    assert tmax == 2.4525
    assert phys.normalize_actions is False and norm.normalize_actions is True
    assert phys.action_space == gym.spaces.Box(0.0, tmax, (4,), np.float32)
    assert norm.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    np.testing.assert_allclose(norm.input_set.bounds[0], -np.ones(4))
    np.testing.assert_allclose(norm.input_set.bounds[1], np.ones(4))
    for env in (phys, norm):  # the plant's box in N is the same
        np.testing.assert_allclose(env.thrust_set.bounds[0], np.zeros(4))
        np.testing.assert_allclose(env.thrust_set.bounds[1], np.full(4, tmax))
    np.testing.assert_allclose(phys.equilibrium_input, np.full(4, phys.hover_thrust_n))
    np.testing.assert_allclose(norm.equilibrium_input, np.zeros(4), atol=1e-12)  # hover
    assert norm.hover_thrust_n == phys.hover_thrust_n  # still in N
    a = np.array([-1.0, -0.5, 0.0, 1.0])
    np.testing.assert_allclose(norm.thrust_from_action(a), tmax * np.array([0, 0.25, 0.5, 1]))
    np.testing.assert_allclose(norm.action_from_thrust(norm.thrust_from_action(a)), a)
    np.testing.assert_array_equal(phys.thrust_from_action(a), a)  # identity for thrusts in N


def test_rejects_a_non_bool_option():
    with pytest.raises(ValueError, match="normalize_actions must be True or False"):
        gym.make(QUAD, normalize_actions="yes")


@pytest.mark.parametrize("dynamics", ["linear", "nonlinear"])
def test_same_flight_as_the_physical_thrusts(dynamics):
    phys, norm = _pair(dynamics=dynamics, measurement_noise_std=0.01, process_noise_std=0.01)
    (o1, i1), (o2, i2) = phys.reset(seed=5), norm.reset(seed=5)
    assert "thrust" not in i1 and "thrust" not in i2  # a reset applies no thrust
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
        # info["thrust"]: the applied thrusts in N, in both units
        np.testing.assert_array_equal(i1["thrust"], i1["applied_action"])
        np.testing.assert_allclose(i2["thrust"], i1["thrust"], atol=1e-12)
        assert i2["thrust"].dtype == np.float64 and base.thrust_set.contains(i2["thrust"])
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
    phys, norm = _pair()
    view, pview = read_env(norm), read_env(phys)
    assert view.quadcopter and pview.quadcopter
    np.testing.assert_allclose(view.equilibrium_input, np.zeros(4), atol=1e-12)
    np.testing.assert_allclose(view.input_scale, np.full(4, S))  # N per action unit
    np.testing.assert_array_equal(pview.input_scale, np.ones(4))
    assert read_env(QuadVelocityLoop(norm)).input_scale is None  # velocity commands: no map
    cfg = {**DEMO_SETTINGS[QUAD], "T": 300}
    data, pdata = collect_env_data(norm, cfg, seed=0), collect_env_data(phys, cfg, seed=0)
    assert data.u.shape == (300, 4) and np.all(np.abs(data.u) <= 1.0)
    assert data.metadata["terminations"] == 0  # the hold flies in these units
    assert np.ptp(data.u, axis=0).min() > 0.05  # excited, not saturated at one bound
    # the same experiment: the dither is a fraction of U, the hold maps its thrusts (to the
    # float32 round-off of the actions)
    np.testing.assert_allclose(norm.unwrapped.thrust_from_action(data.u), pdata.u, atol=1e-6)
    np.testing.assert_allclose(data.y, pdata.y, atol=1e-6)


def test_input_weight_in_action_units():
    assert plant_weight_in_actions(1.0, np.full(4, S)) == pytest.approx(S**2) == 1.50368906
    assert plant_weight_in_actions(2.0, None) == 2.0
    assert plant_weight_in_actions(None, np.full(4, S)) is None
    r = np.array([1.0, 2.0])
    assert plant_weight_in_actions(r, np.ones(2)) is r  # unit scale: untouched
    np.testing.assert_allclose(plant_weight_in_actions(r, np.array([2.0, 3.0])), [4.0, 18.0])
    np.testing.assert_allclose(plant_weight_in_actions(1.0, np.array([2.0, 3.0])), [4.0, 9.0])
    m = np.array([[1.0, 0.5], [0.5, 2.0]])
    np.testing.assert_allclose(plant_weight_in_actions(m, np.array([2.0, 3.0])),
                               [[4.0, 3.0], [3.0, 18.0]])
    with pytest.raises(ValueError, match=r"affinely and increasingly .* slope is \[-1.0, -1.0\]"):
        affine_slope(lambda a: -a, 2)


def test_policy_flies_the_same_in_both_units():
    """Noise-free linear: the same data, plan and QP, so the same thrusts to round-off."""
    thrusts = []
    for env in _pair():
        pol = DeePCTracker.from_env(env, seed=0)
        obs, info = env.reset(seed=0)
        th = []
        for _ in range(250):
            a, _ = pol.predict(obs, output=info["output"])
            obs, _, term, trunc, info = env.step(a)
            pol.observe(info["applied_action"], info["output"])
            th.append(info["thrust"])
            assert not (term or trunc)
        thrusts.append(np.array(th))
        np.testing.assert_allclose(pol.config.stop_input, env.unwrapped.equilibrium_input)
    assert pol.config.R == pytest.approx(S**2)  # the profile's R = 1 per N^2, per unit^2
    assert np.ptp(thrusts[0], axis=0).min() > 0.05  # a flight, not a hover
    np.testing.assert_allclose(thrusts[1], thrusts[0], atol=1e-8)


def test_a_policy_saved_in_thrust_units_does_not_load_on_the_default(tmp_path):
    phys, norm = _pair()
    path = DeePCTracker.from_env(phys, seed=0).save(tmp_path / "p.npz", env=phys)
    with pytest.raises(ValueError, match="input set U .* is not the stored one"):
        DeePCTracker.load(path, norm)


@pytest.mark.expensive
def test_deepc_policy_and_shield_fly_the_normalised_quadcopter():
    from safe_deepc_gym.experiments.demo import run_demo
    from safe_deepc_gym.wrappers import SafetyFilter

    r = run_demo(QUAD, seed=0, out_dir=None)  # the default: normalised actions
    assert r.reached and r.safe and r.input_bound_ok and r.fallbacks == 0
    assert np.all(np.abs(r.inputs) <= 1.0)
    # the plant inputs are the thrusts in N, checked against [0, T_max]^4
    assert r.plant_inputs.min() >= 0.0 and r.plant_inputs.max() <= 2.4525
    np.testing.assert_allclose(r.plant_inputs, S * (r.inputs + 1.0), atol=1e-12)
    env = SafetyFilter(gym.make(QUAD))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(100):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        assert info["clearance"] >= env.unwrapped.scene.d_min
        assert np.all(np.abs(info["safety_filter"]["applied"]) <= 1.0 + 1e-9)
        assert not (term or trunc)
