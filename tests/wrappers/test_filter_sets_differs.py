"""FilterSets' set comparison: max |a - b| > tol, a NaN difference never counts as a change."""

from __future__ import annotations

import math
import random

import numpy as np

from safe_deepc_gym.wrappers.filter_sets import _differs


def _reference(a: list[float], b: list[float], tol: float) -> bool:
    big = False
    for x, y in zip(a, b, strict=True):
        v = abs(x - y)
        if v != v:
            return False
        big = big or v > tol
    return big


def test_differs_is_the_max_abs_difference_test() -> None:
    rng = random.Random(0)
    vals = [0.0, -0.0, 1.0, 1.0 + 1e-10, 1.0 + 2e-9, math.inf, -math.inf, math.nan, -3.0]
    for _ in range(5000):
        n = rng.randint(1, 5)
        a, b = [rng.choice(vals) for _ in range(n)], [rng.choice(vals) for _ in range(n)]
        assert _differs(a, b, 1e-9) == _reference(a, b, 1e-9)
        assert _differs(np.array(a), b, 1e-9) == _reference(a, b, 1e-9)
