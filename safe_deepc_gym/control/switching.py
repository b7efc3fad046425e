"""Target switching of Algorithm 4 over a sequence of safe sets ``Y_0, ..., Y_{M-1}``.

The last set is the target. At the first step the active set is the highest-index set that
contains the measured output ``y_0``. Afterwards the index increases while ``y_t`` lies in the
current set *and* the next one (``y_t in Y_i ∩ Y_{i+1}``: the reference of ``Y_i`` lies in that
intersection, so the contraction of (11)/(12) towards it leads there), and never decreases unless
``y_t`` has left the current set; then it becomes the highest set containing ``y_t``. If ``y_t``
lies in no set, the index is kept and the step is flagged ``outside``.

:func:`next_active_set` is the rule on a membership mask (any membership test);
:class:`SetSwitcher` adds the membership tests of half-space sets (one matrix-vector product for
all sets) and keeps the active index; :meth:`SetSwitcher.contains_active` is the active set's
own test (:meth:`SetSwitcher.contains`), answered from :meth:`SetSwitcher.update`'s product when
that one passed the set with a margin above both rounding errors (the stacked product and a
set's own may round differently). From an active set on, :meth:`SetSwitcher.update` first
tests the few sets the rule looks at in Python floats (sets of up to :data:`_PY_ROWS` rows in
2-D/3-D): a verdict beyond that margin is the product's, so the stacked product is formed only
when the active set is left or a verdict is within the margin. :func:`carrot_reference` is
the reference of the tracking term with a ``lookahead`` (a point at most ``lookahead`` ahead of
``y_t`` on the segment to ``y_r``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import BoolArray, FloatArray
from safe_deepc_gym.control.stall import distance

__all__ = ["SetSwitcher", "carrot_point", "carrot_reference", "next_active_set"]

#: Sets of up to this many rows (in 2-D or 3-D) are tested in Python floats first.
_PY_ROWS = 16


def next_active_set(prev: int | None, inside: Sequence[bool] | BoolArray
                    ) -> tuple[int, bool, bool]:
    """One step of Algorithm 4's switching rule.

    Parameters
    ----------
    prev : int or None
        The active index of the previous step (``None`` at the first step).
    inside : sequence of bool
        ``inside[j]``: the measured output lies in set ``j``.

    Returns
    -------
    (active, switched, outside)
        The new index, whether it changed (never at the first step), and whether the output
        lies in no set (first step) or neither in the active set nor in any other.
    """
    ins = np.asarray(inside, dtype=bool).tolist()  # Python bools: no numpy scalars below
    idx = [k for k, v in enumerate(ins) if v]
    if prev is None:
        return (max(idx) if idx else 0), False, not idx
    i = prev
    if ins[i]:
        while i + 1 < len(ins) and ins[i + 1]:
            i += 1
        outside = False
    elif idx:
        i = max(idx)
        outside = False
    else:
        outside = True
    return i, i != prev, outside


class SetSwitcher:
    """Active-set index of Algorithm 4 over half-space sets ``{p : F p <= h}``.

    Parameters
    ----------
    sets : sequence of (F, h)
        The sets in plan order (the last the target).
    set_tol : float
        Tolerance of the membership tests (``F p <= h + set_tol``).
    """

    def __init__(self, sets: Sequence[tuple[FloatArray, FloatArray]], set_tol: float) -> None:
        self.sets = list(sets)
        self.set_tol = float(set_tol)
        self._F_all = np.vstack([A for A, _ in self.sets])
        self._h_all = np.concatenate([b for _, b in self.sets])
        self._offsets = np.cumsum([0] + [A.shape[0] for A, _ in self.sets[:-1]])
        self._h_tol = [b + self.set_tol for _, b in self.sets]  # the bounds of contains
        ends = np.cumsum([A.shape[0] for A, _ in self.sets]).tolist()
        self._bounds = list(zip([0, *ends[:-1]], ends, strict=True))  # rows in _F_all
        self.active: int | None = None
        # contains_active from update's product (module doc): |F p| <= l1 |p|_inf and |h| are
        # bounded so that no sum overflows below _p_safe; the margin of set j at |p|_inf = a is
        # K u (l1_j a + |h|_j + |tol|) + tiny (K = 4 n + 8: twice the error of both tests)
        u, n = 2.0 ** -53, self._F_all.shape[1]
        l1 = [float(np.abs(A).sum(axis=1).max(initial=0.0)) for A, _ in self.sets]
        hm = [float(np.abs(b).max(initial=0.0)) for _, b in self.sets]
        fin = bool(np.all(np.isfinite(self._F_all)) and np.all(np.isfinite(self._h_all)))
        big = max([*l1, *hm, abs(self.set_tol), 1.0])
        full = all(A.shape[0] > 0 for A, _ in self.sets)  # max over every set's rows
        self._p_safe = 1e300 / big if fin and full and big < 1e300 else -1.0
        k = (4.0 * n + 8.0) * u
        self._margin = [(k * a, k * (b + abs(self.set_tol)) + 1e-290)
                        for a, b in zip(l1, hm, strict=True)]
        self._passed: tuple[int, FloatArray] | None = None  # (j, p): update's verdict margin
        # the certain verdicts of update's first test (module doc): every small set's rows as
        # Python floats (F_r..., h_r), None for a set of more rows or another dimension
        self._rows_py = [[(*f, c) for f, c in zip(A.tolist(), b.tolist(), strict=True)]
                         if A.shape[0] <= _PY_ROWS and n in (2, 3) else None
                         for A, b in self.sets]

    @property
    def n_sets(self) -> int:
        """Number of sets."""
        return len(self.sets)

    def reset(self) -> None:
        """Forget the active set (a new episode)."""
        self.active = None
        self._passed = None

    def contains(self, j: int, p: FloatArray) -> bool:
        """Whether set ``j`` contains ``p``."""
        return all((self.sets[j][0].dot(p) <= self._h_tol[j]).tolist())

    def contains_active(self, p: FloatArray) -> bool:
        """``contains(active, p)`` (index 0 before the first step) after ``update(p)``.

        True without a product when :meth:`update` found every row of the active set at
        ``F p - h <= set_tol - E``: ``E`` bounds the difference of the two tests' roundings
        (each product within ``gamma_n sum |F_ik p_k|`` of the exact one, whatever the order of
        the sums; the subtraction and ``h + set_tol`` within an ulp), so ``contains`` passes
        too; otherwise :meth:`contains` itself.
        """
        j = self.active or 0
        ps = self._passed
        if ps is not None and ps[0] == j and ps[1] is p:
            return True
        return self.contains(j, p)

    def inside_all(self, p: FloatArray) -> BoolArray:
        """Boolean array: which sets contain ``p`` (one matrix-vector product)."""
        viol = self._F_all @ p - self._h_all
        return np.maximum.reduceat(viol, self._offsets) <= self.set_tol

    def update(self, p: FloatArray, pl: list[float] | None = None) -> tuple[bool, bool]:
        """Switch for the measured position ``p``; returns ``(switched, outside)``.

        The rule of :func:`next_active_set` on the tests of :meth:`inside_all` (the same
        product, subtraction and comparisons: without NaN, every row of a set passes iff its
        largest does), looking only at the sets the rule needs: the active one and its
        successors while they contain ``p``, else the sets from the last down to the first
        that contains it; from an active set on, first with the certain verdicts of
        :meth:`_certain` (no product). An output that could overflow the sums: the rows'
        boolean tests. ``pl``: ``p.tolist()`` if the caller has it.
        """
        self._passed = None
        if pl is None:
            pl = p.tolist()
        if not (pl and (t := sum(pl)) == t  # not NaN
                and (pa := max(-min(pl), max(pl))) <= self._p_safe):  # no overflow below
            return self._update_rows(((self._F_all.dot(p) - self._h_all) <= self.set_tol
                                      ).tolist())
        if (prev := self.active) is not None and (r := self._certain(prev, p, pl, pa)):
            return r
        # no overflow, no NaN: all(x <= tol) over a set's rows is max(x) <= tol
        mx = np.maximum.reduceat(self._F_all.dot(p) - self._h_all, self._offsets).tolist()
        tol, prev, n = self.set_tol, self.active, len(mx)
        if prev is not None and mx[prev] <= tol:
            i = prev
            while i + 1 < n and mx[i + 1] <= tol:
                i += 1
        else:
            i = n - 1  # the highest set that contains p
            while i >= 0 and not mx[i] <= tol:
                i -= 1
        if i >= 0:
            self.active = i
            a, b = self._margin[i]
            if mx[i] <= tol - (a * pa + b):
                self._passed = (i, p)
            return prev is not None and i != prev, False
        if prev is None:  # in no set: the index is kept (0 at the first step)
            self.active = 0
        return False, True

    def _certain(self, prev: int, p: FloatArray, pl: list[float], pa: float
                 ) -> tuple[bool, bool] | None:
        """:meth:`update` from the active set on, where every verdict it needs is certain.

        The largest ``F_r p - h_r`` of a set in Python floats (:meth:`_py_max`) lies within the
        set's margin ``a |p|_inf + b`` of the stacked product's (and of :meth:`contains`'):
        below ``set_tol`` by more than the margin the set contains ``p`` for both tests (and
        the active set's own test needs no product), above by more it does not. ``None``
        (the product decides) when the active set is not certainly inside, a verdict is not
        certain or a set is not small.
        """
        tol, mg, n = self.set_tol, self._margin, len(self._rows_py)
        v = self._py_max(prev, pl)
        a, b = mg[prev]
        if v is None or not v <= tol - (a * pa + b):
            return None
        i = prev
        while i + 1 < n:
            v = self._py_max(i + 1, pl)
            if v is None:
                return None
            a, b = mg[i + 1]
            m = a * pa + b
            if v <= tol - m:
                i += 1
            elif v > tol + m:
                break
            else:
                return None
        self.active, self._passed = i, (i, p)  # set i passed with the margin
        return i != prev, False

    def _py_max(self, k: int, pl: list[float]) -> float | None:
        """``max_r F_r p - h_r`` of set ``k`` in Python floats (``None``: not a small set)."""
        rows = self._rows_py[k]
        if rows is None:
            return None
        m = -math.inf  # loops: cheaper than max() of a list comprehension for a few rows
        if len(pl) == 2:
            p0, p1 = pl
            for f0, f1, c in rows:
                if (v := f0 * p0 + f1 * p1 - c) > m:
                    m = v
            return m
        p0, p1, p2 = pl
        for f0, f1, f2, c in rows:
            if (v := f0 * p0 + f1 * p1 + f2 * p2 - c) > m:
                m = v
        return m

    def _update_rows(self, rows: list[bool]) -> tuple[bool, bool]:
        """:meth:`update` on the rows' boolean tests (``F p - h <= set_tol``)."""
        bounds, prev = self._bounds, self.active
        if prev is not None:
            a, b = bounds[prev]
            if all(rows[a:b]):
                i, n = prev, len(bounds)
                while i + 1 < n:
                    a, b = bounds[i + 1]
                    if not all(rows[a:b]):
                        break
                    i += 1
                self.active = i
                return i != prev, False
        for k in range(len(bounds) - 1, -1, -1):  # the highest set that contains p
            a, b = bounds[k]
            if all(rows[a:b]):
                self.active = k
                return prev is not None and k != prev, False
        if prev is None:  # in no set: the index is kept (0 at the first step)
            self.active = 0
        return False, True


def carrot_point(y_r: Sequence[float], p: Sequence[float], lookahead: float, n: float
                 ) -> list[float]:
    """:func:`carrot_reference` on Python floats (the same operations entry by entry).

    ``list(y_r)`` when ``n = ||y_r - p|| <= lookahead`` (``n``: from
    :func:`~safe_deepc_gym.control.stall.distance`), else ``p + (lookahead / n) (y_r - p)``.
    """
    if n <= lookahead:
        return list(y_r)
    k = lookahead / n
    return [a + k * (b - a) for a, b in zip(p, y_r, strict=True)]


def carrot_reference(y_r: FloatArray, p: ArrayLike, lookahead: float | None) -> FloatArray:
    """Reference of the tracking term: ``y_r``, or the point ``lookahead`` ahead of ``p``.

    Parameters
    ----------
    y_r : ndarray (n_pos,)
        The set's reference.
    p : array_like (n_pos,)
        Measured position.
    lookahead : float or None
        Carrot distance (output units); ``None``: ``y_r``.

    Returns
    -------
    ndarray (n_pos,)
        ``y_r`` (a copy) when ``lookahead`` is ``None`` or ``y_r`` is within it, otherwise
        ``p + lookahead (y_r - p) / ||y_r - p||`` (:func:`carrot_point`).
    """
    if lookahead is None:
        return y_r.copy()
    pp = np.asarray(p, dtype=np.float64).ravel()
    n = distance(pp, y_r)  # ||p - y_r||: the same squares as ||y_r - p||
    return np.array(carrot_point(y_r.tolist(), pp.tolist(), lookahead, n), dtype=np.float64)
