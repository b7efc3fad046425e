"""Thrust-level quadcopter DeePC under measurement noise: ``from_env`` and ``QUAD_NOISY_SETTINGS``.

``run_demo`` builds ``DeePCTracker.from_env`` at every noise level; the hand-set
``QUAD_NOISY_SETTINGS`` run when asked for (``noise_settings=True``).
"""

import warnings

import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401
from safe_deepc_gym.experiments.demo import (
    DEMO_SETTINGS,
    QUAD_NOISY_SETTINGS,
    QUAD_VELOCITY_SETTINGS,
    demo_settings,
    run_demo,
)

QUAD = "SafeDeePC-Quadcopter-v0"
T_MAX = 2.4525


def _run(noise, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env_kwargs = {"measurement_noise_std": noise, **kw.pop("env_kwargs", {})}
        return run_demo(QUAD, out_dir=None, env_kwargs=env_kwargs, **kw)


def _crashed(r):
    """Collision (clearance below d_min) or an episode ended early (left the workspace)."""
    return r.min_clearance < r.d_min or (not r.reached and r.steps < 3000)


def test_settings_selection_by_noise_level():
    assert demo_settings(QUAD) is DEMO_SETTINGS[QUAD]
    assert demo_settings(QUAD, measurement_noise_std=0.0) is DEMO_SETTINGS[QUAD]
    assert demo_settings(QUAD, measurement_noise_std=1e-3) is QUAD_NOISY_SETTINGS
    assert demo_settings(QUAD, "thrust", measurement_noise_std=1e-4) is QUAD_NOISY_SETTINGS
    assert demo_settings(QUAD, measurement_noise_std=1e-3, noise_settings=False) is \
        DEMO_SETTINGS[QUAD]
    assert demo_settings(QUAD, noise_settings=True) is QUAD_NOISY_SETTINGS
    # velocity mode and the other envs are not affected by the noise level
    assert demo_settings(QUAD, "velocity", measurement_noise_std=1e-3) is QUAD_VELOCITY_SETTINGS
    for env_id in ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0"):
        assert demo_settings(env_id, measurement_noise_std=5e-3) is DEMO_SETTINGS[env_id]
        with pytest.raises(ValueError, match="quadcopter only"):
            demo_settings(env_id, noise_settings=True)
    with pytest.raises(ValueError, match=">= 0"):
        demo_settings(QUAD, measurement_noise_std=-1.0)
    # the noise-free default keeps the paper's data length and its tuned weights
    d = DEMO_SETTINGS[QUAD]
    assert (d["T"], d["dither"]) == (246, 0.3)
    assert "output_margin" not in d["tracker"]
    assert d["tracker"]["Q_other"] == [30.0] * 3 + [30.0] * 3 + [1.0] * 3
    n = QUAD_NOISY_SETTINGS
    assert (n["T_ini"], n["N"], n["quad_mode"]) == (10, 10, "thrust")


@pytest.mark.long(10)
def test_data_driven_length_flies_under_1mm_noise():
    """The T = 246 profile crashed at 1 mm; ``from_env`` now lengthens the data by itself.

    The held-out error of all 12 outputs falls with T until 1968 samples (seed 0), and the
    quadcopter reaches its target safely without the hand-set noisy profile.
    """
    r = _run(1e-3, seed=0, noise_settings=False)
    assert r.reached and not _crashed(r), r.summary()
    assert r.min_clearance >= r.d_min, r.summary()
    assert r.summary()["autoconf"]["T"] > DEMO_SETTINGS[QUAD]["T"], r.summary()


@pytest.mark.parametrize("seed", [0, 1, pytest.param(2, marks=pytest.mark.expensive)])
def test_noisy_settings_reach_safely_at_1mm(seed):
    r = _run(1e-3, seed=seed, noise_settings=True)
    assert r.reached, r.summary()
    assert r.min_clearance >= r.d_min + 0.1, r.summary()
    assert r.input_bound_ok and r.fallbacks == 0, r.summary()
    assert r.plant_inputs.min() >= 0.0 and r.plant_inputs.max() <= T_MAX
    # moderate flight: the noise does not shake the attitude (noise-free: <= 0.11 rad)
    assert np.abs(r.outputs[:, 6:9]).max() < 0.1, r.summary()


def test_noisy_settings_reach_safely_at_0p1mm_seed0():
    """Seed 0 collided at 0.1 mm with the noise-free settings."""
    r = _run(1e-4, seed=0, noise_settings=True)
    assert r.reached and r.safe and r.fallbacks == 0, r.summary()


def test_noisy_settings_also_fly_noise_free():
    r = _run(0.0, seed=0, noise_settings=True)
    assert r.reached and r.safe and r.fallbacks == 0, r.summary()


def test_noisy_settings_5mm_seed0_reaches_safely():
    """5 mm, seed 0: no collision, no workspace exit, inputs in U, the target reached."""
    r = _run(5e-3, seed=0, noise_settings=True)
    assert not _crashed(r) and r.reached and r.input_bound_ok, r.summary()


@pytest.mark.expensive  # five flights; seed 0 runs in the default suite (above)
def test_noisy_settings_5mm_no_crash():
    """5 mm: seeds 0-4 all safe (no collision, no workspace exit), at least 4 reach."""
    rs = [_run(5e-3, seed=s, noise_settings=True) for s in range(5)]
    assert not any(_crashed(r) for r in rs), [r.summary() for r in rs]
    assert all(r.input_bound_ok for r in rs)
    assert sum(r.reached for r in rs) >= 4, [r.summary() for r in rs]


@pytest.mark.parametrize(
    "seed",
    # seeds 1 and 2 run in CI's expensive step (.ci/run)
    [0, pytest.param(1, marks=pytest.mark.expensive), pytest.param(2, marks=pytest.mark.expensive)],
)
def test_noisy_settings_nonlinear_1mm(seed):
    """Nonlinear dynamics at 1 mm (seeds 0-9 all reach, docs/online.md)."""
    r = _run(1e-3, seed=seed, env_kwargs={"dynamics": "nonlinear"}, noise_settings=True)
    assert r.reached and r.safe and r.fallbacks == 0, r.summary()


def test_cli_measurement_noise_flag(tmp_path, capsys):
    """``--measurement-noise`` reaches the env: the data's held-out error scales with it.

    The quadcopter's 1 mm flight through ``from_env`` is
    ``test_data_driven_length_flies_under_1mm_noise``; the flag is checked on the 2-D workspace,
    whose run takes a second: ten times the noise gives about ten times the held-out error.
    """
    import json

    from safe_deepc_gym.cli import main

    assert main(["demo", "--measurement-noise", "-1", "--out", str(tmp_path)]) == 2
    assert "--measurement-noise" in capsys.readouterr().err
    rmse = {}
    for noise in ("0.001", "0.01"):
        assert main(["demo", "--env", "workspace2d", "--measurement-noise", noise, "--json",
                     "--out", str(tmp_path / noise)]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["reached"] is True and summary["min_clearance_m"] >= summary["d_min_m"]
        rmse[noise] = summary["autoconf"]["validation_rmse_m"]
        # the tightening chosen from the data covers the noise
        assert summary["autoconf"]["output_margin_m"] > float(noise), summary["autoconf"]
    assert 0.0 < rmse["0.001"] and 5.0 < rmse["0.01"] / rmse["0.001"] < 20.0, rmse
