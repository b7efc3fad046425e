"""Shared cases of the control tests: a point robot, random LTI systems, three boxes."""

from types import SimpleNamespace

import numpy as np

from safe_deepc_gym.data import IOData, excitation_signal
from safe_deepc_gym.geometry import Polytope

DT = 0.1
L1 = Polytope(np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]), np.ones(4))


def simulate(A, B, C, D, us, x0=None):
    x = np.zeros(A.shape[0]) if x0 is None else np.array(x0, float)
    ys = []
    for u in us:
        ys.append(C @ x + D @ u)
        x = A @ x + B @ u
    return np.array(ys), x


def random_system(seed, nx=3, nu=2, ny=2, D=False):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((nx, nx))
    A = 0.9 * M / max(abs(np.linalg.eigvals(M)))
    B = rng.standard_normal((nx, nu))
    C = rng.standard_normal((ny, nx))
    Dm = rng.standard_normal((ny, nu)) if D else np.zeros((ny, nu))
    return A, B, C, Dm


def point_data(T=200, seed=0, noise=0.0):
    us = excitation_signal(L1, T, "uniform", seed=seed)
    ys = np.cumsum(np.vstack([np.zeros((1, 2)), DT * us[:-1]]), axis=0)
    if noise:
        ys = ys + noise * np.random.default_rng(seed + 1).standard_normal(ys.shape)
    return IOData(us, ys, DT)


def three_boxes():
    return SimpleNamespace(
        sets=[
            Polytope.from_bounds([-0.1, -0.1], [1.0, 0.3]),
            Polytope.from_bounds([0.8, -0.1], [1.1, 1.0]),
            Polytope.from_bounds([0.9, 0.85], [1.0, 0.95]),
        ],
        references=np.array([[0.9, 0.1], [0.95, 0.9]]),
    )
