"""Tests of the filter's episode memory: initial trajectory, plan, fallback chain."""

from __future__ import annotations

import numpy as np

from safe_deepc_gym.wrappers.filter_episode import FilterEpisode


def test_history_starts_at_rest_and_shifts() -> None:
    stop = np.array([0.0, 0.5])
    ep = FilterEpisode(T_ini=3, N=4, n_y=2, stop_input=stop)
    assert ep.y is None
    y0 = np.array([1.0, 2.0])
    ep.reset(y0)
    np.testing.assert_array_equal(ep.theta, np.r_[np.tile(stop, 3), np.tile(y0, 3)])
    ep.push(np.array([0.1, 0.2]), np.array([3.0, 4.0]))
    np.testing.assert_array_equal(ep.theta[:6], [0.0, 0.5, 0.0, 0.5, 0.1, 0.2])
    np.testing.assert_array_equal(ep.theta[6:], [1.0, 2.0, 1.0, 2.0, 3.0, 4.0])
    ep.replace_output(np.array([5.0, 6.0]))
    np.testing.assert_array_equal(ep.theta[-2:], [5.0, 6.0])
    np.testing.assert_array_equal(ep.y, [5.0, 6.0])


def test_fallback_chain_shifts_the_plan_then_stops() -> None:
    N = 4  # noqa: N806
    ep = FilterEpisode(T_ini=2, N=N, n_y=2, stop_input=np.zeros(2))
    ep.reset(np.zeros(2))
    assert ep.fallback()[1] == "stop"
    u = np.arange(2.0 * N).reshape(N, 2)
    y = np.arange(2.0 * N).reshape(N, 2) / 10
    ep.keep(u, y)
    p = np.array([-1.0, -1.0])
    np.testing.assert_array_equal(ep.tail(p), np.vstack([p, y]))
    kinds = []
    for k in range(1, N):
        v, kind = ep.fallback()
        kinds.append(kind)
        np.testing.assert_array_equal(v, u[k])
        np.testing.assert_array_equal(ep.tail(p), np.vstack([p, y[k:]]))
    assert kinds == ["shifted"] * (N - 1)
    v, kind = ep.fallback()
    assert kind == "stop" and not v.any()


def test_history_shift_with_other_input_and_output_sizes() -> None:
    rng = np.random.default_rng(1)
    for nu, ny in ((2, 2), (2, 3), (3, 2)):
        ep = FilterEpisode(T_ini=4, N=3, n_y=ny, stop_input=np.zeros(nu))
        ep.reset(rng.standard_normal(ny))
        ref = ep.theta.copy()
        for _ in range(6):
            u, y = rng.standard_normal(nu), rng.standard_normal(ny)
            U, Y = ref[: 4 * nu].reshape(4, nu), ref[4 * nu:].reshape(4, ny)  # noqa: N806
            ref = np.r_[np.vstack([U[1:], u]).ravel(), np.vstack([Y[1:], y]).ravel()]
            ep.push(u, y)
            assert ep.theta.tobytes() == ref.tobytes()


def test_tail_rows_are_the_tail_after_the_point() -> None:
    ep = FilterEpisode(T_ini=2, N=4, n_y=2, stop_input=np.zeros(2))
    ep.reset(np.zeros(2))
    p = np.array([0.5, -0.0])
    assert ep.tail_rows() == (None, 0)
    y = np.array([[0.0, 1.0], [0.7, -2.0], [0.1, 0.0], [0.2, 3.0]])
    ep.keep(np.zeros((4, 2)), y)
    for _ in range(6):
        rows, start = ep.tail_rows()
        assert rows is not None
        assert np.vstack([p[None], rows[start:]]).tobytes() == ep.tail(p).tobytes()
        ep.fallback()
