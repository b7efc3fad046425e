"""Algorithm 2 (the safe-set sequence built backwards from the target) and Algorithm 3.

Algorithm 2 keeps the paper's structure: the samples ``P = {y_0, ..., y_{N-1}}`` (the last sample,
inside the target, is dropped), the sequence starts as ``{target}``; while ``P`` is not empty, the
*earliest* remaining sample inside the first set becomes the next center ``y^s`` and ``P`` is cut
before it; when no remaining sample is inside the first set, a new sample is interpolated on the
segment from ``P[End]`` to the first set's center (for the target: its anchor point), a little
past the point where the segment enters the set, so that it is interior (hence at clearance
``> d_min``). Neighbours intersect because each center lies in the next set.

Algorithm 3 keeps, from the current set, the furthest later set that intersects it; the reference
point of each kept pair is the Chebyshev center of their intersection (the point deepest inside
both sets - the most robust switching point for the tracker).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..geometry import Polytope
from ._errors import PlanningError

FloatArray = NDArray[np.float64]

#: Containment in Algorithm 2 is tested strictly (points on a facet count as outside).
_STRICT = -1e-12
#: Fractions of the way from the entry point to the anchor tried for an interpolated sample.
_DEPTHS = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0])


class BoxSet:
    """A light axis-aligned box used inside Algorithms 2-3 (``polytope()`` materialises it).

    Building a :class:`Polytope` costs ~0.1 ms (facet classification); the sets of Algorithm 2
    are therefore kept as bounds and only the ones that are returned become polytopes.
    """

    __slots__ = ("lo", "hi", "_poly")
    is_box = True

    def __init__(self, lo: FloatArray, hi: FloatArray) -> None:
        self.lo = lo
        self.hi = hi
        self._poly: Polytope | None = None

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """``(lo, hi)``."""
        return self.lo, self.hi

    @property
    def dim(self) -> int:
        """Dimension."""
        return int(self.lo.shape[0])

    def contains(self, y: FloatArray, tol: float = 1e-9) -> NDArray[np.bool_] | bool:
        """Membership with slack ``tol`` (negative: strict)."""
        inside = np.all((y >= self.lo - tol) & (y <= self.hi + tol), axis=-1)
        return bool(inside) if np.ndim(y) == 1 else inside

    @property
    def A(self) -> FloatArray:
        """Facet normals ``[I; -I]``."""
        n = self.dim
        return np.vstack([np.eye(n), -np.eye(n)])

    @property
    def b(self) -> FloatArray:
        """Offsets ``[hi; -lo]``."""
        return np.concatenate([self.hi, -self.lo])

    def polytope(self) -> Polytope:
        """The box as a :class:`Polytope` (cached)."""
        if self._poly is None:
            self._poly = Polytope.from_bounds(self.lo, self.hi)
        return self._poly


def enumerate_vertices(
    A: FloatArray, b: FloatArray, tol: float = 1e-9
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Vertices of a bounded ``{y : A y <= b}`` in 2-D/3-D by solving every ``n x n`` subsystem.

    Returns the (deduplicated) vertices ``(k, n)`` and their active-constraint mask ``(k, m)``.
    Exact up to rounding and vectorised (``C(m, n)`` tiny solves: ~0.1 ms for ``m = 12`` in 3-D).
    """
    from itertools import combinations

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


class HSet:
    """A light H-polytope with its vertices and edges, used inside Algorithms 2-3.

    ``{y : A y <= b}`` with unit rows, bounded, with interior. Only non-redundant rows (facets
    touching at least ``n`` vertices) are kept; ``polytope()`` validates once for the sets that
    are returned.
    """

    __slots__ = ("A", "b", "V", "E0", "E1", "lo", "hi", "_poly")
    is_box = False

    def __init__(self, A: FloatArray, b: FloatArray) -> None:
        nrm = np.linalg.norm(A, axis=1)
        A = A / nrm[:, None]
        b = b / nrm
        V, act = enumerate_vertices(A, b)
        n = A.shape[1]
        if V.shape[0] < n + 1:
            raise PlanningError(f"the region {{A y <= b}} is flat or empty ({V.shape[0]} vertices)")
        keep = act.sum(axis=0) >= n
        self.A, self.b = A[keep], b[keep]
        act = act[:, keep]
        shared = act.astype(np.int64) @ act.T.astype(np.int64)
        iu, ju = np.triu_indices(V.shape[0], 1)
        e = shared[iu, ju] >= n - 1
        self.V = V
        self.E0, self.E1 = V[iu[e]], V[ju[e]]
        self.lo, self.hi = V.min(axis=0), V.max(axis=0)
        self._poly: Polytope | None = None

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Bounding box ``(lo, hi)`` (from the vertices)."""
        return self.lo, self.hi

    @property
    def dim(self) -> int:
        """Dimension."""
        return int(self.A.shape[1])

    def contains(self, y: FloatArray, tol: float = 1e-9) -> NDArray[np.bool_] | bool:
        """Membership ``A y <= b + tol`` (negative ``tol``: strict)."""
        inside = np.all(np.asarray(y) @ self.A.T <= self.b + tol, axis=-1)
        return bool(inside) if np.ndim(y) == 1 else inside

    def polytope(self) -> Polytope:
        """The set as a validated :class:`Polytope` (cached)."""
        if self._poly is None:
            self._poly = Polytope(self.A, self.b)
        return self._poly


#: A set of Algorithms 2-3: a validated :class:`Polytope` or one of the light sets above.
SetLike = Polytope | BoxSet | HSet


def as_polytope(S: SetLike) -> Polytope:
    """Materialise a :class:`BoxSet` / :class:`HSet` (polytopes pass through)."""
    return S.polytope() if isinstance(S, BoxSet | HSet) else S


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


def _chebyshev(A: FloatArray, b: FloatArray) -> tuple[FloatArray, float]:
    """Chebyshev center and radius of ``{A y <= b}`` (unit rows), one HiGHS LP."""
    from scipy.optimize import linprog

    m, n = A.shape
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=np.hstack([A, np.ones((m, 1))]),
        b_ub=b,
        bounds=[(None, None)] * (n + 1),
        method="highs",
    )
    if res.status != 0:
        raise PlanningError(f"Chebyshev center LP of an intersection failed: {res.message}")
    return np.asarray(res.x[:n], dtype=float), float(res.x[-1])


def _enter_t(S: SetLike, p: FloatArray, q: FloatArray) -> float:
    """Smallest ``t`` in [0, 1] with ``p + t (q - p)`` in ``S`` (``q`` must be in ``S``)."""
    d = q - p
    num = S.b - S.A @ p
    den = S.A @ d
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    t = np.max(np.where(den < 0, r, -np.inf), initial=0.0)
    return float(np.clip(t, 0.0, 1.0))


def algorithm2(
    samples: FloatArray,
    target: Polytope,
    build: Callable[[FloatArray], tuple[SetLike, float]],
    clearance: Callable[[FloatArray], FloatArray],
    d_safe: float,
    depth: float = 0.1,
    max_sets: int | None = None,
) -> tuple[list[SetLike], FloatArray, FloatArray, int]:
    """Build the safe-set sequence from samples (Algorithm 2).

    Parameters
    ----------
    samples : (N+1, n) array
        ``y_0 = y_start, ..., y_N in target``.
    target : Polytope
    build : callable
        ``y_s -> (set, alpha)``; the set must contain ``y_s``.
    clearance : callable
        Exact clearance of points ``(k, n) -> (k,)``.
    d_safe : float
        ``d_min`` plus the safety margin.
    depth : float
        Interpolated samples sit this fraction past the entry point towards the set's center.
    max_sets : int, optional
        Guard against non-termination (default ``50 N + 1000``).

    Returns
    -------
    sets : list of Polytope, BoxSet or HSet (the last is the target)
    centers : (N_set, n) the ``y_i^s`` of all sets but the target
    alphas : (N_set,) their alphas (NaN for non-homothetic shapes)
    n_interpolated : int
    """
    N = samples.shape[0] - 1
    if N < 1:
        raise PlanningError("Algorithm 2 needs at least two samples (start and a target point)")
    if not target.contains(samples[-1]):
        raise PlanningError(f"the last sample {samples[-1].tolist()} is not in the target set")
    cap = max_sets if max_sets is not None else 50 * N + 1000
    buf = np.empty((N + cap + 1, samples.shape[1]))
    buf[:N] = samples[:N]
    L = N
    sets: list[SetLike] = [target]
    centers: list[FloatArray] = []
    alphas: list[float] = []
    anchor = samples[-1]
    n_interp = 0
    while L > 0:
        if len(centers) >= cap:
            raise PlanningError(
                f"Algorithm 2 built {cap} sets without reaching the start; the samples' segments "
                "probably pass too close to an obstacle or the workspace boundary"
            )
        first = sets[0]
        inside = first.contains(buf[:L], tol=_STRICT)
        if not np.any(inside):
            p_end = buf[L - 1]
            t = _enter_t(first, p_end, anchor)
            # candidates between the entry point and the anchor: the nearest to P[End] whose
            # clearance margin is at least half the best one (interior, hence safe, and not
            # hugging an obstacle so that the next set is not degenerate)
            ts = t + (1.0 - t) * _DEPTHS * (depth / 0.1)
            ts = np.clip(ts, t, 1.0)
            cand = p_end + ts[:, None] * (anchor - p_end)
            ok = first.contains(cand, tol=_STRICT)
            cl = clearance(cand) - d_safe
            ok &= cl > 0
            y_new = None
            if np.any(ok):
                best = float(np.max(cl[ok]))
                pick = np.flatnonzero(ok & (cl >= 0.5 * best))[0]
                y_new = cand[pick]
            if y_new is None:
                raise PlanningError(
                    f"Algorithm 2 could not interpolate a safe sample between {p_end.tolist()} "
                    "and the next set"
                )
            buf[L] = y_new
            L += 1
            n_interp += 1
            i = L - 1
        else:
            i = int(np.argmax(inside))
        y_s = buf[i].copy()
        L = i
        S, a = build(y_s)
        sets.insert(0, S)
        centers.insert(0, y_s)
        alphas.insert(0, a)
        anchor = y_s
    return sets, np.array(centers), np.array(alphas), n_interp


def _boxes(sets: Sequence[SetLike]) -> tuple[FloatArray, FloatArray] | None:
    if all(S.is_box for S in sets):
        return np.array([S.bounds[0] for S in sets]), np.array([S.bounds[1] for S in sets])
    return None


def _as_hset(S: SetLike) -> HSet:
    """``S`` as an :class:`HSet` (vertices and edges enumerated once)."""
    return S if isinstance(S, HSet) else HSet(np.asarray(S.A), np.asarray(S.b))


def algorithm3(
    sets: Sequence[SetLike], bboxes: tuple[FloatArray, FloatArray] | None = None
) -> tuple[list[int], FloatArray]:
    """Simplify the sequence (Algorithm 3) and pick the reference points.

    Parameters
    ----------
    sets : sequence of Polytope, BoxSet or HSet
        Output of Algorithm 2 (neighbours intersect; the last is the target).
    bboxes : (lo, hi), optional
        Bounding boxes of the sets (used to skip LPs for non-box sets).

    Returns
    -------
    kept : list of int
        Indices of the kept sets (first 0, last ``len(sets) - 1``).
    references : (len(kept) - 1, n) array
        ``y_i^r``: the Chebyshev center of ``kept[i] ∩ kept[i + 1]``.
    """
    K = len(sets)
    boxes = _boxes(sets)
    light: list[HSet] | None = None
    kept = [0]
    refs: list[FloatArray] = []
    j = 0
    while j < K - 1:
        if boxes is not None:
            lo, hi = boxes
            ilo = np.maximum(lo[j], lo[j + 1 :])
            ihi = np.minimum(hi[j], hi[j + 1 :])
            ok = np.all(ihi >= ilo, axis=1)
            i = j + 1 + int(np.flatnonzero(ok)[-1])
            refs.append(0.5 * (np.maximum(lo[j], lo[i]) + np.minimum(hi[j], hi[i])))
        else:
            if light is None:
                light = [_as_hset(S) for S in sets]
            if bboxes is None:
                bboxes = (np.array([S.lo for S in light]), np.array([S.hi for S in light]))
            blo, bhi = bboxes
            cand = np.flatnonzero(
                np.all(np.minimum(bhi[j], bhi[j + 1 :]) >= np.maximum(blo[j], blo[j + 1 :]), axis=1)
            )
            i = j + 1
            Sj = light[j]
            for c in cand[::-1]:
                if c == 0 or sets_intersect(Sj, light[j + 1 + int(c)]):
                    i = j + 1 + int(c)
                    break
            Si = light[i]
            A = np.vstack([Sj.A, Si.A])
            nrm = np.linalg.norm(A, axis=1)
            center, _ = _chebyshev(A / nrm[:, None], np.concatenate([Sj.b, Si.b]) / nrm)
            refs.append(center)
        kept.append(i)
        j = i
    return kept, np.array(refs).reshape(len(kept) - 1, sets[0].dim)
