"""The online box growth replayed: a new seed whose box is provably the last one's, ungrown.

:meth:`~.box.BoxSetGrower.grow_box` pushes the faces of a seed box ``[lo, hi]`` one by one, in
an order set by the proposal, each as far as the workspace and the obstacles ahead allow. The
safety filter grows a box from every step's seed (the bounding box of the output and the rest
of its plan), which moves a little from step to step, while the grown box mostly does not. A
:class:`GrowthRecord` of the last growth holds conditions on a new seed under which its growth
(with the same face order) gives every face exactly the value it got, or the new seed's own
coordinate where the face did not move; :meth:`GrowthRecord.replay` tests them, a few float
comparisons and the exact re-evaluation of the face limits that depend on the seed.

In the *h-frame* a face's coordinate is ``hi[k]`` (upper face) or ``-lo[k]`` (lower face, as in
``h = [hi; -lo]``): the lower faces run negated in the growth (negation is exact), so both grow
``x -> max(x, lim)`` where ``lim`` is the smallest of the face's start (the workspace) and the
limits ``v = c - sqrt(d2 - r2)`` of the obstacles ahead (``c >= x - 1e-12``) with ``r2 < d2``.
``r2`` (:func:`gap2`) is the obstacle's squared gap to the box on the other axes when the face is
pushed: the seed's coordinates there, or the values of the faces pushed before. Why the
conditions suffice, per face (every obstacle ahead bounds the limit from below by ``c - dd``,
so the limit is that of testing every obstacle ahead, the growth's culling aside):

* a face that moved (``lim > x``) must get the same ``lim``: no obstacle behind comes ahead
  (``x'`` beyond the last one behind, by monotone rounding of ``x' - 1e-12``), ``x' <= lim``
  (``x' = lim`` keeps the value; the obstacle that set ``lim`` stays ahead, and one that goes
  behind did not set it), the obstacle that set ``lim`` giving it again (its gap terms that
  are zero stay zero, or its limit is re-evaluated exactly when the seed enters it) and every
  other one no lower (a gap never shrinks where the seed does not enter it; where it does, the
  seed's coordinate is bounded by a value at which the limit, evaluated exactly, is no lower,
  so it is no lower up to it by monotone rounding, or the limit is re-evaluated);
* a face that did not move keeps the new seed's coordinate if some limit stays ``<= x'``: the
  start, or the obstacle that set ``lim`` (still ahead; its zero gap terms stay zero, or its
  limit re-evaluated against ``x'``).

A record of a seed that is not finite is never replayed, nor one the grower keeps only for its
face order (a growth in a new order is not recorded: it seldom repeats). A replay leaves the
grower's other state to the caller (the same as after the growth).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

__all__ = ["GrowthRecord", "face_value", "gap2"]

#: Kinds of the re-evaluated limits: equal to the recorded one, no lower than the face's
#: limit, no higher than the new seed's coordinate of the face.
_EQ, _GE, _LE = 0, 1, 2
#: An obstacle ahead: ``(c, ol, oh, v)`` (``v`` None: ``r2 >= d2``).
Candidate = tuple[float, Sequence[float], Sequence[float], "float | None"]


def gap2(ol: Sequence[float], oh: Sequence[float], lo: Sequence[float], hi: Sequence[float],
         axes: Iterable[int]) -> float:
    """Squared distance of the boxes ``[lo, hi]`` and ``[ol, oh]`` over ``axes`` (in order)."""
    g2 = 0.0
    for j in axes:
        gj, gj2 = ol[j] - hi[j], lo[j] - oh[j]
        if gj2 > gj:
            gj = gj2
        if gj > 0.0:
            g2 += gj * gj
    return g2


def face_value(c: float, ol: Sequence[float], oh: Sequence[float], lo: Sequence[float],
               hi: Sequence[float], axes: Iterable[int], d2: float) -> float | None:
    """The limit ``c - sqrt(d2 - r2)`` of an obstacle ahead of a face (None: ``r2 >= d2``)."""
    r2 = gap2(ol, oh, lo, hi, axes)
    return c - math.sqrt(d2 - r2) if r2 < d2 else None


class GrowthRecord:
    """Conditions on a seed under which the recorded growth's box is its box (module docstring).

    Parameters
    ----------
    faces : list of (axis, side)
        The growth's face order.
    lo, hi : list of float
        The seed box (not modified).
    keep : bool
        Record the conditions (False: only the face order, never replayed).
    """

    __slots__ = ("_checks", "_moved", "_n", "_seed", "faces", "lower", "upper", "valid")

    def __init__(self, faces: list[tuple[int, int]], lo: list[float], hi: list[float],
                 keep: bool = True) -> None:
        n = self._n = len(lo)
        self.faces = faces
        #: whether the record may be replayed (``keep`` and a finite seed; else only the faces)
        self.valid = keep and math.isfinite(sum(hi) + sum(lo))
        if not self.valid:
            return
        #: per h-frame coordinate the closed interval ``[lower, upper]`` a new seed must lie in
        self.lower, self.upper = [-math.inf] * (2 * n), [math.inf] * (2 * n)
        self._seed = [True] * (2 * n)  # the coordinate is still the seed's (not moved)
        self._moved: list[tuple[int, float]] = []  # (h index, value) of the moved faces
        #: re-evaluated limits (kind, c, ol, oh, axes, faces moved before, reference)
        self._checks: list[tuple[int, float, Sequence[float], Sequence[float], Iterable[int],
                                 tuple[tuple[int, float], ...], float]] = []

    def _low(self, q: int, b: float) -> None:
        if b > self.lower[q]:
            self.lower[q] = b

    def _up(self, q: int, b: float) -> None:
        if b < self.upper[q]:
            self.upper[q] = b

    def _terms(self, ol: Sequence[float], oh: Sequence[float], lo: list[float], hi: list[float],
               axes: Iterable[int]) -> tuple[list[tuple[int, float]], bool]:
        """The bounds that keep the seed's zero gap terms zero, and whether it enters a term.

        A term of axis ``j`` (:func:`gap2`) is ``ol[j] - hi[j]``, ``lo[j] - oh[j]`` or 0;
        ``ol[j] - hi[j] <= 0`` iff ``hi[j] >= ol[j]`` and ``lo[j] - oh[j] <= 0`` iff
        ``-lo[j] >= -oh[j]`` (exact signs of a difference).
        """
        n, seed, conds, enters = self._n, self._seed, [], False
        for j in axes:
            a, b = ol[j] - hi[j], lo[j] - oh[j]
            if seed[j]:
                if a > 0.0 and not b > a:
                    enters = True
                else:
                    conds.append((j, ol[j]))
            if seed[n + j]:
                if b > a and b > 0.0:
                    enters = True
                else:
                    conds.append((n + j, -oh[j]))
        return conds, enters

    def _entering(self, ol: Sequence[float], oh: Sequence[float], lo: list[float],
                  hi: list[float], axes: Iterable[int]) -> int | None:
        """The seed coordinate that enters a positive gap term (-1: several; None: none)."""
        q = None
        n, seed = self._n, self._seed
        for j in axes:
            a, b = ol[j] - hi[j], lo[j] - oh[j]
            p = j if a > 0.0 and not b > a else n + j if b > a and b > 0.0 else -1
            if p >= 0 and seed[p]:
                if q is not None:
                    return -1
                q = p
        return q

    def _bound_gap(self, cand: Candidate, q: int, lim: float, lo: list[float],
                   hi: list[float], axes: Iterable[int], d2: float) -> bool:
        """Bound the one seed coordinate ``q`` in the gap of an obstacle that does not set lim.

        Its term is ``ol[j] - hi[j]`` (``q = j``) or ``lo[j] - oh[j]`` (``q = n + j``), which
        grows as ``q``'s h-frame value falls; every other term stays or grows. At ``T``, where
        the term alone needs ``r2 >= d2 - (c - lim)^2`` (``d2`` if ``c <= lim``), the limit is
        evaluated exactly: no lower than ``lim`` (or ``r2 >= d2``) there, it is so for every
        value ``<= T`` (monotone rounding). Then ``upper[q] <= max(value, T)``; False: no bound.
        """
        if q < 0:
            return False
        c, ol, oh = cand[0], cand[1], cand[2]
        n = self._n
        j = q if q < n else q - n
        need = d2 - (c - lim) * (c - lim) if c > lim else d2
        g = math.sqrt(need) if need > 0.0 else 0.0
        t = (ol[j] if q < n else -oh[j]) - g
        t -= 1e-12 * (1.0 + abs(t))  # below the rounding of the guess
        blo, bhi = lo[:], hi[:]
        if q < n:
            bhi[j] = t
        else:
            blo[j] = -t
        v = face_value(c, ol, oh, blo, bhi, axes, d2)
        if v is not None and not v >= lim:
            return False
        s = self._value_of(q, lo, hi)
        self._up(q, t if t > s else s)
        return True

    def _value_of(self, q: int, lo: list[float], hi: list[float]) -> float:
        """The h-frame value of coordinate ``q`` of the box ``[lo, hi]``."""
        return hi[q] if q < self._n else -lo[q - self._n]

    def face(self, k: int, up: bool, x: float, lim: float, start: float,
             cands: Sequence[Candidate], last: float | None,
             lo: list[float], hi: list[float], axes: Iterable[int], dd: float, d2: float) -> None:
        """Record one face before it is pushed to ``max(x, lim)`` (h-frame).

        ``x``: the face's coordinate (the seed's); ``start``: the workspace limit; ``dd``, ``d2``:
        the grower's distance and its square; ``cands``:
        the obstacles ahead evaluated, in order; ``last``: ``c`` of the last obstacle behind
        (None: none); ``lo``, ``hi``: the box now.
        """
        if not self.valid:
            return
        f = k if up else self._n + k
        att, att_conds, att_enters = None, [], False  # the obstacle that set lim
        if lim != start:
            for cand in cands:
                if cand[3] == lim:
                    conds, enters = self._terms(cand[1], cand[2], lo, hi, axes)
                    if att is None or (att_enters and not enters):
                        att, att_conds, att_enters = cand, conds, enters
                    if not enters:
                        break
        moved = tuple(self._moved)
        if not lim > x:  # the face stays at the seed's coordinate
            if att is not None:
                self._up(f, att[0] if att[0] > x else x)  # the obstacle stays ahead
            if att is not None and att_enters:
                self._checks.append((_LE, att[0], att[1], att[2], axes, moved, float(f)))
                return
            self._low(f, lim)
            for q, b in att_conds:
                self._low(q, b)
            return
        if last is not None:  # last < fl(x' - 1e-12): checked at t, monotone beyond it
            t = last + 2e-12
            self._low(f, (t if t < x else x) if last < t - 1e-12 else x)
        # x' <= lim (x' = lim: the same value; not -0.0): the obstacle that set lim, whose
        # c >= lim, stays ahead; one that leaves (x' beyond its c) did not set lim
        self._up(f, lim if lim != 0.0 else -5e-324)
        if att is not None and att_enters:
            self._checks.append((_EQ, att[0], att[1], att[2], axes, moved, lim))
        for q, b in att_conds:
            self._low(q, b)
        for cand in cands:
            if cand is att or cand[0] - dd >= lim:  # the latter can never lower lim
                continue
            e = self._entering(cand[1], cand[2], lo, hi, axes)
            if e is not None and not self._bound_gap(cand, e, lim, lo, hi, axes, d2):
                self._checks.append((_GE, cand[0], cand[1], cand[2], axes, moved, lim))
        self._seed[f] = False
        self._moved.append((f, lim))

    def replay(self, lo: list[float], hi: list[float], d2: float) -> bool:
        """Whether the seed ``[lo, hi]`` grows the recorded box; if so ``lo``, ``hi`` become it.

        The same face order is the caller's test. False (always, for a record that is not
        :attr:`valid`) changes nothing.
        """
        if not self.valid:
            return False
        n = self._n
        s = hi + [-x for x in lo]
        for a, x, b in zip(self.lower, s, self.upper, strict=True):
            if not a <= x <= b:  # a NaN fails
                return False
        for kind, c, ol, oh, axes, moved, ref in self._checks:
            blo, bhi = lo, hi  # the box when the face is pushed (the seed, if none moved before)
            if moved:
                blo, bhi = lo[:], hi[:]
                for q, val in moved:
                    if q < n:
                        bhi[q] = val
                    else:
                        blo[q - n] = -val
            v = face_value(c, ol, oh, blo, bhi, axes, d2)
            if kind == _EQ:
                if v is None or v != ref:
                    return False
            elif kind == _GE:
                if v is not None and not v >= ref:
                    return False
            elif v is None or not v <= s[int(ref)]:
                return False
        for q, val in self._moved:
            if q < n:
                hi[q] = val
            else:
                lo[q - n] = -val
        return True
