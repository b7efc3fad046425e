"""The tracker against moving obstacles: the forecast check, waiting, evading, bad forecasts."""

from types import SimpleNamespace

import numpy as np
import pytest
from tracker_cases import DT, L1, point_data

from safe_deepc_gym.control import DeePCTracker, TrackerConfigError
from safe_deepc_gym.control.moving import (
    ObstacleForecast,
    SequencePredictor,
    candidate_sequences,
    forecast_clearance,
)
from safe_deepc_gym.geometry import Polytope

D_MIN = 0.05
HALF = 0.1  # the obstacle's half side (m)


def _chain(width: float) -> SimpleNamespace:
    """A straight chain along x from (0, 0) to the target at (2, 0)."""
    return SimpleNamespace(sets=[Polytope.from_bounds([-0.2, -width], [2.2, width]),
                                 Polytope.from_bounds([1.9, -0.1], [2.1, 0.1])],
                           references=np.array([[2.0, 0.0]]))


class _Cart:
    """A box of half side ``HALF`` at ``c0 + v t`` (exact forecast, like the env's)."""

    def __init__(self, c0, v):
        self.c0, self.v, self.t = np.asarray(c0, float), np.asarray(v, float), 0

    def center(self, t):
        return self.c0 + self.v * DT * t

    def boxes(self, n):
        c = np.array([self.center(self.t + k) for k in range(n + 1)])[:, None, :]
        return c - HALF, c + HALF

    def clearance(self, p):
        return float(forecast_clearance(p[None], *(b[:1] for b in self.boxes(0)))[0])


def _loop(tr, cart, steps=120):
    """Closed loop of the point robot ``p+ = p + dt u``; the smallest true clearance."""
    p, tr_min, reached = np.zeros(2), np.inf, False
    tr.reset()
    for t in range(steps):
        cart.t = t
        u = tr(p)
        p = p + DT * u
        cart.t = t + 1
        tr_min = min(tr_min, cart.clearance(p))
        if np.max(np.abs(p - [2.0, 0.0])) <= 0.1 + 1e-9:
            reached = True
            break
    return tr_min, reached


def _tracker(plan, cart=None, **kw):
    fc = None if cart is None else ObstacleForecast(cart.boxes, d_min=D_MIN)
    return DeePCTracker(point_data(200), plan, T_ini=3, N=10, input_set=L1, Q=1.0, R=0.1,
                        n_x=2, obstacle_forecast=fc, **kw)


def test_crossing_cart_the_policy_waits_then_reaches():
    plan = _chain(0.3)
    # a cart crossing the chain at x = 1 drives into the robot's path without a forecast
    blind, _ = _loop(_tracker(plan), _Cart([1.0, 0.6], [0.0, -0.5]))
    assert blind < D_MIN
    cart = _Cart([1.0, 0.6], [0.0, -0.5])
    tr = _tracker(plan, cart)
    clear, reached = _loop(tr, cart)
    assert clear >= D_MIN and reached
    assert tr.stats["waits"] > 0
    assert "waiting" in {d.status for d in tr.diagnostics}


def test_head_on_cart_the_policy_evades_then_reaches():
    plan = _chain(0.8)
    blind, _ = _loop(_tracker(plan), _Cart([2.0, 0.0], [-0.5, 0.0]), steps=200)
    assert blind < D_MIN
    cart = _Cart([2.0, 0.0], [-0.5, 0.0])
    tr = _tracker(plan, cart)
    clear, reached = _loop(tr, cart, steps=200)
    assert clear >= D_MIN and reached
    assert tr.stats["evasions"] > 0
    ev = [d for d in tr.diagnostics if d.status == "evading"]
    assert ev and all(d.predicted_inputs is not None for d in ev)
    # every evading plan stays in the chain's sets (clear of the walls)
    for d in ev:
        y = d.predicted_outputs
        assert np.all(np.abs(y[:, 1]) <= 0.8 + 1e-6) and np.all(y[:, 0] >= -0.2 - 1e-6)


def test_a_far_forecast_changes_nothing_and_no_forecast_has_no_counters():
    plan = _chain(0.3)
    far = _Cart([1.0, 50.0], [0.0, 0.0])
    a, b = _tracker(plan), _tracker(plan, far)
    assert "waits" not in a.stats and b.stats["waits"] == 0 and b.stats["evasions"] == 0
    pa = pb = np.zeros(2)
    for _ in range(30):
        ua, ub = a(pa), b(pb)
        assert np.array_equal(ua, ub)
        pa, pb = pa + DT * ua, pb + DT * ub
    assert [d.status for d in a.diagnostics] == [d.status for d in b.diagnostics]


@pytest.mark.parametrize("boxes, match", [
    (lambda n: (np.zeros((n, 1, 2)), np.ones((n, 1, 2))), r"shape \(11, m, 2\)"),
    (lambda n: (np.zeros((n + 1, 1, 3)), np.ones((n + 1, 1, 3))), r"got shapes \(11, 1, 3\)"),
    (lambda n: (np.ones((n + 1, 1, 2)), np.zeros((n + 1, 1, 2))), "lo <= hi"),
    (lambda n: None, "must return"),
])
def test_a_forecast_of_the_wrong_shape_is_refused_when_built(boxes, match):
    with pytest.raises(TrackerConfigError, match=match):
        DeePCTracker(point_data(200), _chain(0.3), T_ini=3, N=10, input_set=L1, n_x=2,
                     obstacle_forecast=ObstacleForecast(boxes, d_min=D_MIN))


def test_bad_forecast_arguments_are_refused():
    with pytest.raises(TrackerConfigError, match="callable"):
        ObstacleForecast(3, d_min=0.1)  # type: ignore[arg-type]
    with pytest.raises(TrackerConfigError, match="d_min must be a finite distance"):
        ObstacleForecast(lambda n: None, d_min=-1.0)
    def not_ready(n):
        raise AttributeError("no obstacles before the env's reset")

    with pytest.raises(TrackerConfigError, match=r"failed when called once .*before the env"):
        DeePCTracker(point_data(200), _chain(0.3), T_ini=3, N=10, input_set=L1, n_x=2,
                     obstacle_forecast=ObstacleForecast(not_ready, d_min=0.1))
    with pytest.raises(TrackerConfigError, match="must be an ObstacleForecast"):
        DeePCTracker(point_data(200), _chain(0.3), T_ini=3, N=10, input_set=L1, n_x=2,
                     obstacle_forecast=lambda n: None)


def test_a_forecast_that_fails_later_never_raises_out_of_predict():
    cart, broken = _Cart([1.0, 5.0], [0.0, 0.0]), []

    def boxes(n):  # right when the tracker is built, the wrong shape afterwards
        return (np.zeros((2, 1, 2)), np.ones((2, 1, 2))) if broken else cart.boxes(n)

    tr = DeePCTracker(point_data(200), _chain(0.3), T_ini=3, N=10, input_set=L1, n_x=2,
                      obstacle_forecast=ObstacleForecast(boxes, d_min=D_MIN))
    broken.append(True)
    u = tr(np.zeros(2))
    d = tr.last_diagnostics
    assert d.status == "internal_error" and "shape (11, m, 2)" in d.error
    assert u.shape == (2,) and tr.stats["internal_errors"] == 1 and d.fallback is not None


def test_sequence_predictor_is_the_integrator_and_candidates_are_in_U():
    tr = _tracker(_chain(0.3))
    sp = SequencePredictor(tr.aff)
    tr.reset()
    tr(np.array([0.3, 0.1]))  # a history at rest at (0.3, 0.1)
    seqs = candidate_sequences(L1, np.zeros(2), 10)
    assert np.array_equal(seqs[0], np.zeros((10, 2)))
    assert np.all(np.abs(seqs).sum(axis=2) <= 1.0 + 1e-12) and len(seqs) > 20
    y = sp.outputs(tr.current_theta(), seqs)
    want = np.array([0.3, 0.1]) + DT * np.cumsum(seqs, axis=1)
    assert np.allclose(y, want, atol=1e-6)


def test_from_env_reads_the_forecast_of_an_env_with_moving_obstacles():
    import gymnasium as gym

    from safe_deepc_gym.control.from_env import read_env

    assert read_env(gym.make("SafeDeePC-Workspace2D-v0")).forecast is None
    env = gym.make("SafeDeePC-Workspace2D-v0", moving_obstacles=2)
    env.reset(seed=3)
    fc = read_env(env).forecast
    mo = env.unwrapped.moving_obstacles
    assert fc is not None and fc.d_min == env.unwrapped.scene.d_min and fc.radius == 0.0
    lo, hi = fc.read(5, 2)
    offsets = mo.predict(5)
    assert lo.shape == (6, 2, 2)
    for k in range(6):  # the boxes at t + k are the obstacles at the env's own prediction
        for i, s in enumerate(mo.polytopes(offsets[k])):
            assert np.allclose(lo[k, i], s.bounds[0]) and np.allclose(hi[k, i], s.bounds[1])
    env.step(np.zeros(2))  # the forecast follows the env
    assert np.allclose(fc.read(0, 2)[0][0], [s.bounds[0] for s in mo.polytopes()])
