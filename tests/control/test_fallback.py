"""The fallback chain: shifted certified sequence, then the stop input."""

import numpy as np

from safe_deepc_gym.control.fallback import FallbackChain


def test_chain_order_and_counters():
    fb = FallbackChain([0.0, 0.0])
    u, kind = fb.next()  # no plan yet
    assert kind == "stop" and fb.n_stop == 1
    plan = np.arange(6.0).reshape(3, 2)
    fb.accept(plan)
    assert [fb.next()[1] for _ in range(3)] == ["shifted", "shifted", "stop"]
    fb.accept(plan)
    np.testing.assert_array_equal(fb.next()[0], plan[1])
    np.testing.assert_array_equal(fb.next()[0], plan[2])
    np.testing.assert_array_equal(fb.next()[0], [0.0, 0.0])
    assert fb.n_shifted == 4 and fb.n_stop == 3 and fb.n_fallbacks == 7
    fb.reset()
    assert fb.plan is None and fb.n_fallbacks == 7


def test_horizon_limits_the_shift():
    fb = FallbackChain([1.0], horizon=2)
    fb.accept(np.zeros((5, 1)), outputs=np.ones((5, 2)))
    assert fb.plan_outputs is not None
    assert [fb.next()[1] for _ in range(2)] == ["shifted", "stop"]
    u, _ = fb.next()
    u[0] = 7.0  # a copy
    np.testing.assert_array_equal(fb.stop_input, [1.0])
