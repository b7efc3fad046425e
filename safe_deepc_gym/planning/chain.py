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

Together they give the chain of Problem 3.2: the start in the first set (i), every set in the
workspace (ii) and at least ``d_min`` from every obstacle (iii), neighbours intersecting (iv).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .._typing import FloatArray
from ..geometry import Polytope, chebyshev_ball
from ..geometry.sets import BoxSet, HSet, SetLike, as_hset, sets_intersect
from ._errors import PlanningError

__all__ = ["algorithm2", "algorithm3"]

#: Containment in Algorithm 2 is tested strictly (points on a facet count as outside).
_STRICT = -1e-12
#: Fractions of the way from the entry point to the anchor tried for an interpolated sample.
_DEPTHS = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0])


@runtime_checkable
class SetBuilder(Protocol):
    """Algorithm 2's set builder: ``y_s -> (set containing y_s, alpha)``.

    ``checked=True`` says that ``y_s`` is a valid center already (finite, in the workspace,
    clearance ``> d_safe``), so the builder need not validate it again.
    """

    def __call__(self, y_s: FloatArray, checked: bool = False) -> tuple[SetLike, float]: ...

    def first_inside(self, samples: FloatArray, tol: float) -> NDArray[np.int64] | None:
        """Per sample as a center, the earliest sample in its set (slack ``tol``, -1: none).

        ``None`` if the builder cannot tell in advance (then the samples are tested per set).
        """
        ...


def _enter_t(S: SetLike, p: FloatArray, q: FloatArray) -> float:
    """Smallest ``t`` in [0, 1] with ``p + t (q - p)`` in ``S`` (``q`` must be in ``S``).

    A :class:`BoxSet` runs in Python floats: its rows ``[I; -I]`` make ``A p = [p; -p]`` exact,
    so the entering facets' ratios ``(b - A p) / (A d)`` are the same operations on the same
    numbers as on arrays (a handful of floats instead of a dozen numpy calls).
    """
    if isinstance(S, BoxSet):
        t = 0.0
        for lo, hi, pk, qk in zip(S.lo.tolist(), S.hi.tolist(), p.tolist(), q.tolist(),
                                  strict=True):
            dk = qk - pk
            if dk < 0:  # the facet e_k y <= hi_k: (hi_k - p_k) / d_k
                t = max(t, (hi - pk) / dk)
            elif dk > 0:  # -e_k y <= -lo_k: (-lo_k - (-p_k)) / (-d_k)
                t = max(t, (-lo - -pk) / -dk)
        return min(t, 1.0)
    d = q - p
    num = S.b - S.A @ p
    den = S.A @ d
    r = np.divide(num, den, out=np.full(den.shape, -np.inf), where=den < 0)  # entering facets
    t = np.max(r, initial=0.0)
    return min(float(t), 1.0)  # t >= 0 (the initial value)


def algorithm2(
    samples: FloatArray,
    target: Polytope,
    build: SetBuilder | Callable[[FloatArray], tuple[SetLike, float]],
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
    build : SetBuilder or callable
        ``y_s -> (set, alpha)``; the set must contain ``y_s``. A :class:`SetBuilder` (the
        builders of ``make_builder``) also gets ``checked=True`` for the samples interpolated
        inside one of its sets (which lie in the workspace; their clearance is checked here), and
        may give the earliest sample inside every set around a sample in advance.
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
    # built backwards: appended here, reversed at the end (the first set is ``sets[-1]``)
    sets: list[SetLike] = [target]
    centers: list[FloatArray] = []
    alphas: list[float] = []
    anchor = samples[-1]
    n_interp = 0
    # the earliest sample inside each set built around a sample, if the builder knows them all
    builder = build if isinstance(build, SetBuilder) else None
    first_in = builder.first_inside(samples[:N], _STRICT) if builder is not None else None
    center = -1  # index of the first set's center among the samples (-1: target, interpolated)
    while L > 0:
        if len(centers) >= cap:
            raise PlanningError(
                f"Algorithm 2 built {cap} sets without reaching the start; the samples' segments "
                "probably pass too close to an obstacle or the workspace boundary"
            )
        first = sets[-1]
        if first_in is not None and center >= 0:
            i = int(first_in[center])  # the earliest overall: inside buf[:L] iff below L
            interp = not 0 <= i < L
        else:
            inside = np.asarray(first.contains(buf[:L], tol=_STRICT))
            i = int(inside.argmax())
            interp = not inside[i]
        if interp:
            p_end = buf[L - 1]
            t = _enter_t(first, p_end, anchor)
            # candidates between the entry point and the anchor: the nearest to P[End] whose
            # clearance margin is at least half the best one (interior, hence safe, and not
            # hugging an obstacle so that the next set is not degenerate)
            ts = t + (1.0 - t) * _DEPTHS * (depth / 0.1)
            ts = np.minimum(np.maximum(ts, t), 1.0)  # np.clip's operations
            cand = p_end + ts[:, None] * (anchor - p_end)
            ok = first.contains(cand, tol=_STRICT)
            cl = clearance(cand) - d_safe
            ok &= cl > 0
            y_new = None
            if ok.any():
                best = float(cl[ok].max())
                pick = int((ok & (cl >= 0.5 * best)).argmax())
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
        y_s = buf[i].copy()
        L = i
        # an interpolated sample inside a built set is a valid center (the target need not lie
        # in the workspace exactly: a sample in it is checked by the builder)
        if builder is not None:
            S, a = builder(y_s, checked=interp and bool(centers))
        else:
            S, a = build(y_s)
        center = -1 if interp else i
        sets.append(S)
        centers.append(y_s)
        alphas.append(a)
        anchor = y_s
    return sets[::-1], np.array(centers[::-1]), np.array(alphas[::-1]), n_interp


def _boxes(sets: Sequence[SetLike]) -> tuple[FloatArray, FloatArray] | None:
    """Bounds ``(lo, hi)`` of all sets when every set is a box, else ``None``."""
    if all(S.is_box for S in sets):
        return np.array([S.bounds[0] for S in sets]), np.array([S.bounds[1] for S in sets])
    return None


def _algorithm3_boxes(lo: FloatArray, hi: FloatArray, block: int = 256
                      ) -> tuple[list[int], FloatArray]:
    """:func:`algorithm3` for boxes ``(K, n)``, the furthest later neighbours in one pass.

    The furthest later intersecting box of every box comes from one comparison of all pairs
    (in blocks of rows), then the chain is followed; the references are the centers of the
    kept pairs' intersections (the same arithmetic as box by box).
    """
    K, n = lo.shape
    last = np.zeros(max(K - 1, 0), dtype=np.int64)
    cols = np.arange(K)
    # min(hi_j, hi_i) >= max(lo_j, lo_i) on an axis iff all four bounds pairs are ordered
    valid = np.all(hi >= lo, axis=1)
    loT, hiT = lo.T.copy(), hi.T.copy()
    for s in range(0, K - 1, block):
        rows = np.arange(s, min(K - 1, s + block))
        ok = (cols[None, :] > rows[:, None]) & valid[None, :] & valid[rows, None]
        for k in range(n):
            ok &= hiT[k][rows, None] >= loT[k][None, :]
            ok &= hiT[k][None, :] >= loT[k][rows, None]
        last[rows] = K - 1 - np.argmax(ok[:, ::-1], axis=1)
    kept = [0]
    while kept[-1] < K - 1:
        kept.append(int(last[kept[-1]]))
    j, i = np.array(kept[:-1], dtype=np.int64), np.array(kept[1:], dtype=np.int64)
    refs = 0.5 * (np.maximum(lo[j], lo[i]) + np.minimum(hi[j], hi[i]))
    return kept, refs.reshape(len(kept) - 1, lo.shape[1])


def _chebyshev_center(Sj: HSet, Si: HSet) -> FloatArray:
    """Chebyshev center of ``Sj ∩ Si`` (rows normalised, one HiGHS LP)."""
    A = np.vstack([Sj.A, Si.A])
    nrm = np.linalg.norm(A, axis=1)
    ball = chebyshev_ball(A / nrm[:, None], np.concatenate([Sj.b, Si.b]) / nrm)
    if ball is None:
        raise PlanningError("the Chebyshev center LP of an intersection of neighbouring sets "
                            "failed; the sets do not intersect")
    return ball[0]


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
    if boxes is not None:
        return _algorithm3_boxes(*boxes)
    light = [as_hset(S) for S in sets]
    if bboxes is None:
        bboxes = (np.array([S.lo for S in light]), np.array([S.hi for S in light]))
    blo, bhi = bboxes
    kept = [0]
    refs: list[FloatArray] = []
    j = 0
    while j < K - 1:
        cand = np.flatnonzero(
            np.all(np.minimum(bhi[j], bhi[j + 1 :]) >= np.maximum(blo[j], blo[j + 1 :]), axis=1)
        )
        i = j + 1
        Sj = light[j]
        for c in cand[::-1]:
            if c == 0 or sets_intersect(Sj, light[j + 1 + int(c)]):
                i = j + 1 + int(c)
                break
        refs.append(_chebyshev_center(Sj, light[i]))
        kept.append(i)
        j = i
    return kept, np.array(refs).reshape(len(kept) - 1, sets[0].dim)
