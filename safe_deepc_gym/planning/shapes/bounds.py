"""The bounding box of a few points as Python floats: the box sets' seeds.

The box grower of the safety filter (:class:`~.box.BoxSetGrower`) grows each set from the
bounding box of the points that must stay inside it (the current output and the rest of the
certified plan), every step; for a few points Python's ``min``/``max`` on lists are cheaper than
numpy's reductions and give the same values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["column_bounds"]


def column_bounds(cols: list[list[float]], lead: Sequence[float] | None = None
                  ) -> tuple[list[float], list[float]] | None:
    """Per-axis ``(min, max)`` of the columns ``cols[k]`` (Python floats; None: not finite).

    With ``lead``, of ``[lead[k], *cols[k]]`` (without the list): ``lead[k]`` unless an entry is
    smaller (larger), so a tie keeps the lead, as Python's ``min`` over that list (numpy's value,
    the first). The finiteness test sums the columns, and the lead after each, in order. Two
    columns with a lead (the shield's 2-D tail, every step) take the same operations unrolled.
    """
    s = 0.0
    if lead is None:
        for c in cols:
            s += sum(c)
        return (list(map(min, cols)), list(map(max, cols))) if math.isfinite(s) else None
    if len(cols) == 2:
        (c0, c1), (v0, v1) = cols, lead
        a0, b0, a1, b1 = min(c0), max(c0), min(c1), max(c1)
        if not math.isfinite(s + sum(c0) + v0 + sum(c1) + v1):  # the loop's order
            return None
        return ([a0 if a0 < v0 else v0, a1 if a1 < v1 else v1],
                [b0 if b0 > v0 else v0, b1 if b1 > v1 else v1])
    lo, hi = [], []
    for c, v in zip(cols, lead, strict=True):
        a, b = min(c), max(c)
        lo.append(a if a < v else v)
        hi.append(b if b > v else v)
        s = s + sum(c) + v
    return (lo, hi) if math.isfinite(s) else None
