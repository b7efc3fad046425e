"""The tracker against moving obstacles: check the plan on their forecast, wait or evade.

An :class:`ObstacleForecast` gives, at every step ``t``, the bounding boxes ``[lo, hi]`` of the
moving obstacles (in the configuration space of the position outputs) at ``t, t+1, ..., t+N``
(a callable: the control math never reads an env; ``DeePCTracker.from_env`` builds one from an
env with moving obstacles, :func:`forecast_from_moving`). With one,
:class:`~safe_deepc_gym.control.DeePCTracker` reviews each step's input sequence
(:meth:`TrackerMoving._review_moving`):

1. the sequence to be applied (the certified QP solution, or on a fallback step the fallback
   input then the stop input) is predicted with the tracker's own predictor; its position
   ``y_{k|t}`` is paired with the obstacles at ``t + k``. If every position keeps the clearance
   ``d_min + output_margin`` (``+ radius`` of a disc body) from every box, it is applied as is;
2. otherwise, if the plan followed for ``m < N`` steps and then the stop input keeps that
   clearance and stays in the active or the next safe set (tightened), the largest such ``m``
   is applied: the robot goes on
   and **stops short** of the obstacle's path (status ``"stopping_short"``,
   ``stats["short_stops"]``);
3. otherwise the robot **waits** (the stop input) if the stop input held over the horizon keeps
   that clearance (status ``"waiting"``, ``stats["waits"]``);
4. otherwise it **evades** (status ``"evading"``, ``stats["evasions"]``): among the candidate
   sequences "hold ``u`` for ``m`` steps, then stop" (``u`` the vertices of ``U``, the
   midpoints of pairs of vertices and both scaled by half towards the stop input;
   ``m in {1, ceil(N/2), N}``) whose every predicted position lies in one of the plan's safe
   sets (tightened: clear of the walls and the static obstacles, as the QP's plans; a robot
   cornered in the active set may step back into the set it came from), the one with the
   largest smallest forecast clearance over the horizon. If no candidate stays in the sets
   (the robot is outside them, a disturbance), the stop input.

The applied override becomes the fallback plan (a failed QP next step shifts it, not the plan
that ran at the obstacle) and is not counted as a solved step by the stall monitor. Predicting
an input sequence ``u`` uses the regularised predictor's least-regularisation ``omega`` that
produces ``u`` (an equality-constrained least squares, solved once: ``y = P_theta theta +
P_u u``), the QP's own prediction for ``u``. A forecast is called once when the tracker is
built (a wrong shape is refused then, :class:`TrackerConfigError`); an error of the forecast at
run time is a counted ``internal_error`` fallback of the step (``predict`` never raises).

What is not guaranteed: clearance beyond the horizon of a robot that waits (the next steps
re-check it), and a robot cornered by an obstacle that leaves no candidate clear (the one with
the most clearance is applied). The forecast is trusted (the env's is exact).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.config import TrackerConfigError
from safe_deepc_gym.control.deepc.predictor import AffinePredictor
from safe_deepc_gym.geometry import Polytope

__all__ = ["MovingOverride", "ObstacleForecast", "SequencePredictor", "TrackerMoving",
           "candidate_sequences", "forecast_clearance", "forecast_from_moving"]

#: Tolerance (output units) of the safe-set membership of an evading candidate.
SET_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ObstacleForecast:
    """The moving obstacles' forecast the tracker checks its plans against.

    Attributes
    ----------
    boxes : callable
        ``boxes(n) -> (lo, hi)``: arrays of shape ``(n + 1, m, n_pos)``, the bounding boxes of
        the ``m`` obstacles (configuration space of the position outputs, metres) at steps
        ``t, ..., t + n`` (row 0: now). Called once per step and once when the tracker is built.
    d_min : float
        The safety distance (m) to keep from the boxes.
    radius : float
        Subtracted from the distance to a box (a disc body's radius; 0 for a point).
    """

    boxes: Callable[[int], tuple[ArrayLike, ArrayLike]]
    d_min: float
    radius: float = 0.0

    def __post_init__(self) -> None:
        if not callable(self.boxes):
            raise TrackerConfigError(f"ObstacleForecast.boxes must be callable n -> (lo, hi), "
                                     f"got {type(self.boxes).__name__}")
        for name in ("d_min", "radius"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer) \
                    or not (math.isfinite(float(v)) and float(v) >= 0.0):
                raise TrackerConfigError(f"ObstacleForecast.{name} must be a finite distance "
                                         f">= 0 (m), got {v!r}")

    def read(self, n: int, n_pos: int) -> tuple[FloatArray, FloatArray]:
        """``boxes(n)`` checked: ``(lo, hi)`` float arrays ``(n + 1, m, n_pos)``, ``lo <= hi``.

        Raises
        ------
        TrackerConfigError
            For a wrong shape, non-finite bounds or ``lo > hi``, naming what was received.
        """
        out = self.boxes(n)
        try:
            lo, hi = (np.asarray(a, dtype=np.float64) for a in out)
        except (TypeError, ValueError) as e:
            raise TrackerConfigError(f"the obstacle forecast must return (lo, hi) arrays of "
                                     f"shape ({n + 1}, m, {n_pos}), got {out!r:.200}") from e
        if lo.ndim != 3 or lo.shape != hi.shape or lo.shape[0] != n + 1 or lo.shape[2] != n_pos:
            raise TrackerConfigError(
                f"the obstacle forecast must return (lo, hi) of shape ({n + 1}, m, {n_pos}) "
                f"(steps t..t+{n}, m obstacles, the {n_pos} position outputs), got shapes "
                f"{lo.shape} and {hi.shape}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
            raise TrackerConfigError("the obstacle forecast's boxes must be finite with lo <= "
                                     f"hi, got lo={lo.tolist()!r:.200}, hi={hi.tolist()!r:.200}")
        return lo, hi


def forecast_from_moving(moving: Any, d_min: float) -> ObstacleForecast | None:
    """The forecast of an env's :class:`~safe_deepc_gym.envs.moving_obstacles.MovingObstacles`.

    The boxes are the bounding boxes of its configuration-space obstacles at its exact
    prediction (``predict(n)``); a disc body's radius is subtracted. ``None`` if ``moving`` is
    ``None`` or has no obstacles.
    """
    if moving is None or not moving:
        return None
    fp = moving.footprint
    radius = float(fp.radius) if fp.kind == "disc" else 0.0

    def boxes(n: int) -> tuple[FloatArray, FloatArray]:
        offsets = np.asarray(moving.predict(n), dtype=np.float64)  # (n + 1, m, dim)
        lo = np.array([s.bounds[0] for s in moving.cspace_shapes], dtype=np.float64)
        hi = np.array([s.bounds[1] for s in moving.cspace_shapes], dtype=np.float64)
        return lo[None] + offsets, hi[None] + offsets

    return ObstacleForecast(boxes=boxes, d_min=float(d_min), radius=radius)


def forecast_clearance(y: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Smallest distance over the obstacles of positions ``y`` (..., K, n) to boxes (K, m, n)."""
    gap = np.maximum(np.maximum(lo - y[..., None, :], y[..., None, :] - hi), 0.0)
    return np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))  # type: ignore[no-any-return]


class SequencePredictor:
    """``y = P_theta theta + P_u u``: a predictor's outputs for a given input sequence ``u``.

    ``omega`` is the least-regularisation solution of ``Au_theta theta + Au_omega omega = u``
    (the KKT system's pseudo-inverse, formed once).
    """

    def __init__(self, pred: AffinePredictor) -> None:
        self.pred = pred
        A, H = pred.Au_omega, pred.H_omega  # noqa: N806
        no, nu = A.shape[1], A.shape[0]
        kkt = np.block([[2.0 * H, A.T], [A, np.zeros((nu, nu))]])
        inv = np.linalg.pinv(kkt)[:no]
        k1, k2 = inv[:, :no], inv[:, no:]
        omega_theta = -2.0 * k1 @ pred.H_theta - k2 @ pred.Au_theta
        self.P_theta = pred.Ay_theta + pred.Ay_omega @ omega_theta
        self.P_u = pred.Ay_omega @ k2

    def outputs(self, theta: FloatArray, useqs: FloatArray) -> FloatArray:
        """Predicted outputs (c, N, n_sel) of the input sequences ``useqs`` (c, N, n_u)."""
        c, n = useqs.shape[0], self.pred.N
        y = (self.P_theta @ theta)[None] + useqs.reshape(c, -1) @ self.P_u.T
        return y.reshape(c, n, -1)  # type: ignore[no-any-return]


def candidate_sequences(input_set: Polytope, stop: FloatArray, N: int) -> FloatArray:  # noqa: N803
    """The stop sequence (row 0) and the evading candidates of the module docstring (c, N, n_u)."""
    v = np.asarray(input_set.vertices(), dtype=np.float64)
    pts = [*v, *(0.5 * (a + b) for a, b in combinations(v, 2))]
    us = [stop + s * (u - stop) for u in pts for s in (1.0, 0.5)]
    us = [u for u in np.unique(np.round(np.array(us), 12), axis=0)
          if float(np.max(np.abs(u - stop))) > 1e-12]
    holds = sorted({1, max(1, math.ceil(N / 2)), N})
    seqs = [np.tile(stop, (N, 1))]
    for u in us:
        for m in holds:
            s = np.tile(stop, (N, 1))
            s[:m] = u
            seqs.append(s)
    return np.array(seqs)


@dataclass(frozen=True)
class MovingOverride:
    """The input sequence applied instead of the step's, and why (``"waiting"``/``"evading"``)."""

    status: str
    inputs: FloatArray
    outputs: FloatArray
    clearance: float

    @property
    def action(self) -> FloatArray:
        """The input applied now."""
        return self.inputs[0].copy()


class TrackerMoving:
    """The tracker's review of its plans against an :class:`ObstacleForecast` (module doc)."""

    _forecast: ObstacleForecast | None = None
    # provided by the tracker
    config: Any
    stats: dict[str, int]
    aff: Any
    tightened: Any
    setup: Any
    stop_input: FloatArray
    n_pos: int
    n_sets: int

    def _install_forecast(self, forecast: ObstacleForecast | None) -> None:
        """Check ``forecast`` (called once: its boxes' shape) and add the counters."""
        if forecast is None:
            return
        if not isinstance(forecast, ObstacleForecast):
            raise TrackerConfigError(f"obstacle_forecast must be an ObstacleForecast (or None), "
                                     f"got {type(forecast).__name__}")
        try:
            forecast.read(self.config.N, self.n_pos)  # refuses a wrong shape now
        except TrackerConfigError:
            raise
        except Exception as e:
            raise TrackerConfigError(f"the obstacle forecast failed when called once to check "
                                     f"its shape (boxes({self.config.N})): {e!r}") from e
        self._forecast = forecast
        self._seq_pred: SequencePredictor | None = None
        self._candidates = candidate_sequences(Polytope(self.setup.Fu, self.setup.fu),
                                               np.asarray(self.stop_input, dtype=np.float64),
                                               self.config.N)
        for k in ("short_stops", "waits", "evasions"):
            self.stats.setdefault(k, 0)

    def _predict_sequences(self, theta: FloatArray, useqs: FloatArray) -> FloatArray:
        sp = self._seq_pred
        if sp is None or sp.pred is not self.aff:  # built again after a data refresh
            sp = self._seq_pred = SequencePredictor(self.aff)
        return sp.outputs(theta, useqs)

    def _review_moving(self, j: int, theta: FloatArray, action: FloatArray,
                       plan: tuple[FloatArray, FloatArray] | None) -> MovingOverride | None:
        """``None`` if the step's plan keeps clear of the forecast, else the override.

        ``plan``: the certified plan's inputs (N, n_u) and predicted positions (N, n_pos);
        ``None`` (a fallback step): ``action`` then the stop input.
        """
        f = self._forecast
        if f is None:
            return None
        c, N = self.config, self.config.N  # noqa: N806
        lo, hi = f.read(N, self.n_pos)
        k = np.arange(N) + int(c.output_shift)  # prediction i is the position at t + k[i]
        lo, hi = lo[k], hi[k]
        need = f.d_min + float(c.output_margin)
        stop = np.asarray(self.stop_input, dtype=np.float64)
        if plan is None:
            useq = np.tile(stop, (N, 1))
            useq[0] = action
            yseq = self._predict_sequences(theta, useq[None])[0]
        else:
            useq, yseq = plan
        if float(np.min(forecast_clearance(yseq, lo, hi))) - f.radius >= need:
            return None
        short = np.tile(stop, (N - 1, N, 1))  # the plan for m = N-1, ..., 1 steps, then stop
        for i, m in enumerate(range(N - 1, 0, -1)):
            short[i, :m] = useq[:m]
        if len(short):
            ys_short = self._predict_sequences(theta, short)
            cl = np.min(forecast_clearance(ys_short, lo, hi), axis=1) - f.radius
            fit = np.flatnonzero((cl >= need) & self._in_sets(j, ys_short))
            if fit.size:
                i = int(fit[0])
                self.stats["short_stops"] += 1
                return MovingOverride("stopping_short", short[i], ys_short[i], float(cl[i]))
        ys = self._predict_sequences(theta, self._candidates)
        clear = np.min(forecast_clearance(ys, lo, hi), axis=1) - f.radius
        if clear[0] >= need:
            self.stats["waits"] += 1
            return MovingOverride("waiting", self._candidates[0], ys[0], float(clear[0]))
        ok = self._in_sets(None, ys)
        ok[0] = True  # the stop input: the last resort, as the fallback chain's
        best = int(np.argmax(np.where(ok, clear, -np.inf)))
        self.stats["evasions"] += 1
        return MovingOverride("evading", self._candidates[best], ys[best], float(clear[best]))

    def _in_sets(self, j: int | None, ys: FloatArray) -> np.ndarray:
        """Whether every position of each candidate lies in set ``j`` or ``j + 1`` (None: any)."""
        inside = np.zeros(ys.shape[:2], dtype=bool)
        for i in range(self.n_sets) if j is None else range(j, min(j + 2, self.n_sets)):
            F, h = self.tightened.qp_sets[i]  # noqa: N806
            inside |= np.all(ys @ np.asarray(F).T <= np.asarray(h) + SET_TOL, axis=-1)
        return np.all(inside, axis=1)  # type: ignore[no-any-return]
