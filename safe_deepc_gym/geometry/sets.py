"""Light convex sets for the safe-set chain: boxes and H-polytopes with their vertices and edges.

Algorithm 2 builds many candidate sets and Algorithm 3 tests neighbours for intersection; only
the sets that are kept become validated :class:`~.polytope.Polytope` objects. The light sets here
carry what those tests need:

* :class:`BoxSet` - an axis-aligned box ``{y : lo <= y <= hi}``, i.e. ``[I; -I] y <= [hi; -lo]``;
* :class:`HSet` - a bounded ``{y : A y <= b}`` with unit rows, its vertices (every ``n x n``
  subsystem solved at once, :func:`enumerate_vertices`), its non-redundant rows and its edges.

:func:`sets_intersect` decides ``S ∩ T != {}`` exactly without an LP, and
:func:`homothety_offsets` is the half-space form of the paper's homothety, eq. (5):
``Ybar(y_s, alpha) = alpha Y + (1 - alpha) y_s = {y : F y <= alpha f + (1 - alpha) F y_s}``.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .._typing import BoolArray, FloatArray
from .errors import GeometryError
from .normal_form import box_contains, box_rows_readonly
from .polytope import Polytope

__all__ = ["BoxSet", "HSet", "SetLike", "as_hset", "as_polytope", "box_rows",
           "enumerate_vertices", "homothety_offsets", "sets_intersect"]


def box_rows(dim: int) -> FloatArray:
    """Facet normals ``[I; -I]`` of an axis-aligned box in ``dim`` dimensions."""
    return np.vstack([np.eye(dim), -np.eye(dim)])


def homothety_offsets(F: FloatArray, f: FloatArray, y_s: FloatArray, alpha: float) -> FloatArray:
    """Offsets ``alpha f + (1 - alpha) F y_s`` of ``Ybar(y_s, alpha)`` for ``Y = {F y <= f}``."""
    return alpha * f + (1 - alpha) * (F @ y_s)


class _LightSet:
    """Bounding box and cached :class:`Polytope` shared by the light sets."""

    __slots__ = ("lo", "hi", "_poly")
    is_box: ClassVar[bool]

    def __init__(self, lo: FloatArray, hi: FloatArray) -> None:
        self.lo = lo
        self.hi = hi
        self._poly: Polytope | None = None

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Bounding box ``(lo, hi)``."""
        return self.lo, self.hi

    @property
    def dim(self) -> int:
        """Dimension."""
        return int(self.lo.shape[0])

    def _materialise(self) -> Polytope:
        raise NotImplementedError

    def polytope(self) -> Polytope:
        """The set as a :class:`Polytope` (built once, then cached)."""
        if self._poly is None:
            self._poly = self._materialise()
        return self._poly


class BoxSet(_LightSet):
    """An axis-aligned box ``[lo, hi]`` (``polytope()`` materialises it)."""

    __slots__ = ()
    is_box = True

    def contains(self, y: FloatArray, tol: float = 1e-9) -> BoolArray | bool:
        """Membership with slack ``tol`` (negative: strict)."""
        inside = box_contains(np.asarray(y), self.lo, self.hi, tol)
        return bool(inside) if np.ndim(y) == 1 else inside

    @property
    def A(self) -> FloatArray:
        """Facet normals ``[I; -I]`` (shared, read-only)."""
        return box_rows_readonly(self.dim)

    @property
    def b(self) -> FloatArray:
        """Offsets ``[hi; -lo]``."""
        return np.concatenate([self.hi, -self.lo])

    def _materialise(self) -> Polytope:
        lo = np.asarray(self.lo, dtype=np.float64)
        hi = np.asarray(self.hi, dtype=np.float64)
        # every side ``hi - lo`` in [0, inf) (NaN or +-inf if a bound is not finite): the
        # element-wise IEEE differences in Python floats, a handful instead of numpy reductions
        if lo.ndim == 1 and lo.size and lo.shape == hi.shape and all(
            0.0 <= h - q < math.inf for q, h in zip(lo.tolist(), hi.tolist(), strict=True)
        ):
            return Polytope._box_trusted(lo, hi)
        return Polytope.from_bounds(lo, hi)  # raises the error of the failed check


def enumerate_vertices(A: FloatArray, b: FloatArray, tol: float = 1e-9
                       ) -> tuple[FloatArray, BoolArray]:
    """Vertices of a bounded ``{y : A y <= b}`` in 2-D/3-D by solving every ``n x n`` subsystem.

    Parameters
    ----------
    A, b : arrays
        The half-spaces, ``A`` of shape ``(m, n)``.
    tol : float
        Feasibility and deduplication tolerance, relative to ``max(1, max |b|)``.

    Returns
    -------
    V : (k, n) array
        The deduplicated vertices (exact up to rounding; ``C(m, n)`` tiny solves at once).
    active : (k, m) bool array
        Which constraints are active at each vertex.
    """
    m, n = A.shape
    combos = np.array(list(combinations(range(m), n)), dtype=np.int64)
    M = A[combos]  # (c, n, n)
    det = np.linalg.det(M)
    ok = np.abs(det) > 1e-12
    M, rhs = M[ok], b[combos[ok]]
    V = np.linalg.solve(M, rhs[..., None])[..., 0]
    scale = tol * max(1.0, float(np.max(np.abs(b))))
    feas = np.all(V @ A.T <= b + scale, axis=1)
    V = V[feas]
    if V.shape[0] == 0:
        return np.zeros((0, n)), np.zeros((0, m), dtype=bool)
    key = np.round(V / scale)
    _, first = np.unique(key, axis=0, return_index=True)
    V = V[np.sort(first)]
    active = np.abs(V @ A.T - b) <= scale
    return V, active


class HSet(_LightSet):
    """A bounded H-polytope ``{y : A y <= b}`` with interior, with its vertices and edges.

    The rows are normalised; only non-redundant rows (facets touching at least ``n`` vertices)
    are kept. ``polytope()`` validates once, for the sets that are returned.

    Parameters
    ----------
    A, b : arrays
        The half-spaces, ``A`` of shape ``(m, n)`` with ``n`` in {2, 3}.
    error : exception type
        Raised (by the caller's room) when the set is flat or empty.
    """

    __slots__ = ("A", "b", "V", "E0", "E1")
    is_box = False

    def __init__(self, A: FloatArray, b: FloatArray,
                 error: type[Exception] = GeometryError) -> None:
        nrm = np.linalg.norm(A, axis=1)
        A = A / nrm[:, None]
        b = b / nrm
        V, act = enumerate_vertices(A, b)
        n = A.shape[1]
        if V.shape[0] < n + 1:
            raise error(f"the region {{A y <= b}} is flat or empty ({V.shape[0]} vertices)")
        keep = act.sum(axis=0) >= n
        self.A, self.b = A[keep], b[keep]
        act = act[:, keep]
        shared = act.astype(np.int64) @ act.T.astype(np.int64)
        iu, ju = np.triu_indices(V.shape[0], 1)
        e = shared[iu, ju] >= n - 1
        self.V = V
        self.E0, self.E1 = V[iu[e]], V[ju[e]]
        super().__init__(V.min(axis=0), V.max(axis=0))

    def contains(self, y: ArrayLike, tol: float = 1e-9) -> BoolArray | bool:
        """Membership ``A y <= b + tol`` (negative ``tol``: strict)."""
        inside = np.all(np.asarray(y) @ self.A.T <= self.b + tol, axis=-1)
        return bool(inside) if np.ndim(y) == 1 else inside

    def _materialise(self) -> Polytope:
        return Polytope(self.A, self.b)


#: A set of Algorithms 2-3: a validated :class:`Polytope` or one of the light sets above.
SetLike = Polytope | BoxSet | HSet


def as_polytope(S: SetLike) -> Polytope:
    """Materialise a :class:`BoxSet` / :class:`HSet` (polytopes pass through)."""
    return S.polytope() if isinstance(S, BoxSet | HSet) else S


def as_hset(S: SetLike) -> HSet:
    """``S`` as an :class:`HSet` (vertices and edges enumerated once)."""
    return S if isinstance(S, HSet) else HSet(np.asarray(S.A), np.asarray(S.b))


def _edges_meet(E0: FloatArray, E1: FloatArray, A: FloatArray, b: FloatArray, tol: float) -> bool:
    """True if some segment ``[E0_k, E1_k]`` meets ``{A y <= b + tol}`` (clipping)."""
    d = E1 - E0
    num = b[None, :] + tol - E0 @ A.T
    den = d @ A.T
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
    t_lo = np.maximum(np.max(np.where(den < 0, ratio, -np.inf), axis=1), 0.0)
    t_hi = np.minimum(np.min(np.where(den > 0, ratio, np.inf), axis=1), 1.0)
    par_out = np.any((den == 0) & (num < 0), axis=1)
    return bool(np.any((t_lo <= t_hi) & ~par_out))


def sets_intersect(S: HSet, T: HSet, tol: float = 1e-12) -> bool:
    """Exact non-emptiness of ``S ∩ T`` without an LP.

    An extreme point of ``S ∩ T`` lies in a face of ``S`` and a face of ``T`` whose dimensions
    add up to at most ``n``; in 2-D and 3-D one of them is an edge or a vertex, so the
    intersection is non-empty iff an edge of one set meets the other set.
    """
    return _edges_meet(S.E0, S.E1, T.A, T.b, tol) or _edges_meet(T.E0, T.E1, S.A, S.b, tol)
