"""Stall detection of the safe-set tracker: solved steps that make no progress to the target.

A DeePC tracker can keep reporting "solved" while the robot stands still: e.g. noise-free data
whose numerical rank counts a few round-off directions (singular values ~1e-9 of the largest
beside a clear gap) give a predictor for which not moving is optimal. :class:`StallMonitor`
tracks *progress*: a switch to another safe set, or a decrease of the distance from the
measured position to the active set's reference by more than ``tol`` (output units, default
1 mm) below the smallest distance since the last progress. When ``steps`` consecutive *solved*
steps pass without progress (default: 1 s of the sampling time, at least 10 steps;
``TrackerConfig.stall_steps`` / ``stall_time``), the step is a stall. Fallback steps and steps
inside the target set restart the count (the former are reported as fallbacks already, the
latter have arrived). The tracker reports a stall (``StepDiagnostics.status == "stalled"``,
``stats["stalls"]``, a logged warning once per episode) and resolves it where it can
(:func:`stall_rank`): if the data's singular values show a clear gap (:func:`rank_gap`: a ratio
of at least ``1e3`` between consecutive ones) below the model's rank, the model is rebuilt
truncated at that gap, otherwise at one rank less (the least excited data direction), never
below ``n_u (T_ini + N)`` (``stats["stall_rank_cuts"]``), for ROPT only (OPT keeps ``y_ini``
hard, infeasible for a truncated model); at that floor, or for OPT, the stall is reported as
unresolved (``stats["stalls_unresolved"]``). Detection restarts after every stall.

Measured on the noise-free mecanum demo (``run_demo("SafeDeePC-Mecanum-v0", env_kwargs=
{"measurement_noise_std": 0, "process_noise_std": 0})``, seeds 0-9): 2/10 runs reached the
target without stall handling (8 stood still at the start, model rank 65 instead of 62),
10/10 with it (seven rank cuts to 62 at the 10th step; seed 4 needed 62, 61, 60).
"""

from __future__ import annotations

import math

import numpy as np

from safe_deepc_gym._typing import FloatArray

__all__ = ["GAP_RATIO", "StallMonitor", "distance", "rank_gap", "stall_rank"]

#: smallest ratio ``s_r / s_{r+1}`` of consecutive singular values that counts as a rank gap
GAP_RATIO = 1e3


def distance(p: FloatArray, r: FloatArray) -> float:
    """``||p - r||_2`` of a position and a reference (the progress measure, = ``np.linalg.norm``).

    The square root of the BLAS's ``d.dot(d)``, not of a Python sum: BLAS kernels differ in
    how they sum a short vector (OpenBLAS's SkylakeX kernel fuses the multiply-adds, its
    Haswell kernel does not), and the carrot and the stall must round as the recorded code does
    on every platform.
    """
    d = p - r
    return math.sqrt(float(d.dot(d)))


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


def stall_rank(singular_values: FloatArray, rank: int, floor: int) -> int | None:
    """The rank of the rebuild that resolves a stall, or ``None`` (module docstring).

    The rank at the data's clear gap below ``rank`` (:func:`rank_gap`), else ``rank - 1``;
    ``None`` if that is below ``floor`` (the tracker uses ``n_u (T_ini + N)``, the dimension
    of the inputs a trajectory must be free to choose).
    """
    r = rank_gap(singular_values, rank)
    r = int(rank) - 1 if r is None else r
    return r if r >= max(int(floor), 1) else None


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
