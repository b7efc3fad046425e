"""Immutable H-polytopes ``{y : A y <= b}`` and the operations the method needs.

Every planner, controller and environment of the package speaks this one type. Boxes (axis-aligned
polytopes) are recognised at construction and get closed-form distances, intersections and vertices;
general polytopes use small linear or quadratic programs.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from .._typing import FloatArray
from .errors import GeometryError

#: Default tolerance of membership and feasibility tests (in the units of the polytope, e.g. m).
DEFAULT_TOL = 1e-9


def _readonly(x: FloatArray) -> FloatArray:
    x.setflags(write=False)
    return x


def _as_float_array(name: str, value: ArrayLike, ndim: int) -> FloatArray:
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


def _box_rows(dim: int) -> FloatArray:
    eye = np.eye(dim)
    return np.vstack([eye, -eye])


class Polytope:
    """An immutable, bounded, non-empty H-polytope ``{y in R^n : A y <= b}``.

    Parameters
    ----------
    A : array_like, shape (m, n)
        Constraint matrix.
    b : array_like, shape (m,)
        Right-hand side.

    Raises
    ------
    GeometryError
        (a ``ValueError``) when the shapes disagree, an entry is not finite, a row of ``A`` is zero,
        the set is empty, or it is unbounded.

    Notes
    -----
    Rows are normalised to unit length on construction, so ``A @ y - b`` is the signed distance of
    ``y`` to each facet's hyperplane. Equality (``==``) compares the stored arrays.
    """

    __slots__ = ("_A", "_b", "_is_box", "_lo", "_hi", "_cheb")

    def __init__(self, A: ArrayLike, b: ArrayLike) -> None:
        A_arr = _as_float_array("A", A, 2)
        b_arr = _as_float_array("b", b, 1)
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
        A_arr = A_arr / norms[:, None]
        b_arr = b_arr / norms
        self._set(A_arr, b_arr)
        self._validate()

    # ------------------------------------------------------------------ construction
    def _set(self, A: FloatArray, b: FloatArray) -> None:
        self._A = _readonly(A)
        self._b = _readonly(b)
        self._cheb: tuple[FloatArray, float] | None = None
        n = A.shape[1]
        self._is_box = False
        # For boxes: the bounds; otherwise unused empty arrays (test ``_is_box`` first).
        self._lo: FloatArray = np.empty(0)
        self._hi: FloatArray = np.empty(0)
        if A.shape[0] == 2 * n:
            rows = _box_rows(n)
            # A box is exactly +/- e_i rows (after normalisation), in any order.
            order = []
            for r in rows:
                hits = np.flatnonzero(np.all(np.abs(A - r) < 1e-12, axis=1))
                if hits.size != 1:
                    break
                order.append(int(hits[0]))
            else:
                hi = b[order[:n]]
                lo = -b[order[n:]]
                self._is_box = True
                self._lo = _readonly(lo.copy())
                self._hi = _readonly(hi.copy())

    @classmethod
    def _trusted(cls, A: FloatArray, b: FloatArray) -> Polytope:
        """Build without validation from rows that are already unit-normalised (internal)."""
        obj = cls.__new__(cls)
        obj._set(np.array(A, dtype=np.float64), np.array(b, dtype=np.float64))
        return obj

    def _validate(self) -> None:
        if self._is_box:
            if np.any(self._lo > self._hi):
                raise GeometryError(
                    f"empty box: lower {self._lo.tolist()} exceeds upper {self._hi.tolist()}"
                )
            return
        n = self.dim
        if np.linalg.matrix_rank(self._A) < n:
            raise GeometryError(
                f"unbounded polytope: the {self._A.shape[0]} rows of A span fewer than {n} "
                "directions; add constraints that close the set"
            )
        # Bounded iff some y > 0 has A^T y = 0 (Stiemke); scale-free so use y >= 1.
        m = self._A.shape[0]
        res = linprog(
            np.ones(m), A_eq=self._A.T, b_eq=np.zeros(n), bounds=[(1.0, None)] * m, method="highs"
        )
        if res.status != 0:
            raise GeometryError(
                "unbounded polytope {y : A y <= b}: there is a direction d != 0 with A d <= 0; "
                "add constraints that close the set"
            )
        _, radius = self.chebyshev_center()
        if radius < -DEFAULT_TOL:
            raise GeometryError(
                f"empty polytope: the constraints are infeasible (Chebyshev radius {radius:.3g}); "
                "check the signs of b"
            )

    @classmethod
    def from_bounds(cls, lower: ArrayLike, upper: ArrayLike) -> Polytope:
        """Axis-aligned box ``{y : lower <= y <= upper}``.

        Raises
        ------
        GeometryError
            When the bounds differ in length, are not finite, or ``lower > upper`` somewhere.
        """
        lo = _as_float_array("lower", lower, 1)
        hi = _as_float_array("upper", upper, 1)
        if lo.shape != hi.shape:
            raise GeometryError(f"lower has shape {lo.shape} but upper has {hi.shape}")
        if np.any(lo > hi):
            bad = np.flatnonzero(lo > hi).tolist()
            raise GeometryError(
                f"empty box: lower {lo.tolist()} > upper {hi.tolist()} on axes {bad}; swap them"
            )
        return cls._trusted(_box_rows(lo.size), np.concatenate([hi, -lo]))

    @classmethod
    def from_center_size(cls, center: ArrayLike, size: ArrayLike | float) -> Polytope:
        """Axis-aligned box of the given center and side lengths (a scalar size gives a cube)."""
        c = _as_float_array("center", center, 1)
        s = np.broadcast_to(np.asarray(size, dtype=np.float64), c.shape).copy()
        if np.any(s < 0) or not np.all(np.isfinite(s)):
            raise GeometryError(f"size must be finite and >= 0, got {s.tolist()}")
        return cls.from_bounds(c - s / 2, c + s / 2)

    @classmethod
    def from_vertices(cls, vertices: ArrayLike) -> Polytope:
        """Convex hull of points (at least ``n + 1`` affinely independent ones)."""
        from scipy.spatial import ConvexHull, QhullError

        V = _as_float_array("vertices", vertices, 2)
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
        return cls._trusted(A[idx], b[idx])

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Polytope:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(d, dict) or "A" not in d or "b" not in d:
            raise GeometryError(f"a polytope dict needs keys 'A' and 'b', got {d!r:.80}")
        return cls(d["A"], d["b"])

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe representation ``{"A": [[...]], "b": [...]}``."""
        return {"A": self._A.tolist(), "b": self._b.tolist()}

    # ------------------------------------------------------------------ properties
    @property
    def A(self) -> FloatArray:
        """Constraint matrix with unit-norm rows, shape (m, n), read-only."""
        return self._A

    @property
    def b(self) -> FloatArray:
        """Right-hand side, shape (m,), read-only."""
        return self._b

    @property
    def dim(self) -> int:
        """Ambient dimension n."""
        return int(self._A.shape[1])

    @property
    def n_constraints(self) -> int:
        """Number of half-spaces m."""
        return int(self._A.shape[0])

    @property
    def is_box(self) -> bool:
        """True for an axis-aligned box."""
        return self._is_box

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Tight axis-aligned bounding box ``(lower, upper)``."""
        if self._is_box:
            return self._lo, self._hi
        n = self.dim
        lo = np.empty(n)
        hi = np.empty(n)
        for i in range(n):
            c = np.zeros(n)
            c[i] = 1.0
            lo[i] = linprog(c, A_ub=self._A, b_ub=self._b, bounds=[(None, None)] * n).fun
            hi[i] = -linprog(-c, A_ub=self._A, b_ub=self._b, bounds=[(None, None)] * n).fun
        return lo, hi

    @property
    def center(self) -> FloatArray:
        """Chebyshev center (the box center for boxes)."""
        return self.chebyshev_center()[0]

    def chebyshev_center(self) -> tuple[FloatArray, float]:
        """Center and radius of the largest ball inside the polytope."""
        if self._cheb is None:
            if self._is_box:
                c = (self._lo + self._hi) / 2
                r = float(np.min(self._hi - self._lo) / 2)
            else:
                n = self.dim
                cost = np.zeros(n + 1)
                cost[-1] = -1.0
                A_ub = np.hstack([self._A, np.ones((self.n_constraints, 1))])
                res = linprog(
                    cost,
                    A_ub=A_ub,
                    b_ub=self._b,
                    bounds=[(None, None)] * n + [(None, None)],
                    method="highs",
                )
                if res.status != 0:
                    raise GeometryError(f"Chebyshev center LP failed: {res.message}")
                c = res.x[:n]
                r = float(res.x[-1])
            self._cheb = (_readonly(np.asarray(c, dtype=np.float64)), r)
        return self._cheb

    # ------------------------------------------------------------------ predicates
    def contains(self, y: ArrayLike, tol: float = DEFAULT_TOL) -> Any:
        """Membership test ``A y <= b + tol``.

        Parameters
        ----------
        y : array_like, shape (n,) or (k, n)
            One point or a batch of points.
        tol : float
            Slack on every facet (same units as ``y``).

        Returns
        -------
        bool or ndarray of bool
        """
        p = np.asarray(y, dtype=np.float64)
        if p.shape[-1] != self.dim:
            raise GeometryError(f"point has dimension {p.shape[-1]}, polytope has {self.dim}")
        if self._is_box:
            inside = np.all((p >= self._lo - tol) & (p <= self._hi + tol), axis=-1)
        else:
            inside = np.all(p @ self._A.T <= self._b + tol, axis=-1)
        return bool(inside) if p.ndim == 1 else inside

    def contains_polytope(self, other: Polytope, tol: float = 1e-7) -> bool:
        """True if ``other`` is a subset of this polytope (support-function test)."""
        self._check_dim(other)
        for a, bi in zip(self._A, self._b, strict=True):
            res = linprog(-a, A_ub=other.A, b_ub=other.b, bounds=[(None, None)] * self.dim)
            if res.status != 0 or -res.fun > bi + tol:
                return False
        return True

    def intersects(self, other: Polytope, margin: float = 0.0) -> bool:
        """True if the intersection contains a ball of radius ``margin`` (``0``: non-empty).

        Parameters
        ----------
        other : Polytope
            Polytope of the same dimension.
        margin : float
            Required inner radius of the intersection; a negative value tolerates a gap of
            ``-margin``.
        """
        self._check_dim(other)
        if self._is_box and other._is_box:
            lo = np.maximum(self.bounds[0], other.bounds[0])
            hi = np.minimum(self.bounds[1], other.bounds[1])
            return bool(np.all(hi - lo >= 2 * margin - 1e-12))
        return self._intersection_radius(other) >= margin - 1e-12

    def _intersection_radius(self, other: Polytope) -> float:
        A = np.vstack([self._A, other.A])
        b = np.concatenate([self._b, other.b])
        n = self.dim
        cost = np.zeros(n + 1)
        cost[-1] = -1.0
        res = linprog(
            cost,
            A_ub=np.hstack([A, np.ones((A.shape[0], 1))]),
            b_ub=b,
            bounds=[(None, None)] * (n + 1),
            method="highs",
        )
        if res.status != 0:
            raise GeometryError(f"intersection LP failed: {res.message}")
        return float(res.x[-1])

    def intersection(self, other: Polytope) -> Polytope:
        """The intersection as a polytope; raises :class:`GeometryError` when it is empty."""
        self._check_dim(other)
        if self._is_box and other._is_box:
            lo = np.maximum(self.bounds[0], other.bounds[0])
            hi = np.minimum(self.bounds[1], other.bounds[1])
            if np.any(lo > hi + 1e-12):
                raise GeometryError("the polytopes do not intersect")
            return Polytope.from_bounds(lo, np.maximum(hi, lo))
        if self._intersection_radius(other) < -1e-12:
            raise GeometryError("the polytopes do not intersect")
        return Polytope._trusted(np.vstack([self._A, other.A]), np.concatenate([self._b, other.b]))

    # ------------------------------------------------------------------ transforms
    def homothety(self, y_s: ArrayLike, alpha: float) -> Polytope:
        """Eq. (5): ``alpha * Y + (1 - alpha) * y_s = {y : A y <= alpha b + (1 - alpha) A y_s}``.

        Parameters
        ----------
        y_s : array_like, shape (n,)
            Center of the scaling.
        alpha : float
            Scale in ``(0, 1]`` (values above 1 enlarge the set).
        """
        ys = np.asarray(y_s, dtype=np.float64)
        if ys.shape != (self.dim,):
            raise GeometryError(f"y_s must have shape ({self.dim},), got {ys.shape}")
        if not np.isfinite(alpha) or alpha <= 0:
            raise GeometryError(f"alpha must be finite and > 0, got {alpha}")
        return Polytope._trusted(self._A, alpha * self._b + (1.0 - alpha) * (self._A @ ys))

    def translate(self, v: ArrayLike) -> Polytope:
        """The set shifted by ``v``."""
        vv = np.asarray(v, dtype=np.float64)
        return Polytope._trusted(self._A, self._b + self._A @ vv)

    # ------------------------------------------------------------------ distances
    def signed_distance_lower_bound(self, points: ArrayLike) -> Any:
        """``max_i (a_i . y - b_i)``: a vectorised lower bound of the distance outside, <= 0 inside.

        Exact for boxes when the nearest feature is a facet; never larger than the true distance.
        """
        p = np.asarray(points, dtype=np.float64)
        out = np.max(p @ self._A.T - self._b, axis=-1)
        return float(out) if p.ndim == 1 else out

    def distance_to_point(self, point: ArrayLike) -> Any:
        """Exact Euclidean distance from a point (or a batch ``(k, n)``); 0 inside."""
        p = np.asarray(point, dtype=np.float64)
        if p.shape[-1] != self.dim:
            raise GeometryError(f"point has dimension {p.shape[-1]}, polytope has {self.dim}")
        if self._is_box:
            gap = np.maximum(np.maximum(self._lo - p, p - self._hi), 0.0)
            d = np.linalg.norm(gap, axis=-1)
            return float(d) if p.ndim == 1 else d
        if p.ndim == 1:
            return float(np.linalg.norm(p - self.project(p)))
        return np.array([np.linalg.norm(q - self.project(q)) for q in p])

    def project(self, point: ArrayLike) -> FloatArray:
        """Euclidean projection of one point onto the polytope (a small QP for non-boxes)."""
        p = np.asarray(point, dtype=np.float64)
        if self._is_box:
            return np.clip(p, self._lo, self._hi)
        if np.all(self._A @ p <= self._b):
            return p.copy()
        from ._qp import solve_small_qp

        n = self.dim
        return solve_small_qp(np.eye(n), -p, self._A, self._b)

    def distance_to(self, other: Polytope) -> float:
        """Exact Euclidean distance between two polytopes (0 when they intersect)."""
        self._check_dim(other)
        if self._is_box and other._is_box:
            lo1, hi1 = self.bounds
            lo2, hi2 = other.bounds
            gap = np.maximum(np.maximum(lo2 - hi1, lo1 - hi2), 0.0)
            return float(np.linalg.norm(gap))
        from ._qp import solve_small_qp

        n = self.dim
        # variables (y1, y2): min |y1 - y2|^2  s.t. A1 y1 <= b1, A2 y2 <= b2
        D = np.hstack([np.eye(n), -np.eye(n)])
        P = D.T @ D + 1e-12 * np.eye(2 * n)
        G = np.zeros((self.n_constraints + other.n_constraints, 2 * n))
        G[: self.n_constraints, :n] = self._A
        G[self.n_constraints :, n:] = other.A
        h = np.concatenate([self._b, other.b])
        z = solve_small_qp(P, np.zeros(2 * n), G, h)
        dist = float(np.linalg.norm(z[:n] - z[n:]))
        return 0.0 if dist < 1e-9 else dist

    # ------------------------------------------------------------------ enumeration
    def vertices(self) -> FloatArray:
        """Vertices, counter-clockwise in 2-D; any order in higher dimensions."""
        n = self.dim
        if self._is_box:
            corners = np.array(list(itertools.product(*zip(self._lo, self._hi, strict=True))))
            if n == 2:
                corners = corners[[0, 2, 3, 1]]  # (lo,lo), (hi,lo), (hi,hi), (lo,hi)
            return corners
        from scipy.spatial import ConvexHull, HalfspaceIntersection

        c, r = self.chebyshev_center()
        if r <= 1e-12:
            raise GeometryError("vertices of a flat polytope are not defined (no interior)")
        hs = HalfspaceIntersection(np.hstack([self._A, -self._b[:, None]]), c)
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

    def volume(self) -> float:
        """Lebesgue measure (area in 2-D, volume in 3-D)."""
        if self._is_box:
            lo, hi = self.bounds
            return float(np.prod(hi - lo))
        from scipy.spatial import ConvexHull

        return float(ConvexHull(self.vertices()).volume)

    # ------------------------------------------------------------------ dunder
    def _check_dim(self, other: Polytope) -> None:
        if not isinstance(other, Polytope):
            raise GeometryError(f"expected a Polytope, got {type(other).__name__}")
        if other.dim != self.dim:
            raise GeometryError(f"dimension mismatch: {self.dim}-D and {other.dim}-D polytopes")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Polytope):
            return NotImplemented
        return (
            self._A.shape == other._A.shape
            and bool(np.array_equal(self._A, other._A))
            and bool(np.array_equal(self._b, other._b))
        )

    def __hash__(self) -> int:
        return hash((self._A.tobytes(), self._b.tobytes()))

    def __repr__(self) -> str:
        if self._is_box:
            lo, hi = self.bounds
            return f"Polytope.from_bounds({np.round(lo, 6).tolist()}, {np.round(hi, 6).tolist()})"
        return f"Polytope(dim={self.dim}, n_constraints={self.n_constraints})"

    def __getstate__(self) -> dict[str, Any]:
        return {"A": np.array(self._A), "b": np.array(self._b)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._set(np.array(state["A"]), np.array(state["b"]))


def bounding_box(polytopes: Sequence[Polytope]) -> tuple[FloatArray, FloatArray]:
    """Axis-aligned bounding box of several polytopes."""
    if not polytopes:
        raise GeometryError("bounding_box needs at least one polytope")
    los, his = zip(*(p.bounds for p in polytopes), strict=True)
    return np.min(los, axis=0), np.max(his, axis=0)
