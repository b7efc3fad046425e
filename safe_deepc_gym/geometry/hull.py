"""Vertex and half-space descriptions of one convex polytope (scipy's Qhull).

An H-polytope ``{y : A y <= b}`` with an interior point ``c`` has finitely many vertices;
:func:`hull_halfspaces` goes from points to unit-norm half-spaces (the convex hull) and
:func:`halfspace_vertices` back (the half-space intersection around ``c``). An axis-aligned box
``[lo, hi]`` has the ``2^n`` corners of :func:`box_corners` in closed form.
"""

from __future__ import annotations

import itertools

import numpy as np

from .._typing import FloatArray
from .errors import GeometryError

__all__ = ["box_corners", "halfspace_vertices", "hull_halfspaces"]


def hull_halfspaces(V: FloatArray) -> tuple[FloatArray, FloatArray]:  # noqa: N803
    """Unit-norm half-spaces ``(A, b)`` of the convex hull of the rows of ``V`` (``(k, n)``).

    Coplanar facets (Qhull triangulates them in 3-D) are merged.

    Raises
    ------
    GeometryError
        When there are fewer than ``n + 1`` points or they are flat or repeated.
    """
    from scipy.spatial import ConvexHull, QhullError

    n = V.shape[1]
    if V.shape[0] < n + 1:
        raise GeometryError(f"need at least {n + 1} vertices in {n}-D, got {V.shape[0]}")
    try:
        hull = ConvexHull(V)
    except QhullError as e:
        raise GeometryError(f"degenerate vertex set (flat or repeated points): {e}") from e
    eq = hull.equations  # rows [a, c] with a.y + c <= 0 inside, |a| = 1
    A = eq[:, :n]
    b = -eq[:, n]
    # Deduplicate coplanar facets (triangulated in 3-D).
    key = np.round(np.hstack([A, b[:, None]]), 10)
    _, idx = np.unique(key, axis=0, return_index=True)
    idx = np.sort(idx)
    return A[idx], b[idx]


def halfspace_vertices(A: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:  # noqa: N803
    """Vertices of ``{y : A y <= b}`` around the interior point ``c``.

    Counter-clockwise around ``c`` in 2-D; the hull's vertices, in any order, in higher
    dimensions.
    """
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    n = A.shape[1]
    hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), c)
    pts = hs.intersections
    key = np.round(pts, 10)
    _, idx = np.unique(key, axis=0, return_index=True)
    pts = pts[np.sort(idx)]
    if n == 2:
        ang = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
        pts = pts[np.argsort(ang)]
    elif pts.shape[0] > n + 1:
        pts = pts[ConvexHull(pts).vertices]
    return pts


def box_corners(lo: FloatArray, hi: FloatArray) -> FloatArray:
    """The ``2^n`` corners of the box ``[lo, hi]`` (counter-clockwise in 2-D)."""
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    if lo.size == 2:
        corners = corners[[0, 2, 3, 1]]  # (lo,lo), (hi,lo), (hi,hi), (lo,hi)
    return corners
