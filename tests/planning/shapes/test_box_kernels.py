"""The box grower's compiled loops: bounding boxes bit for bit, growths as the plain loops'."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning.shapes import BoxSetGrower
from safe_deepc_gym.planning.shapes.box_kernels import NOT_FINITE, tail_bounds
from safe_deepc_gym.scenes import random_scene


def _plain_bounds(cols: list[list[float]], lead: list[float]
                  ) -> tuple[list[float], list[float]] | None:
    """The bounding box as written: min/max of ``[lead[k], *cols[k]]``, sums in order."""
    s = 0.0
    for k, c in enumerate(cols):
        s = s + sum(c) + lead[k]
    if not np.isfinite(s):
        return None
    pairs = list(zip(lead, cols, strict=True))
    return [min([v, *c]) for v, c in pairs], [max([v, *c]) for v, c in pairs]


def test_tail_bounds_is_the_plain_bounding_box_bit_for_bit() -> None:
    # ties keep the lead (the sign of a zero); NaN/inf/overflow: not finite, as the ordered sums
    rng = np.random.default_rng(7)
    specials = [0.0, -0.0, np.inf, -np.inf, np.nan, 1e308, -1e308]
    for trial in range(600):
        dim = 2 if trial % 3 else 3
        y = rng.choice([-1.0, 0.0, -0.0, 1.0, 0.5], size=(int(rng.integers(1, 7)), dim))
        lead = rng.choice([-1.0, 0.0, -0.0, 0.5], size=dim)
        for arr in (y.reshape(-1), lead):
            if rng.random() < 0.3:
                arr[rng.integers(arr.size)] = rng.choice(specials)
        start = int(rng.integers(0, y.shape[0] + 1))
        lo, hi = np.empty(dim), np.empty(dim)
        got = tail_bounds(y, start, lead, lo, hi)
        want = _plain_bounds(y[start:].T.tolist(), lead.tolist())
        assert got == (want is not None)
        if want is not None:
            assert lo.tobytes() == np.array(want[0]).tobytes()
            assert hi.tobytes() == np.array(want[1]).tobytes()


@pytest.mark.parametrize(("seed", "dim"), [(4, 2), (5, 3)])
def test_grow_rows_grows_the_tails_box(seed: int, dim: int) -> None:
    """The shield's one call: the same floats as growing the stacked tail's points."""
    sc = random_scene(seed, dim=dim, n_obstacles=8)
    g = BoxSetGrower(sc, 0.01)
    rng = np.random.default_rng(seed)
    lo, hi = sc.workspace.bounds
    grown = 0
    for k in range(300):
        c = rng.uniform(lo, hi)
        y = c + rng.normal(0.0, 0.05, (int(rng.integers(1, 8)), dim))
        y[rng.random(y.shape) < 0.05] = 0.0
        p = c + rng.normal(0.0, 0.05, dim)
        start = int(rng.integers(0, y.shape[0] + 1))
        u = rng.normal(0.0, 1.0, dim + 1)  # a proposal may have more entries (a heading)
        if k % 40 == 0:
            p[k % dim] = np.nan
        code, got = g.grow_rows(y, start, p, u)
        assert (got is not None) == (code == -1)
        if not np.isfinite(p).all():  # the caller grows from the points (grow_list)
            assert got is None and code == NOT_FINITE
            continue
        want = g.grow_list(np.vstack([p[None], y[start:]]), u[:dim])
        assert (got is None) == (want is None)
        if got is not None:
            assert got.tolist() == want
            grown += 1
    assert grown > 50
