"""Immutable H-polytopes ``{y : A y <= b}`` and the operations the method needs.

Every planner, controller and environment of the package speaks this one type. Boxes (axis-aligned
polytopes) are recognised at construction and get closed-form distances, intersections and vertices;
general polytopes use small linear or quadratic programs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from .._typing import FloatArray
from .errors import GeometryError
from .halfspaces import chebyshev_ball
from .hull import box_corners, halfspace_vertices, hull_halfspaces
from .normal_form import (
    as_float_array,
    box_bounds,
    box_contains,
    box_rows_readonly,
    check_bounded,
    readonly,
    unit_rows,
)
from .projection import box_gap_distance, box_point_distance, polytope_distance, project_onto

#: Default tolerance of membership and feasibility tests (in the units of the polytope, e.g. m).
DEFAULT_TOL = 1e-9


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

    def __init__(self, A: ArrayLike, b: ArrayLike, _keep_unit: bool = False) -> None:
        A_arr, b_arr = unit_rows(A, b, _keep_unit)  # _keep_unit: from_dict's exact round trip
        self._set(A_arr, b_arr)
        self._validate()

    # ------------------------------------------------------------------ construction
    def _set(self, A: FloatArray, b: FloatArray) -> None:
        self._A = readonly(A)
        self._b = readonly(b)
        self._cheb: tuple[FloatArray, float] | None = None
        box = box_bounds(A, b)
        self._is_box = box is not None
        # For boxes: the bounds; otherwise unused empty arrays (test ``_is_box`` first).
        self._lo: FloatArray = readonly(box[0]) if box is not None else np.empty(0)
        self._hi: FloatArray = readonly(box[1]) if box is not None else np.empty(0)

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
        check_bounded(self._A)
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
        lo = as_float_array("lower", lower, 1)
        hi = as_float_array("upper", upper, 1)
        if lo.shape != hi.shape:
            raise GeometryError(f"lower has shape {lo.shape} but upper has {hi.shape}")
        if np.any(lo > hi):
            bad = np.flatnonzero(lo > hi).tolist()
            raise GeometryError(
                f"empty box: lower {lo.tolist()} > upper {hi.tolist()} on axes {bad}; swap them"
            )
        return cls._box_trusted(lo, hi)

    @classmethod
    def _box_trusted(cls, lo: FloatArray, hi: FloatArray) -> Polytope:
        """The box ``[lo, hi]`` from finite bounds ``lo <= hi``, rows ``+-e_i`` set directly."""
        obj = cls.__new__(cls)
        n, b = lo.size, np.concatenate([hi, -lo])
        obj._A, obj._b = box_rows_readonly(n), readonly(b)
        obj._cheb, obj._is_box = None, True
        obj._lo, obj._hi = readonly(-b[n:]), readonly(b[:n].copy())
        return obj

    @classmethod
    def from_center_size(cls, center: ArrayLike, size: ArrayLike | float) -> Polytope:
        """Axis-aligned box of the given center and side lengths (a scalar size gives a cube)."""
        c = as_float_array("center", center, 1)
        s = np.broadcast_to(np.asarray(size, dtype=np.float64), c.shape).copy()
        if np.any(s < 0) or not np.all(np.isfinite(s)):
            raise GeometryError(f"size must be finite and >= 0, got {s.tolist()}")
        return cls.from_bounds(c - s / 2, c + s / 2)

    @classmethod
    def from_vertices(cls, vertices: ArrayLike) -> Polytope:
        """Convex hull of points (at least ``n + 1`` affinely independent ones)."""
        A, b = hull_halfspaces(as_float_array("vertices", vertices, 2))
        return cls._trusted(A, b)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Polytope:
        """Inverse of :meth:`to_dict`, bit for bit (unit rows are not normalised again)."""
        if not isinstance(d, dict) or "A" not in d or "b" not in d:
            raise GeometryError(f"a polytope dict needs keys 'A' and 'b', got {d!r:.80}")
        return cls(d["A"], d["b"], _keep_unit=True)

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
                ball = chebyshev_ball(self._A, self._b)
                if ball is None:
                    raise GeometryError(
                        "Chebyshev center LP failed: the polytope is empty or unbounded"
                    )
                c, r = ball
            self._cheb = (readonly(np.asarray(c, dtype=np.float64)), r)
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
        inside = (box_contains(p, self._lo, self._hi, tol) if self._is_box
                  else np.all(p @ self._A.T <= self._b + tol, axis=-1))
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
        ball = chebyshev_ball(np.vstack([self._A, other.A]), np.concatenate([self._b, other.b]))
        if ball is None:
            raise GeometryError("intersection LP failed: the Chebyshev LP has no solution")
        return ball[1]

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
            return box_point_distance(self._lo, self._hi, p)
        if p.ndim == 1:
            return float(np.linalg.norm(p - self.project(p)))
        return np.array([np.linalg.norm(q - self.project(q)) for q in p])

    def project(self, point: ArrayLike) -> FloatArray:
        """Euclidean projection of one point onto the polytope (a small QP for non-boxes)."""
        p = np.asarray(point, dtype=np.float64)
        if self._is_box:
            return np.clip(p, self._lo, self._hi)
        return project_onto(self._A, self._b, p)

    def distance_to(self, other: Polytope) -> float:
        """Exact Euclidean distance between two polytopes (0 when they intersect)."""
        self._check_dim(other)
        if self._is_box and other._is_box:
            lo1, hi1 = self.bounds
            lo2, hi2 = other.bounds
            return box_gap_distance(lo1, hi1, lo2, hi2)
        return polytope_distance(self._A, self._b, other.A, other.b)

    # ------------------------------------------------------------------ enumeration
    def vertices(self) -> FloatArray:
        """Vertices, counter-clockwise in 2-D; any order in higher dimensions."""
        if self._is_box:
            return box_corners(self._lo, self._hi)
        c, r = self.chebyshev_center()
        if r <= 1e-12:
            raise GeometryError("vertices of a flat polytope are not defined (no interior)")
        return halfspace_vertices(self._A, self._b, c)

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
