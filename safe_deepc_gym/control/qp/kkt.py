"""The certified solvers' KKT test in one compiled pass (:meth:`.CertifiedDenseQP._kkt_check`).

Given ``C x`` (formed by the caller with BLAS, so that the primal residual it returns is the
same float as before), :func:`kkt_verdict` tests, in the order of the module docstring of
:mod:`~safe_deepc_gym.control.qp.certified`:

* the primal violation ``max(0, -min(u - C x, C x - l))`` (the lower bounds on the rows that
  have one, ``l_i > -INF``, or on every row where ``l`` has a NaN), a minimum of exact
  differences in the order numpy's ``argmin`` takes them (the first NaN wins);
* the stationarity ``r = H x + g + C^T z``: ``r^T r <= stat_tol^2 margin`` proves ``||r||_inf <
  stat_tol`` for a sum of squares in any order, else ``||r||_inf / max(1, ||g||_inf)``;
* with ``gap``, the duality gap ``z^+ (u - C x) - z^- (C x - l)`` against ``stat_tol max(1,
  ||g||_inf) max(1, ||x||_inf)``.

``r`` and the gap are summed in plain loop order, not BLAS's: they only decide the verdict, which
can differ from a BLAS-summed test only where a residual lies within rounding of its tolerance.
NaN fails every comparison, as in the Python test.
"""

from __future__ import annotations

import numpy as np

from safe_deepc_gym._jit import jit
from safe_deepc_gym._typing import FloatArray, IntArray

__all__ = ["kkt_verdict"]


@jit
def _nan_first_min(a: FloatArray) -> float:
    """``a.item(a.argmin())``: the first NaN, else the (first) minimum; ``inf`` when empty."""
    lo = np.inf
    for i in range(a.shape[0]):
        v = a[i]
        if v != v:
            return v
        if v < lo:
            lo = v
    return lo


@jit
def _abs_max(a: FloatArray) -> float:
    """``np.abs(a).item(np.abs(a).argmax())``: the first NaN, else ``max |a_i|``."""
    hi = -np.inf
    for i in range(a.shape[0]):
        v = abs(a[i])
        if v != v:
            return v
        if v > hi:
            hi = v
    return hi


@jit
def _scale(a: FloatArray) -> float:
    """``max(1.0, ||a||_inf)`` as Python's ``max`` takes it (a NaN norm: 1.0)."""
    v = _abs_max(a)
    return v if v > 1.0 else 1.0


@jit
def kkt_verdict(cx: FloatArray, u: FloatArray, l: FloatArray, lower: IntArray,  # noqa: E741
                l_has_nan: bool, ktt: FloatArray, x: FloatArray, z: FloatArray, g: FloatArray,
                primal_tol: float, stat_tol: float, sum_margin: float, gap: bool
                ) -> tuple[bool, float]:
    """``(passed, primal residual)`` of the KKT test of ``(x, z)`` given ``cx = C x``.

    Parameters
    ----------
    cx, u, l : ndarray, shape (m,)
        ``C x`` and the bounds.
    lower : ndarray of int, shape (k,)
        The rows with a lower bound (``l_i > -INF``), tested unless ``l_has_nan``.
    l_has_nan : bool
        ``l`` has a NaN: ``C x - l`` is tested on every row (the NaN passes, as in
        ``min(lo, nan)``), and the gap takes the lower slacks' term.
    ktt : ndarray, shape (n + m, n)
        ``[H, C^T]^T``, C-ordered (``r`` accumulates row by row of it).
    x, z, g : ndarray
        The primal point (n), the multipliers (m) and the linear cost (n).
    primal_tol, stat_tol, sum_margin : float
        The tolerances and the sum-of-squares margin of the stationarity proof.
    gap : bool
        Test the duality gap.
    """
    m, n = cx.shape[0], x.shape[0]
    res = 0.0
    if m:
        lo = _nan_first_min(u - cx)
        if l_has_nan:  # min(lo, (C x - l).item(argmin)) over every row
            s = _nan_first_min(cx - l)
            if s < lo:
                lo = s
        else:
            for j in range(lower.shape[0]):
                i = lower[j]
                v = cx[i] - l[i]
                if v < lo:
                    lo = v
        if -lo > 0.0:  # = max(0.0, -lo)
            res = -lo
    if not res <= primal_tol:
        return False, res
    r = np.zeros(n)
    for j in range(n):
        xj = x[j]
        for i in range(n):
            r[i] += ktt[j, i] * xj
    for k in range(m):
        zk = z[k]
        for i in range(n):
            r[i] += ktt[n + k, i] * zk
    ss = 0.0
    for i in range(n):
        r[i] += g[i]
        ss += r[i] * r[i]
    g_scale = 0.0  # max(1, ||g||_inf), formed only when a test needs it
    if not ss <= stat_tol * stat_tol * sum_margin:
        g_scale = _scale(g)
        if not _abs_max(r) / g_scale <= stat_tol:
            return False, res
    if gap:
        dgap = 0.0
        if _nan_first_min(z) >= 0.0 and not l_has_nan:  # z^+ = z, z^- = 0
            for i in range(m):
                dgap += z[i] * (u[i] - cx[i])
        else:
            up = 0.0
            dn = 0.0
            for i in range(m):
                zi = z[i]
                zp = zi if zi != zi or zi >= 0.0 else 0.0  # np.maximum(z, 0.0)
                up += zp * (u[i] - cx[i])
                dn += (zi - zp) * (cx[i] - l[i])
            dgap = up - dn
        if not dgap <= stat_tol:
            if not g_scale:
                g_scale = _scale(g)
            if not dgap <= stat_tol * g_scale * _scale(x):
                return False, res
    return True, res
