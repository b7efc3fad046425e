"""BrakingCertificate.rejects: a failed check shown by one row, never a check that passes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.wrappers import SafetyFilter


def _filter() -> SafetyFilter:
    f = SafetyFilter(gym.make("SafeDeePC-Mecanum-v0", measurement_noise_std=0.0))
    f.reset(seed=0)
    for _ in range(5):
        f.step(np.array([0.1, 0.05]))
    return f


def test_rejects_only_proposals_whose_check_fails() -> None:
    f = _filter()
    cert, th = f.certificate, f.initial_trajectory
    assert f.sets.h is not None
    rng = np.random.default_rng(0)
    shown = {True: 0, False: 0}
    for _ in range(400):
        u = rng.uniform(-0.6, 0.6, 2)
        h = f.sets.h + rng.normal(0.0, 0.2, f.sets.h.size)
        verdict = cert.check(th, u, h)  # leaves the hint of this check
        u2 = u + rng.normal(0.0, 0.01, 2)  # the next step's proposal, nearby
        rejected = cert.rejects(th, u2, h)
        ok = cert.check(th, u2, h)
        assert not (rejected and ok)  # a rejection is always a failed check
        if rejected:
            shown[verdict] += 1
    assert shown[False] > 100  # most failed checks are shown by the last one's row
    assert shown[True] == 0  # no hint after a check that passed


def test_a_row_on_the_tolerance_is_not_rejected() -> None:
    """A violation within the rounding margin of the tolerance shows nothing."""
    f = _filter()
    cert, th, u = f.certificate, f.initial_trajectory, np.array([0.5, 0.5])
    assert f.sets.h is not None
    h = f.sets.h.copy()
    h[0] = 0.05  # the upper x face behind the robot: the candidate leaves the set
    assert not cert.check(th, u, h)
    assert cert.hint is not None
    row, c, k = cert.hint[:3]
    assert k >= 0  # an output row: move its facet onto the tolerance
    h[k] = float(row @ np.concatenate([th, u]) + c) - cert.tol  # the row at tol (to rounding)
    assert not cert.rejects(th, u, h)
    h[k] -= 1e-6  # clearly beyond
    assert cert.rejects(th, u, h)
    assert not cert.check(th, u, h)


def test_nan_and_inf_are_never_rejected() -> None:
    f = _filter()
    cert, th, u = f.certificate, f.initial_trajectory, np.array([0.5, 0.5])
    assert f.sets.h is not None
    assert not cert.check(th, u, f.sets.h - 10.0)
    assert cert.hint is not None
    for bad in (np.nan, np.inf):
        th_bad = th.copy()
        th_bad[0] = bad
        assert not cert.rejects(th_bad, u, f.sets.h - 10.0)
