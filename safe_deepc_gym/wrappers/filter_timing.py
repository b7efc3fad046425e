"""Wall-clock timing of the safety filter, kept out of the per-step ``info``.

Gymnasium's ``check_env`` (and reproducibility) require two identical seeded steps to give
identical ``info`` dicts, so the filter's per-step times are recorded here, on the wrapper
(``SafetyFilter.timing``), never in ``info["safety_filter"]``:

* ``last``: the last step's ``{"filter_time": s, "solve_time": s}``;
* ``filter_times`` / ``solve_times``: every step's times since construction (or ``clear()``);
* ``summary()``: per quantity the count, mean, median, p95 and max in seconds.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FilterTiming"]


class FilterTiming:
    """Per-step filter and QP-solve times (s) of a :class:`~.safety_filter.SafetyFilter`."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Forget every recorded time."""
        self.filter_times: list[float] = []
        self.solve_times: list[float] = []

    @property
    def last(self) -> dict[str, float]:
        """The last step's ``{"filter_time": s, "solve_time": s}`` (zeros before any)."""
        if not self.filter_times:
            return {"filter_time": 0.0, "solve_time": 0.0}
        return {"filter_time": self.filter_times[-1], "solve_time": self.solve_times[-1]}

    def record(self, filter_time: float, solve_time: float) -> None:
        """Append one step's total filter time and the QP solve time within it."""
        self.filter_times.append(float(filter_time))
        self.solve_times.append(float(solve_time))

    def summary(self) -> dict[str, dict[str, float]]:
        """``{"filter_time": {...}, "solve_time": {...}}``: count, mean, median, p95, max (s)."""
        out: dict[str, dict[str, float]] = {}
        for name, t in (("filter_time", self.filter_times), ("solve_time", self.solve_times)):
            a = np.asarray(t, dtype=np.float64)
            if a.size == 0:
                out[name] = {"count": 0, "mean": 0.0, "median": 0.0, "p95": 0.0, "max": 0.0}
                continue
            out[name] = {"count": int(a.size), "mean": float(a.mean()),
                         "median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
                         "max": float(a.max())}
        return out
