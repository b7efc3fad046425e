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

from collections.abc import Callable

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


def as_polytope(S: Polytope | BoxSet) -> Polytope:
    """Materialise a :class:`BoxSet` (polytopes pass through)."""
    return S.polytope() if isinstance(S, BoxSet) else S


def _enter_t(S: Polytope | BoxSet, p: FloatArray, q: FloatArray) -> float:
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
    build: Callable[[FloatArray], tuple[Polytope | BoxSet, float]],
    clearance: Callable[[FloatArray], FloatArray],
    d_safe: float,
    depth: float = 0.1,
    max_sets: int | None = None,
) -> tuple[list[Polytope | BoxSet], FloatArray, FloatArray, int]:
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
    sets : list of Polytope (the last is the target)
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
    sets: list[Polytope | BoxSet] = [target]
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


def _boxes(sets: list[Polytope | BoxSet]) -> tuple[FloatArray, FloatArray] | None:
    if all(S.is_box for S in sets):
        return np.array([S.bounds[0] for S in sets]), np.array([S.bounds[1] for S in sets])
    return None


def algorithm3(
    sets: list[Polytope | BoxSet], bboxes: tuple[FloatArray, FloatArray] | None = None
) -> tuple[list[int], FloatArray]:
    """Simplify the sequence (Algorithm 3) and pick the reference points.

    Parameters
    ----------
    sets : list of Polytope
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
            if bboxes is None:
                bboxes = (
                    np.array([S.bounds[0] for S in sets]),
                    np.array([S.bounds[1] for S in sets]),
                )
            blo, bhi = bboxes
            cand = np.flatnonzero(
                np.all(np.minimum(bhi[j], bhi[j + 1 :]) >= np.maximum(blo[j], blo[j + 1 :]), axis=1)
            )
            i = j + 1
            for c in cand[::-1]:
                if c == 0 or as_polytope(sets[j]).intersects(as_polytope(sets[j + 1 + int(c)])):
                    i = j + 1 + int(c)
                    break
            inter = as_polytope(sets[j]).intersection(as_polytope(sets[i]))
            refs.append(np.asarray(inter.center, dtype=float))
        kept.append(i)
        j = i
    return kept, np.array(refs).reshape(len(kept) - 1, sets[0].dim)
