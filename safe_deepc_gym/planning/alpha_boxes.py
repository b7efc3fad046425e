"""The exact alpha of problem (6) for boxes: a closed form, on arrays or on Python floats.

With a box workspace and box obstacles the per-axis gaps of ``Ybar(y_s, alpha)`` to an obstacle
are linear in ``alpha``, ``dist^2(alpha)`` is piecewise quadratic and its crossing with
``d_min^2`` is solved in closed form (:func:`_box_crossing`). That one implementation runs on
two evaluators: numpy arrays over all sample-obstacle pairs (:func:`alpha_boxes`, the batches
of Algorithm 2) and Python floats for one center (:func:`alpha_box_one`, Algorithm 2's
interpolated samples and the safety filter's grower: a few dozen numpy calls on tiny arrays
cost ~10x more than the float arithmetic). Both perform the same IEEE operations in the same
order, so a center gets the same bits either way.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._typing import FloatArray
from ._errors import PlanningError
from .scene_geometry import SceneGeometry

__all__ = ["alpha_box_one", "alpha_boxes"]


class _ArrayOps:
    """The operations of :func:`_box_crossing` on arrays (one element per sample-obstacle pair)."""

    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    sqrt = staticmethod(np.sqrt)
    any = staticmethod(np.any)

    @staticmethod
    def div(cond: Any, num: Any, den: Any, fill: float) -> Any:
        """``num / den`` where ``cond``, else ``fill`` (no division elsewhere)."""
        return np.divide(num, den, out=np.full(np.shape(num), fill), where=cond)


class _FloatOps:
    """The same operations on Python floats (one pair): no numpy call per operation.

    ``max``/``min`` return their first argument on ties, as ``np.maximum``/``np.minimum`` do
    (the arguments are never NaN), so both give the same bits.
    """

    maximum = staticmethod(max)
    minimum = staticmethod(min)
    sqrt = staticmethod(math.sqrt)
    any = staticmethod(bool)

    @staticmethod
    def where(cond: Any, x: Any, y: Any) -> Any:
        """``x if cond else y``."""
        return x if cond else y

    @staticmethod
    def div(cond: Any, num: Any, den: Any, fill: float) -> Any:
        """``num / den`` where ``cond``, else ``fill``; IEEE ``x / 0`` as numpy's."""
        if not cond:
            return fill
        if den:
            return num / den
        if num == 0 or num != num:
            return math.nan
        return math.copysign(math.inf, num) * math.copysign(1.0, den)


def _box_crossing(ops: Any, c1: Any, c2: Any, hg: Any, lg: Any, d2: float
                  ) -> tuple[Any, Any, Any]:
    """Closed-form crossing of the piecewise-quadratic ``dist^2(alpha) = d^2`` (box pairs).

    Per axis ``k`` the gap of ``Ybar(y, a)`` to an obstacle box is ``max(0, c_k - a e_k)``
    with ``c_k = max(c1_k, c2_k, 0)`` the gap of ``y`` (``c1 = lo_O - y``, ``c2 = y - hi_O``)
    and ``e_k >= 0`` the distance of ``y`` to the workspace face on that side (``hg = hi_W -
    y`` or ``lg = y - lo_W``). ``dist^2(a)`` is convex, decreasing and quadratic between the
    breakpoints ``c_k / e_k``; walking the pieces left to right (at most ``n + 1``) and taking
    the smaller root of the active quadratic gives the crossing exactly. Pairs for which the
    whole workspace keeps ``d`` get ``alpha = 1``.

    One implementation for two evaluators: ``ops`` is :class:`_ArrayOps` (the arguments are
    ``(n, p)`` arrays, a row per axis over ``p`` pairs) or :class:`_FloatOps` (lists of ``n``
    Python floats of one pair).

    Returns
    -------
    alpha : the pairs' alphas in ``[0, 1]``
    bad : whether a pair fails the distance check at its alpha (a bug if ever true)
    gap2 : the squared distance of ``y`` to the obstacle, the squares of the gaps summed
        axis by axis from 0: the operations and order of :meth:`SceneGeometry.clearance`
        (``np.sum`` over a short axis), so ``sqrt(gap2)`` is its value (the bits of
        ``check_samples``' test)
    """
    where, maximum, minimum, div = ops.where, ops.maximum, ops.minimum, ops.div
    inf = math.inf
    ax = range(len(c1))
    # Sums over the axes run in two lanes from 0, even and odd axes, added at the end: the
    # order of numpy's (two-lane SIMD) einsum that this closed form used before, ``(x0 + x2) +
    # x1`` in 3-D, the same on arrays and on floats.
    c, e, bp = [], [], []
    g0 = g1 = 0.0  # |gap at alpha = 1|^2, even and odd lanes
    y2 = 0.0  # |gap of y|^2, in the order of SceneGeometry.clearance
    for k in ax:
        c1k, c2k = c1[k], c2[k]
        ck = maximum(maximum(c1k, c2k), 0.0)  # = max(where(c1 >= c2, c1, c2), 0)
        pos = ck > 0
        ek = where(pos, where(c1k >= c2k, hg[k], lg[k]), 0.0)
        c.append(ck)
        e.append(ek)
        bp.append(where(pos, div(ek > 0, ck, ek, inf), -1.0))
        g = maximum(ck - ek, 0.0)
        y2 = y2 + ck * ck
        if k & 1:
            g1 = g1 + g * g
        else:
            g0 = g0 + g * g
    bind = g0 + g1 < d2
    a: Any = 0.0
    r: Any = 0.0  # no crossing found (cannot happen for a valid center): 0
    todo = bind
    for _ in range(len(c) + 1):
        if not ops.any(todo):
            break
        s0 = s1 = b0 = b1 = q0 = q1 = 0.0
        nxt: Any = inf
        for k in ax:
            act = bp[k] > a
            ea = e[k] * act  # c, e >= 0: the same as where(act, ., 0)
            ca = c[k] * act
            if k & 1:
                s1, b1, q1 = s1 + ea * ea, b1 + ca * ea, q1 + ca * ca
            else:
                s0, b0, q0 = s0 + ea * ea, b0 + ca * ea, q0 + ca * ca
            nxt = minimum(nxt, where(act, bp[k], inf))
        S, B = s0 + s1, b0 + b1
        Cd = (q0 + q1) - d2
        disc = maximum(B * B - S * Cd, 0.0)
        # smaller root in the cancellation-free form (C - d^2) / (B + sqrt(disc))
        root = div(S > 0, Cd, B + ops.sqrt(disc), inf)
        hit = todo & (root <= nxt)
        r = where(hit, root, r)
        todo = todo ^ hit  # todo & ~hit, on arrays and on bools
        a = where(todo, nxt, a)
    r = minimum(maximum(r, 0.0), 1.0)
    g0 = g1 = 0.0
    for k in ax:
        g = maximum(c[k] - r * e[k], 0.0)
        if k & 1:
            g1 = g1 + g * g
        else:
            g0 = g0 + g * g
    bad = bind & (g0 + g1 < d2 * (1 - 1e-9))
    return where(bind, r, 1.0), bad, y2


def alpha_boxes(geom: SceneGeometry, Y: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
    """:func:`_box_crossing` for all sample-obstacle pairs at once (arrays ``(n, k m)``)."""
    k, n = Y.shape
    m = geom.n_obs
    yt = Y.T[:, :, None]  # (n, k, 1): the pair (center i, obstacle j) is column i m + j
    c1 = (geom.olo.T[:, None, :] - yt).reshape(n, -1)
    c2 = (yt - geom.ohi.T[:, None, :]).reshape(n, -1)
    hg = np.broadcast_to(geom.ws_hi[:, None, None] - yt, (n, k, m)).reshape(n, -1)
    lg = np.broadcast_to(yt - geom.ws_lo[:, None, None], (n, k, m)).reshape(n, -1)
    with np.errstate(divide="ignore", invalid="ignore"):  # x / 0 as IEEE, as the floats
        ap, bad, _ = _box_crossing(_ArrayOps, c1, c2, hg, lg, geom.d_safe**2)
    if np.any(bad):  # pragma: no cover
        raise PlanningError("closed-form alpha failed its own distance check; please report")
    ap = np.asarray(ap).reshape(k, m)
    idx = ap.argmin(axis=1)
    return ap[np.arange(k), idx], idx


#: Per scene: the obstacle boxes and the workspace bounds as Python floats (for one center).
_BOX_FLOATS: weakref.WeakKeyDictionary[SceneGeometry, tuple[list[list[float]], ...]] = (
    weakref.WeakKeyDictionary())


def alpha_box_one(geom: SceneGeometry, y: FloatArray) -> tuple[float, int, bool, int, float]:
    """:func:`_box_crossing` of one center in Python floats, the obstacles that can bind only.

    The same operations as :func:`alpha_boxes` on the same numbers, hence the same bits; a
    handful of obstacles costs microseconds instead of a few dozen numpy calls. An obstacle is
    skipped when a lower bound of its alpha exceeds the best one found (with a margin far above
    rounding), so the minimum and its first index are unchanged: on an axis where ``y`` has a
    gap ``g > d`` to the obstacle, ``Ybar(y, a)`` keeps the gap ``g - a e`` (``e`` the distance
    of ``y`` to the workspace face on that side), so ``alpha_j >= (g - d) / e``; the
    obstacles with the smallest bounds go first.

    The verdict of ``check_samples`` on ``y`` comes with it: its test ``clearance > d_safe``
    runs on the same bits (``sqrt(gap2)`` of :func:`_box_crossing` is the value of
    :meth:`SceneGeometry.clearance`); a skipped obstacle passes when one axis alone keeps a
    squared gap above ``d_safe^2 (1 + 1e-9)`` (then so does its ``gap2``, far above rounding).

    Returns
    -------
    alpha, binding : as :func:`alpha_boxes` (``binding`` also where ``alpha = 1``)
    bad : the distance check failed (a bug, or ``y`` is not a valid center)
    valid : 1 if ``check_samples`` would pass (``y`` strictly inside the workspace and the
        test passes for every obstacle); -1 if ``y`` is certainly within ``d_safe`` of an
        obstacle (squared distance below ``d_safe^2 (1 - 1e-9)``); -2 if ``check_samples``
        would raise its clearance error with the value ``clear`` (``y`` strictly inside the
        workspace, the test fails, every skipped obstacle passes); 0 if this does not tell
        (the workspace boundary, a non-finite ``y``, a skipped obstacle that does not tell)
    clear : ``sqrt`` of the smallest ``gap2`` of the obstacles evaluated: the clearance of
        ``y`` as ``check_samples`` reports it where ``valid`` is -2
    """
    fl = _BOX_FLOATS.get(geom)
    if fl is None:
        fl = (geom.olo.tolist(), geom.ohi.tolist(), [geom.ws_lo.tolist(), geom.ws_hi.tolist()])
        _BOX_FLOATS[geom] = fl
    olo, ohi, (wlo, whi) = fl
    yl = y.tolist()
    ax = range(len(yl))
    hg = [whi[k] - yl[k] for k in ax]
    lg = [yl[k] - wlo[k] for k in ax]
    d = geom.d_safe
    d2 = d**2
    thr, low = d2 * (1 + 1e-9), d2 * (1 - 1e-9)
    inside = False  # certainly within d_safe of an obstacle
    strict = min(hg) > 0 and min(lg) > 0  # ws.contains passes (if y is finite)
    told = True  # every skipped obstacle passes the test
    fails = False  # the test fails for an obstacle evaluated (never for a NaN)
    g2min = math.inf
    order = []
    for j in range(len(olo)):
        lo, hi = olo[j], ohi[j]
        G = bound = -math.inf
        for k in ax:
            v, w = lo[k] - yl[k], yl[k] - hi[k]
            gap, ek = (v, hg[k]) if v > w else (w, lg[k])
            G = max(G, gap)
            if gap > d and ek > 0:  # this axis alone keeps d up to (gap - d) / e
                bound = max(bound, (gap - d) / ek)
        order.append((bound, j, G))
    order.sort()
    best, arg, bad = math.inf, -1, False
    passes = True  # the test passes for every obstacle evaluated (NaN: fails)
    for bound, j, G in order:
        if bound * (1 - 1e-9) - 1e-12 > best:  # alpha_j > best: cannot bind
            told = told and G > 0 and G * G > thr
            continue
        lo, hi = olo[j], ohi[j]
        c1 = [lo[k] - yl[k] for k in ax]
        c2 = [yl[k] - hi[k] for k in ax]
        a, bad_j, gap2 = _box_crossing(_FloatOps, c1, c2, hg, lg, d2)
        bad = bad or bad_j
        r = math.sqrt(gap2)
        passes = passes and r > d  # check_samples' test, on its bits
        fails = fails or r <= d
        g2min = min(g2min, gap2)
        inside = inside or gap2 < low
        if a < best or (a == best and j < arg):
            best, arg = a, j
    if inside:
        valid = -1
    elif strict and told:
        valid = 1 if passes else (-2 if fails else 0)
    else:
        valid = 0
    return best, arg, bad, valid, math.sqrt(g2min)
