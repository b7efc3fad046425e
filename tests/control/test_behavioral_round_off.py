"""BehavioralModel: a round-off output channel adds no rank."""

from __future__ import annotations

import numpy as np


def test_round_off_channel_adds_no_rank():
    # an output channel of pure round-off (a quadcopter's yaw that never moves) must not be
    # blown up to unit size by the RMS normalisation
    from safe_deepc_gym.control import BehavioralModel
    from safe_deepc_gym.data import IOData

    rng = np.random.default_rng(0)
    A = np.array([[1.0, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [0.1]])
    x = np.zeros(2)
    us, ys = rng.uniform(-1, 1, (120, 1)), []
    for u in us:
        ys.append(x.copy())
        x = A @ x + B @ u
    y = np.array(ys)
    y_off = np.hstack([y, 1e-17 * rng.standard_normal((120, 1))])
    ref = BehavioralModel(IOData(us, y, 0.1), 3, 4)
    m = BehavioralModel(IOData(us, y_off, 0.1), 3, 4)
    assert m.rank == ref.rank
    assert m.y_scale[2] == 1.0
