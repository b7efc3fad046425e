"""Half-space data ``(A, b)`` of a set ``{y : A y <= b}`` and its Chebyshev ball.

Every controller, planner and filter takes sets either as a :class:`~.polytope.Polytope`
(anything with ``.A`` and ``.b``) or as an ``(A, b)`` tuple. :func:`as_halfspaces` reads both,
once, with one error message; :func:`chebyshev_ball` is the one linear program for the largest
ball ``{c + r u : ||u|| <= 1}`` inside the set:

    maximise r  subject to  a_i^T c + r ||a_i|| <= b_i  (i = 1..m).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from .._typing import FloatArray

__all__ = ["as_halfspaces", "chebyshev_ball"]


def as_halfspaces(poly: Any, name: str, error: type[Exception] = ValueError,
                  *, allow_tuple: bool = True) -> tuple[FloatArray, FloatArray]:
    """``(A, b)`` as float64 arrays (``b`` flat) of a polytope or an ``(A, b)`` tuple.

    Parameters
    ----------
    poly : Polytope or (A, b)
        Anything with ``.A`` and ``.b``, or (``allow_tuple``) a pair of arrays.
    name : str
        What the caller calls the set, for the error message.
    error : exception type
        The caller's (package-owned) error type, a ``ValueError`` subclass.
    allow_tuple : bool
        Accept an ``(A, b)`` tuple.

    Raises
    ------
    error
        When ``poly`` has neither form, or ``A`` and ``b`` do not fit together.
    """
    try:
        A = np.asarray(poly.A, dtype=np.float64)
        b = np.asarray(poly.b, dtype=np.float64).ravel()
    except AttributeError:
        if allow_tuple and isinstance(poly, tuple) and len(poly) == 2:
            A = np.asarray(poly[0], dtype=np.float64)
            b = np.asarray(poly[1], dtype=np.float64).ravel()
        else:
            form = "a polytope with .A and .b or an (A, b) tuple" if allow_tuple \
                else "a polytope with .A and .b"
            raise error(f"{name} must be {form}, got {type(poly).__name__}") from None
    if A.ndim != 2 or A.shape[0] != b.shape[0] or not np.all(np.isfinite(A)):
        raise error(f"{name}: A {A.shape} and b {b.shape} are inconsistent (A must be a finite "
                    "(m, n) matrix and b hold m entries)")
    return A, b


def chebyshev_ball(A: ArrayLike, b: ArrayLike, *, row_norms: ArrayLike | None = None,
                   nonnegative: bool = False) -> tuple[FloatArray, float] | None:
    """Centre and radius of the largest ball in ``{y : A y <= b}`` (one HiGHS LP).

    Parameters
    ----------
    A, b : array_like
        The half-spaces, ``A`` of shape ``(m, n)``.
    row_norms : array_like, optional
        ``||a_i||``; ``None`` takes the rows as unit vectors (as :class:`Polytope` stores them).
    nonnegative : bool
        Constrain ``r >= 0`` (an empty set is then infeasible instead of a negative radius).

    Returns
    -------
    (centre, radius) or None
        ``None`` when the LP has no solution (an empty set with ``nonnegative``).
    """
    A = np.asarray(A, dtype=np.float64)
    m, n = A.shape
    col = np.ones((m, 1)) if row_norms is None else np.asarray(row_norms, dtype=np.float64)[:, None]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=np.hstack([A, col]), b_ub=b,
                  bounds=[(None, None)] * n + [(0, None) if nonnegative else (None, None)],
                  method="highs")
    if res.status != 0 or res.x is None:
        return None
    return np.asarray(res.x[:n], dtype=np.float64), float(res.x[n])
