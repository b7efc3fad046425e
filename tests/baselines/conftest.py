"""Shared pieces of the baseline tests: the point robot of Sec. 6.1 and its input set."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data import IOData
from safe_deepc_gym.geometry import Polytope

DT = 0.1


@pytest.fixture
def diamond() -> Polytope:
    """The input set ``U = {|v_x| + |v_y| <= 1}``."""
    return Polytope(np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]), np.ones(4))


@pytest.fixture
def point_robot_data() -> IOData:
    """200 samples of ``y+ = y + dt u`` under uniform inputs in the unit box."""
    rng = np.random.default_rng(7)
    u = rng.uniform(-0.5, 0.5, size=(200, 2))
    y = np.vstack([np.zeros(2), DT * np.cumsum(u, axis=0)[:-1]]) + np.array([0.1, 0.1])
    return IOData(u, y, dt=DT)


@pytest.fixture
def close_loop() -> Callable[[Any, ArrayLike, int], FloatArray]:
    """Close the loop of a baseline controller on the point robot; returns the outputs."""

    def run(controller: Any, y0: ArrayLike, steps: int) -> FloatArray:
        y = np.asarray(y0, dtype=np.float64)
        controller.reset(y)
        ys = [y]
        for _ in range(steps):
            u = controller.control(y)
            y = y + DT * u
            controller.observe(u)
            ys.append(y)
        return np.array(ys)

    return run
