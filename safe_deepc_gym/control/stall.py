"""Stall detection of the safe-set tracker: solved steps that make no progress to the target.

A DeePC tracker can keep reporting "solved" while the robot stands still: e.g. noise-free data
whose numerical rank counts a few round-off directions (singular values ~1e-9 of the largest
beside a clear gap) give a predictor for which not moving is optimal. :class:`StallMonitor`
tracks *progress*: a switch to another safe set, or a decrease of the distance from the
measured position to the active set's reference by more than ``tol`` (output units, default
1 mm) below the smallest distance since the last progress. When ``steps`` (default 10)
consecutive *solved* steps pass without progress, the step is a stall (fallback steps restart
the count: they are reported as fallbacks already). The tracker then reports it
(``StepDiagnostics.status == "stalled"``, ``stats["stalls"]``, a ``RuntimeWarning`` once per
episode) and resolves it where it can: if the data's singular values show a clear gap
(:func:`rank_gap`: a ratio of at least ``1e3`` between consecutive ones) below the model's
rank, the model is rebuilt truncated at that gap (``stats["stall_rank_cuts"]``); otherwise the
stall is reported as unresolved (``stats["stalls_unresolved"]``) and detection restarts.
"""

from __future__ import annotations

import numpy as np

from safe_deepc_gym._typing import FloatArray

__all__ = ["GAP_RATIO", "StallMonitor", "rank_gap"]

#: smallest ratio ``s_r / s_{r+1}`` of consecutive singular values that counts as a rank gap
GAP_RATIO = 1e3


def rank_gap(singular_values: FloatArray, rank: int, ratio: float = GAP_RATIO) -> int | None:
    """The rank ``r < rank`` at the largest gap ``s_r / s_{r+1} >= ratio``, or ``None``.

    Parameters
    ----------
    singular_values : ndarray
        Descending singular values of the data.
    rank : int
        The model's current rank (only ranks below it are candidates).
    ratio : float
        Smallest gap that counts.
    """
    s = np.asarray(singular_values, dtype=np.float64)[: int(rank)]
    if s.size < 2 or not np.all(s > 0):
        return None
    gaps = s[:-1] / s[1:]
    k = int(np.argmax(gaps))
    return k + 1 if gaps[k] >= ratio else None


class StallMonitor:
    """Counts solved steps without progress toward the active set's reference (module doc).

    Parameters
    ----------
    steps : int or None
        Solved steps without progress that make a stall; ``None`` disables detection.
    tol : float
        Smallest decrease of the distance to the reference that counts as progress.
    """

    def __init__(self, steps: int | None, tol: float) -> None:
        self.steps = steps
        self.tol = float(tol)
        self.reset()

    def reset(self) -> None:
        """Forget the progress record (a new episode or a resolved stall)."""
        self._set: int | None = None
        self._best = float("inf")
        self._count = 0

    def update(self, active: int, distance: float, solved: bool) -> bool:
        """Record a step; return whether it completes a stall (the count then restarts)."""
        if self.steps is None:
            return False
        if not solved:
            self._count = 0
            return False
        if active != self._set or distance < self._best - self.tol:
            self._set, self._best, self._count = active, distance, 0
            return False
        self._count += 1
        if self._count >= self.steps:
            self._count = 0
            self._best = distance
            return True
        return False
