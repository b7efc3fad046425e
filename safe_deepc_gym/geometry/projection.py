"""Euclidean projection onto a polytope and the distances it gives.

The projection of ``p`` onto ``Y = {y : A y <= b}`` is the solution of the small QP
``min_y 1/2 |y - p|^2  s.t.  A y <= b``; the distance of two polytopes is
``min |y_1 - y_2|  s.t.  A_1 y_1 <= b_1, A_2 y_2 <= b_2`` (metres when the sets are in metres).
Axis-aligned boxes ``[lo, hi]`` have both in closed form: ``clip(p, lo, hi)`` and the norm of
the per-axis gap ``max(lo_2 - hi_1, lo_1 - hi_2, 0)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._typing import FloatArray
from ._qp import solve_small_qp

__all__ = ["box_gap_distance", "box_point_distance", "polytope_distance", "project_onto"]


def project_onto(A: FloatArray, b: FloatArray, p: FloatArray) -> FloatArray:  # noqa: N803
    """Euclidean projection of the point ``p`` onto ``{y : A y <= b}`` (``p`` itself inside)."""
    if np.all(A @ p <= b):
        return p.copy()
    n = A.shape[1]
    return solve_small_qp(np.eye(n), -p, A, b)


def polytope_distance(A1: FloatArray, b1: FloatArray,  # noqa: N803
                      A2: FloatArray, b2: FloatArray) -> float:  # noqa: N803
    """Euclidean distance between ``{A1 y <= b1}`` and ``{A2 y <= b2}`` (0 below 1e-9)."""
    n = A1.shape[1]
    m1 = A1.shape[0]
    # variables (y1, y2): min |y1 - y2|^2  s.t. A1 y1 <= b1, A2 y2 <= b2
    D = np.hstack([np.eye(n), -np.eye(n)])
    P = D.T @ D + 1e-12 * np.eye(2 * n)
    G = np.zeros((m1 + A2.shape[0], 2 * n))
    G[:m1, :n] = A1
    G[m1:, n:] = A2
    h = np.concatenate([b1, b2])
    z = solve_small_qp(P, np.zeros(2 * n), G, h)
    dist = float(np.linalg.norm(z[:n] - z[n:]))
    return 0.0 if dist < 1e-9 else dist


def box_point_distance(lo: FloatArray, hi: FloatArray, p: FloatArray) -> Any:
    """Distance of ``p`` (``(n,)`` or ``(k, n)``) to the box ``[lo, hi]``; 0 inside."""
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    d = np.linalg.norm(gap, axis=-1)
    return float(d) if p.ndim == 1 else d


def box_gap_distance(lo1: FloatArray, hi1: FloatArray, lo2: FloatArray, hi2: FloatArray
                     ) -> float:
    """Distance between the boxes ``[lo1, hi1]`` and ``[lo2, hi2]``; 0 when they touch."""
    gap = np.maximum(np.maximum(lo2 - hi1, lo1 - hi2), 0.0)
    return float(np.linalg.norm(gap))
