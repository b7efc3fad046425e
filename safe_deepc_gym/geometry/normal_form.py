"""The normal form every :class:`~.polytope.Polytope` is stored in, and its checks.

Half-space data ``(A, b)`` are checked (finite numbers, matching shapes, no zero row) and
scaled to unit-norm rows, ``a_i <- a_i / ||a_i||`` and ``b_i <- b_i / ||a_i||``, so that
``a_i^T y - b_i`` is the signed distance of ``y`` to facet ``i`` (in the set's units). A set
whose rows are exactly ``+-e_i`` is an axis-aligned box ``[lo, hi]``. The set is bounded iff
``A`` has rank ``n`` and some ``z >= 1`` has ``A^T z = 0`` (Stiemke's lemma, one LP).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from .._typing import BoolArray, FloatArray
from .errors import GeometryError

__all__ = ["as_float_array", "box_bounds", "box_contains", "box_rows", "box_rows_readonly",
           "check_bounded", "earliest_inside", "readonly", "unit_rows"]


def readonly(x: FloatArray) -> FloatArray:
    """``x`` itself, made read-only."""
    x.setflags(write=False)
    return x


def as_float_array(name: str, value: ArrayLike, ndim: int) -> FloatArray:
    """``value`` as a new finite float64 array with ``ndim`` axes (else :class:`GeometryError`)."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise GeometryError(f"{name} must be numeric, got {value!r}") from e
    if arr.ndim != ndim:
        raise GeometryError(
            f"{name} must be a {ndim}-D array, got shape {arr.shape}; "
            f"pass {'a matrix (m, n)' if ndim == 2 else 'a vector (m,)'}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr)).tolist()
        raise GeometryError(
            f"{name} has non-finite entries at {bad[:5]}: replace inf/nan by numbers"
        )
    return arr


def unit_rows(A: ArrayLike, b: ArrayLike, keep_unit: bool = False  # noqa: N803
              ) -> tuple[FloatArray, FloatArray]:
    """Checked ``(A, b)`` scaled to unit-norm rows.

    ``keep_unit``: when every row's norm is within ``8 eps`` of 1 (rows normalised before, e.g.
    a :meth:`~safe_deepc_gym.geometry.Polytope.to_dict`'s), ``(A, b)`` as given: dividing by
    a norm of ``1 +- eps`` again would change their last bits, so a round trip would not be exact.

    Raises
    ------
    GeometryError
        When an entry is not a finite number, the shapes disagree, ``A`` is empty or a row of
        ``A`` is zero.
    """
    A_arr = as_float_array("A", A, 2)
    b_arr = as_float_array("b", b, 1)
    if A_arr.shape[0] != b_arr.shape[0]:
        raise GeometryError(
            f"A has {A_arr.shape[0]} rows but b has {b_arr.shape[0]} entries; they must match"
        )
    if A_arr.shape[0] == 0 or A_arr.shape[1] == 0:
        raise GeometryError(
            f"A must have at least one row and one column, got shape {A_arr.shape}"
        )
    norms = np.linalg.norm(A_arr, axis=1)
    if np.any(norms < 1e-12):
        rows = np.flatnonzero(norms < 1e-12).tolist()
        raise GeometryError(
            f"rows {rows} of A are zero: drop them (0 <= b is not a constraint)"
        )
    if keep_unit and np.all(np.abs(norms - 1.0) <= 8.0 * np.finfo(np.float64).eps):
        return A_arr.copy(), b_arr.copy()  # (as_float_array may return the caller's arrays)
    return A_arr / norms[:, None], b_arr / norms


def box_rows(dim: int) -> FloatArray:
    """The ``2 dim`` rows ``+e_1, ..., +e_n, -e_1, ..., -e_n`` of a box."""
    eye = np.eye(dim)
    return np.vstack([eye, -eye])


@lru_cache(maxsize=8)
def box_rows_readonly(dim: int) -> FloatArray:
    """:func:`box_rows` built once per dimension and shared (read-only)."""
    return readonly(box_rows(dim))


def box_contains(p: FloatArray, lo: FloatArray, hi: FloatArray, tol: float) -> BoolArray:
    """``lo - tol <= p <= hi + tol`` on every axis, for points ``p (..., n)``: bool ``(...)``.

    ``lo``, ``hi``: ``(..., n)`` too (broadcasting, e.g. many boxes against many points). One
    comparison per axis and bound on the columns (a reduction over a short last axis is slower
    than these few vector operations).
    """
    n = p.shape[-1]
    inside = p[..., 0] >= lo[..., 0] - tol
    inside &= p[..., 0] <= hi[..., 0] + tol
    for k in range(1, n):
        inside &= p[..., k] >= lo[..., k] - tol
        inside &= p[..., k] <= hi[..., k] + tol
    return inside


def earliest_inside(p: FloatArray, lo: FloatArray, hi: FloatArray, tol: float, chunk: int = 16,
                    block: int = 256) -> NDArray[np.int64]:
    """Per box ``[lo_i, hi_i]`` the first point ``p_j`` in it by :func:`box_contains` (-1: none).

    ``p (N, n)``, ``lo, hi (K, n)``. The points are cut into runs of ``chunk`` consecutive ones;
    a run whose bounding box misses the box (slack ``tol``) on an axis holds no point of it (the
    same comparisons on its extreme coordinate), so only the other runs are tested point by point,
    in order: the same verdicts and the same first index as ``box_contains`` of all pairs, with a
    fraction of the comparisons when the boxes are small against the spread of the points.
    """
    N, n = p.shape
    K = lo.shape[0]
    out = np.full(K, -1, dtype=np.int64)
    if N == 0 or K == 0:
        return out
    C = -(-N // chunk)
    # pad with copies of the last point: a copy is inside iff that point is, which comes first
    pad = np.concatenate([p, np.repeat(p[-1:], C * chunk - N, axis=0)]).reshape(C, chunk, n)
    # the runs' bounds over their numbers (a NaN coordinate is in no box, and bounds no run)
    cmin, cmax = np.fmin.reduce(pad, axis=1), np.fmax.reduce(pad, axis=1)  # (C, n)
    for s in range(0, K, block):
        blo, bhi = lo[s : s + block], hi[s : s + block]
        # the runs that may hold a point of each box (cmax >= lo - tol and cmin <= hi + tol)
        meet = cmax[None, :, 0] >= blo[:, None, 0] - tol
        meet &= cmin[None, :, 0] <= bhi[:, None, 0] + tol
        for k in range(1, n):
            meet &= cmax[None, :, k] >= blo[:, None, k] - tol
            meet &= cmin[None, :, k] <= bhi[:, None, k] + tol
        # per box its first run that may hold one of its points, until one does (few rounds)
        rows = np.flatnonzero(meet.any(axis=1))
        while rows.size:
            c = meet[rows].argmax(axis=1)
            inside = box_contains(pad[c], blo[rows, None, :], bhi[rows, None, :], tol)
            hit = inside.any(axis=1)
            out[s + rows[hit]] = np.minimum(c[hit] * chunk + inside[hit].argmax(axis=1), N - 1)
            rows, c = rows[~hit], c[~hit]
            meet[rows, c] = False  # that run holds none of its points: the next one
            rows = rows[meet[rows].any(axis=1)]
    return out


def box_bounds(A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray] | None:  # noqa: N803
    """``(lo, hi)`` (new arrays) when the unit rows of ``A`` are exactly ``+-e_i``, else None."""
    n = A.shape[1]
    if A.shape[0] != 2 * n:
        return None
    # A box is exactly +/- e_i rows (after normalisation), in any order.
    order = []
    for r in box_rows(n):
        hits = np.flatnonzero(np.all(np.abs(A - r) < 1e-12, axis=1))
        if hits.size != 1:
            return None
        order.append(int(hits[0]))
    return -b[order[n:]].copy(), b[order[:n]].copy()


def check_bounded(A: FloatArray) -> None:  # noqa: N803
    """Raise :class:`GeometryError` unless ``{y : A y <= b}`` is bounded (for every ``b``)."""
    m, n = A.shape
    if np.linalg.matrix_rank(A) < n:
        raise GeometryError(
            f"unbounded polytope: the {m} rows of A span fewer than {n} "
            "directions; add constraints that close the set"
        )
    # Bounded iff some y > 0 has A^T y = 0 (Stiemke); scale-free so use y >= 1.
    res = linprog(
        np.ones(m), A_eq=A.T, b_eq=np.zeros(n), bounds=[(1.0, None)] * m, method="highs"
    )
    if res.status != 0:
        raise GeometryError(
            "unbounded polytope {y : A y <= b}: there is a direction d != 0 with A d <= 0; "
            "add constraints that close the set"
        )
