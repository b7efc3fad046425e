"""DeePC directly on the quadcopter's rotor thrusts (``safe-deepc demo --env quadcopter``)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401
from safe_deepc_gym.cli import main
from safe_deepc_gym.data import collect_data
from safe_deepc_gym.experiments.demo import (
    DEMO_SETTINGS,
    QUAD_VELOCITY_SETTINGS,
    quad_hold_position,
    run_demo,
)

QUAD = "SafeDeePC-Quadcopter-v0"
T_MAX = 2.4525


def _run(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return run_demo(QUAD, out_dir=None, **kw)


def _assert_safe_thrust_flight(r, normalized=True):
    assert r.reached, r.summary()
    assert r.min_clearance >= r.d_min, r.summary()
    assert r.input_bound_ok and r.fallbacks == 0, r.summary()
    # the DeePC inputs are the rotor thrusts (the default: [-1, 1]^4 mapped onto them), the
    # plant inputs the thrusts in N, inside [0, T_max]^4
    assert r.inputs.shape[1] == 4
    thrust = T_MAX * (r.inputs + 1.0) / 2 if normalized else r.inputs
    np.testing.assert_allclose(r.plant_inputs, thrust, rtol=0, atol=1e-12)
    assert r.plant_inputs.min() >= 0.0 and r.plant_inputs.max() <= T_MAX
    np.testing.assert_allclose(r.plant_input_bounds, [np.zeros(4), np.full(4, T_MAX)])


def _assert_linear_demo_flight(r):
    _assert_safe_thrust_flight(r)
    # 1877 steps with the profile's velocity damping 30 (1269 with 20, which crashed at 1 mm)
    assert r.steps < 2200, r.summary()


def test_thrust_mode_in_newtons_flies_the_same():
    """The paper's units (``normalize_actions=False``): the same flight as the default's."""
    r = _run(seed=0, env_kwargs={"normalize_actions": False})
    _assert_safe_thrust_flight(r, normalized=False)
    d = _run(seed=0)
    assert r.steps == d.steps == 1877  # the documented demo flight, in either units
    np.testing.assert_allclose(d.plant_inputs, r.plant_inputs, atol=1e-8)
    np.testing.assert_allclose(d.outputs, r.outputs, atol=1e-8)


def test_thrust_mode_linear_reaches_target_safely():
    """Seed 1; seed 0 (the quadcopter's ``safe-deepc demo`` run) is in ``test_cli_quad_mode``."""
    _assert_linear_demo_flight(_run(seed=1))


@pytest.mark.long(10)
@pytest.mark.parametrize(
    "seed",
    # seed 0 is the documented nonlinear result; each flight first searches the data length
    # (246 -> 3936 samples, the suite's longest runs): seeds 1 and 2 run in CI's expensive step
    [0, pytest.param(1, marks=pytest.mark.expensive), pytest.param(2, marks=pytest.mark.expensive)],
)
def test_thrust_mode_nonlinear_reaches_target_safely(seed):
    """The same settings as on linear dynamics reach the target safely on the nonlinear model."""
    r = _run(seed=seed, env_kwargs={"dynamics": "nonlinear"})
    _assert_safe_thrust_flight(r)
    assert r.steps < DEMO_SETTINGS[QUAD]["max_steps"], r.summary()


def test_thrust_mode_plain_deepc_opt_on_linear():
    """The exact DeePC OPT (11) predictor (no least squares) flies the same on linear data."""
    r = _run(seed=0, tracker_kwargs={"predictor": "deepc"})
    _assert_safe_thrust_flight(r)


def test_thrust_mode_without_damping_fails():
    """Position tracking alone over 0.1 s of a chain of integrators diverges (why Q_other)."""
    r = _run(seed=0, tracker_kwargs={"Q_other": None, "lookahead": None}, max_steps=400)
    assert not r.reached
    assert r.fallbacks > 0 or r.min_clearance < r.d_min


def test_velocity_mode_still_available():
    r = _run(seed=0, quad_mode="velocity", max_steps=150)
    assert r.inputs.shape[1] == 3 and r.plant_inputs.shape[1] == 4
    assert not r.reached and r.safe and r.fallbacks == 0
    assert QUAD_VELOCITY_SETTINGS["velocity_loop"] and DEMO_SETTINGS[QUAD]["quad_mode"] == "thrust"


def test_quad_mode_errors():
    with pytest.raises(ValueError, match="quad_mode must be one of"):
        run_demo(QUAD, out_dir=None, quad_mode="attitude")
    with pytest.raises(ValueError, match="quadcopter only"):
        run_demo("SafeDeePC-Mecanum-v0", out_dir=None, quad_mode="thrust")
    env = gym.make(QUAD)
    with pytest.raises(ValueError, match="3-D position"):
        quad_hold_position(env, [1.0, 2.0])
    with pytest.raises(ValueError, match="must be finite and > 0"):
        quad_hold_position(env, [1.0, 0.5, 0.5], gain=0.0)


def test_thrust_data_collection_stays_near_the_start():
    """Excitation around hover with the position hold: T = 246 samples, drone within 10 cm."""
    cfg = DEMO_SETTINGS[QUAD]
    env = gym.make(QUAD)
    start = env.unwrapped.scene.start
    data = collect_data(env, cfg["T"], seed=0, dither=cfg["dither"],
                        pre_controller=quad_hold_position(env, start),
                        reset_options={"start": start})
    assert data.u.shape == (cfg["T"], 4) and data.n_experiments == 1
    assert np.max(np.abs(data.y[:, :3] - start)) < 0.1
    assert data.u.min() >= -1.0 and data.u.max() <= 1.0  # the default action units
    thrust = env.unwrapped.thrust_from_action(data.u)
    assert thrust.min() >= 0.0 and thrust.max() <= T_MAX
    # persistently exciting: the thrusts vary on every rotor
    assert np.all(thrust.std(axis=0) > 0.05)


@pytest.mark.long(4)
def test_cli_quad_mode(tmp_path, capsys, monkeypatch):
    """The quadcopter's ``safe-deepc demo`` (seed 0): the CLI's run is checked like the others."""
    import safe_deepc_gym.experiments.demo as demo

    assert main(["demo", "--env", "mecanum", "--quad-mode", "thrust", "--out",
                 str(tmp_path)]) == 2
    assert "quadcopter only" in capsys.readouterr().err
    results = []

    def recording_run_demo(*args, **kwargs):
        results.append(run_demo(*args, **kwargs))
        return results[-1]

    monkeypatch.setattr(demo, "run_demo", recording_run_demo)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert main(["demo", "--env", "quadcopter", "--quad-mode", "thrust", "--out",
                     str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "reached the target" in out and "DeePC inputs = rotor thrusts" in out
    assert {p.name for p in tmp_path.iterdir()} >= {"trajectory.png", "inputs.png"}
    assert len(results) == 1 and results[0].env_id == QUAD
    _assert_linear_demo_flight(results[0])
