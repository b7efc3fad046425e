"""``column_bounds``: the bounding box of a few points, bit for bit the plain one."""

from __future__ import annotations

import numpy as np

from safe_deepc_gym.planning.shapes.bounds import column_bounds


def _plain_bounds(cols: list[list[float]], lead: list[float] | None
                  ) -> tuple[list[float], list[float]] | None:
    """The bounding box as written: min/max of ``[lead[k], *cols[k]]``, sums in order."""
    s = 0.0
    for k, c in enumerate(cols):
        s = s + sum(c)
        if lead is not None:
            s = s + lead[k]
    if not np.isfinite(s):
        return None
    if lead is None:
        return [min(c) for c in cols], [max(c) for c in cols]
    pairs = list(zip(lead, cols, strict=True))
    return [min([v, *c]) for v, c in pairs], [max([v, *c]) for v, c in pairs]


def test_column_bounds_is_the_plain_bounding_box_bit_for_bit() -> None:
    # ties keep the lead (the sign of a zero), NaN/inf/overflow give None as the ordered sums do
    rng = np.random.default_rng(7)
    specials = [0.0, -0.0, np.inf, -np.inf, np.nan, 1e308, -1e308]
    for trial in range(600):
        dim = 2 if trial % 3 else 3
        y = rng.choice([-1.0, 0.0, -0.0, 1.0, 0.5], size=(int(rng.integers(1, 7)), dim))
        lead = rng.choice([-1.0, 0.0, -0.0, 0.5], size=dim)
        for arr in (y.reshape(-1), lead):
            if rng.random() < 0.3:
                arr[rng.integers(arr.size)] = rng.choice(specials)
        cols, ld = y.T.tolist(), (None if trial % 5 == 0 else lead.tolist())
        got, want = column_bounds(cols, ld), _plain_bounds(cols, ld)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            assert np.array(got).tobytes() == np.array(want).tobytes()
