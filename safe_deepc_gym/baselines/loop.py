"""The closed loop the baseline controllers of Sec. 6.2 share: history, reference, fallback.

Every baseline of the paper's comparison (Table 1) is a receding-horizon controller with one
small interface:

* ``reset(y0)`` starts an episode with the robot at rest at ``y0`` (the past inputs are zero,
  the past outputs ``y0``);
* ``control(y_t) -> u_t`` records the measured output and returns the first input of the
  solved QP;
* ``observe(u_t)`` records the input actually applied;
* ``n_fallbacks`` counts the steps whose QP failed: the controller then applies the zero input
  (the robot stops) and the loop goes on.

:class:`BaselineLoop` keeps the window ``u_{t-T..t-1}``, ``y_{t-T+1..t}`` of depth ``T`` (the
DeePC initial length ``T_ini``, or the state-estimation window). :func:`timed_reference`
time-parameterises a planned polyline for the tracking baselines: one point per sampling period
``dt``, spaced ``v_max dt`` in the 1-norm, so that the reference is exactly trackable at the
input bound ``|v_x| + |v_y| <= v_max`` of the point robot (Sec. 6.1: ``v_max = 1`` m/s,
``dt = 0.1`` s). :func:`reference_window` reads the ``N`` reference points ``r_{t+1..t+N}`` of
one horizon, held at the last point after the end.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.qp import QPSolution

__all__ = ["BaselineLoop", "reference_window", "timed_reference"]


def timed_reference(points: ArrayLike, step: float) -> FloatArray:
    """Resample a polyline at equal 1-norm arc length ``step`` (one point per sampling period).

    Parameters
    ----------
    points : array_like, shape (k, n)
        Vertices (the first is the start).
    step : float
        1-norm distance per sampling period (``v_max * dt`` for ``|v_x| + |v_y| <= v_max``):
        the reference is exactly trackable at full speed.

    Returns
    -------
    ndarray, shape (K + 1, n)
        ``r_0 = points[0], ..., r_K = points[-1]``.
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[0] < 1:
        raise ValueError(f"points must have shape (k, n) with k >= 1, got {P.shape}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be finite and > 0, got {step}")
    seg = np.abs(np.diff(P, axis=0)).sum(axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    s = np.arange(0.0, total, step)
    s = np.append(s, total) if total > 0 else np.zeros(1)
    out = np.empty((s.size, P.shape[1]))
    for d in range(P.shape[1]):
        out[:, d] = np.interp(s, cum, P[:, d]) if total > 0 else P[0, d]
    return out


def reference_window(r: FloatArray, t: int, N: int) -> FloatArray:  # noqa: N803
    """The reference points ``r_{t+1}, ..., r_{t+N}`` (held at ``r_K`` after the end), (N, n)."""
    idx = np.minimum(np.arange(t + 1, t + N + 1), r.shape[0] - 1)
    return r[idx]


class BaselineLoop:
    """History bookkeeping of a baseline controller (``u_{t-T..t-1}``, ``y_{t-T+1..t}``).

    Parameters
    ----------
    n_u, n_y : int
        Input and output sizes.
    depth : int
        Window length ``T`` (at least 1).

    Attributes
    ----------
    u_hist, y_hist : ndarray, shapes (T, n_u) and (T, n_y)
        The window, oldest first (the current output ``y_t`` last).
    t : int
        Number of inputs observed in this episode.
    n_fallbacks : int
        Steps whose QP failed (zero input applied), over the controller's life.
    solve_times : list of float
        Solver time of every step (s).
    """

    def __init__(self, n_u: int, n_y: int, depth: int) -> None:
        self.n_u, self.n_y, self.depth = int(n_u), int(n_y), max(int(depth), 1)
        self.n_fallbacks = 0
        self.solve_times: list[float] = []
        self.reset(np.zeros(self.n_y))

    def reset(self, y0: ArrayLike) -> None:
        """Start an episode at ``y0`` (the robot assumed at rest there before ``t = 0``)."""
        y = np.asarray(y0, dtype=np.float64).ravel()
        if y.shape != (self.n_y,):
            raise ValueError(f"y0 must have {self.n_y} entries, got shape {y.shape}")
        self.u_hist = np.zeros((self.depth, self.n_u))
        self.y_hist = np.tile(y, (self.depth, 1))
        self.t = 0
        self._started = False

    def _record_y(self, y: ArrayLike) -> FloatArray:
        """Record the measured output ``y_t`` and return it as a flat float array."""
        yy = np.asarray(y, dtype=np.float64).ravel()
        if self._started:
            self.y_hist = np.vstack([self.y_hist[1:], yy[None]])
        else:
            self.y_hist[:] = yy
            self._started = True
        return yy

    def observe(self, u: ArrayLike) -> None:
        """Record the input applied after the last ``control`` call."""
        uu = np.asarray(u, dtype=np.float64).ravel()
        if uu.shape != (self.n_u,):
            raise ValueError(f"u must have {self.n_u} entries, got shape {uu.shape}")
        self.u_hist = np.vstack([self.u_hist[1:], uu[None]])
        self.t += 1

    def _first_input(self, uf: FloatArray | None, sol: QPSolution) -> FloatArray:
        """``u_{0|t}`` of a solved QP, or the zero input (a counted fallback) if it failed."""
        self.solve_times.append(sol.solve_time)
        if uf is None or not sol.is_optimal(1e-5):
            self.n_fallbacks += 1
            return np.zeros(self.n_u)
        return uf[0].copy()
