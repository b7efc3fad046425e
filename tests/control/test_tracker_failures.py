"""The tracker never fails the user: solver exceptions, uncertified solutions, NaN outputs,
stalls, SB3's evaluate_policy."""

import logging
import warnings

import numpy as np
import pytest
from tracker_cases import L1, point_data, three_boxes

from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.qp import QPSolution
from safe_deepc_gym.control.stall import StallMonitor, rank_gap, stall_rank


def _tracker(**kw):
    return DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, n_x=2, **kw)


def _walk(tr, steps, y=None):
    y = np.zeros(2) if y is None else y
    for _ in range(steps):
        a, _ = tr.predict(None, output=y)
        y = y + 0.1 * a
    return y


def test_solver_exception_is_a_counted_fallback(monkeypatch, caplog):
    tr = _tracker()
    _walk(tr, 3)  # a certified plan exists
    def boom(*a, **k):
        raise RuntimeError("solver exploded")
    monkeypatch.setattr(tr.qp, "solve", boom)
    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        a, _ = tr.predict(None, output=np.array([0.05, 0.0]))
    assert "solver_error" in caplog.text
    d = tr.last_diagnostics
    assert d.status == "solver_error" and d.fallback == "shifted" and "exploded" in d.error
    assert tr.stats["solver_errors"] == 1 and tr.stats["fallback_shifted"] == 1
    assert np.all(L1.A @ a <= L1.b + 1e-9)
    monkeypatch.setattr(tr.qp, "update", boom)  # update raising too: still no exception
    for _ in range(12):
        a, _ = tr.predict(None, output=np.array([0.05, 0.0]))
    assert tr.last_diagnostics.fallback == "stop" and np.array_equal(a, tr.stop_input)
    tr.reset()  # reset_warm_start of a broken solver is fine as well
    monkeypatch.undo()
    tr.reset()
    tr.predict(None, output=np.zeros(2))
    assert tr.last_diagnostics.status == "solved"


def test_solution_reported_solved_is_checked_independently(monkeypatch, caplog):
    tr = _tracker()
    _walk(tr, 2)
    good = tr.qp.solve()
    wrong = good.x.copy()
    wrong[:-1] += 50.0  # far outside U and the set, but "solved" with a zero residual
    fake = QPSolution(x=wrong, status="solved", found=True, primal_residual=0.0)
    monkeypatch.setattr(tr.qp, "solve", lambda *a, **k: fake)
    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        a, _ = tr.predict(None, output=np.array([0.02, 0.0]))
    assert "rejected" in caplog.text
    d = tr.last_diagnostics
    assert d.status == "rejected" and d.certificate in ("input_set", "output_set", "terminal")
    assert d.fallback is not None and tr.stats["rejected"] == 1
    assert np.all(L1.A @ a <= L1.b + 1e-9)
    beta_bad = good.x.copy()
    beta_bad[-1] = 1.5
    fake2 = QPSolution(x=beta_bad, status="solved", found=True, primal_residual=0.0)
    monkeypatch.setattr(tr.qp, "solve", lambda *a, **k: fake2)
    tr.predict(None, output=np.array([0.02, 0.0]))
    assert tr.last_diagnostics.certificate == "beta_range" and tr.stats["rejected"] == 2


@pytest.mark.parametrize("bad", [[np.nan, np.nan], [np.inf, 0.0]])
def test_invalid_output_is_a_status_and_the_stop_input(bad, caplog):
    tr = _tracker()
    _walk(tr, 3)
    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        a, _ = tr.predict(None, output=bad)
    assert "invalid output" in caplog.text
    assert np.array_equal(a, tr.stop_input) and tr.last_diagnostics.status == "invalid_output"
    assert tr.stats["invalid_output"] == 1 and np.all(np.isfinite(tr.current_theta()))
    tr.observe(a, [np.nan, 1.0])  # a NaN in observe is not pushed either
    a, _ = tr.predict(None, output=np.array([0.01, 0.0]))
    assert np.all(np.isfinite(tr.current_theta())) and tr.last_diagnostics.status == "solved"
    fresh = _tracker()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fresh.predict(None, output=bad)  # before any valid output
    assert fresh.history.y is None and fresh.stats["invalid_output"] == 1


def test_stall_is_detected_reported_and_warned_once(caplog):
    tr = _tracker(stall_steps=4)
    y = np.zeros(2)
    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        for _ in range(9):  # the robot does not move whatever the tracker asks
            tr.predict(None, output=y)
    assert tr.stats["stalls"] == 2 and caplog.text.count("no progress") == 1
    assert [d.t for d in tr.diagnostics if d.status == "stalled"] == [4, 8]
    assert tr.stats["stall_rank_cuts"] + tr.stats["stalls_unresolved"] == 2
    moving = _tracker(stall_steps=4, Q=30.0, R=0.5)  # Remark 5.2 terms: steady progress
    _walk(moving, 30)
    assert moving.stats["stalls"] == 0 and moving.active_set == 2


def test_stall_monitor_and_rank_gap():
    m = StallMonitor(3, 1e-3)
    assert [m.update(0, 1.0, True) for _ in range(4)] == [False, False, False, True]
    assert not m.update(0, 0.5, True) and not m.update(1, 0.5, True)
    assert not StallMonitor(None, 0.0).update(0, 1.0, True)
    s = np.array([1.0, 0.5, 0.2, 1e-9, 5e-10])
    assert rank_gap(s, 5) == 3 and rank_gap(s, 3) is None and rank_gap(s[:3], 3) is None
    assert stall_rank(s, 5, 2) == 3 and stall_rank(s, 3, 2) == 2 and stall_rank(s, 2, 2) is None


def test_batched_observation_and_auto_observe():
    tr = _tracker()
    a, _ = tr.predict(np.zeros((1, 4)), episode_start=np.array([True]))
    assert a.shape == (1, 2)
    tr.predict(np.array([[0.1 * a[0, 0], 0.1 * a[0, 1], 0.0, 0.0]]),
               episode_start=np.array([False]))
    np.testing.assert_array_equal(tr.history.u[-1], a[0])  # its own input, remembered
    with pytest.raises(ValueError, match="one env"):
        tr.predict(np.zeros((2, 4)))


def test_evaluate_policy_on_workspace2d_demo_tracker():
    sb3 = pytest.importorskip("stable_baselines3.common.evaluation")
    import gymnasium as gym

    from safe_deepc_gym.experiments.demo import (
        DEMO_SETTINGS,
        demo_data,
        demo_plan,
        demo_tracker,
    )

    eid = "SafeDeePC-Workspace2D-v0"
    cfg = DEMO_SETTINGS[eid]
    env = gym.make(eid, max_episode_steps=cfg["max_steps"], measurement_noise_std=0.0,
                   process_noise_std=0.0)
    tracker = demo_tracker(env, demo_data(env, cfg, seed=0),
                           demo_plan(env.unwrapped.scene, cfg, seed=0), cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "not wrapped with a Monitor"
        rewards, lengths = sb3.evaluate_policy(tracker, env, n_eval_episodes=2,
                                               return_episode_rewards=True)
    assert all(n < cfg["max_steps"] for n in lengths)  # reached: terminated on success
    assert tracker.stats["fallback_stop"] == 0 and tracker.stats["invalid_output"] == 0
    assert rewards[0] == pytest.approx(rewards[1])
