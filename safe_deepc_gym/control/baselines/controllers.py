"""The three baselines of Sec. 6.2 as receding-horizon controllers.

* :class:`ReferenceTrackingDeePC` -- the *standard* DeePC (10): quadratic tracking of a
  time-indexed reference, inputs in ``U``, outputs in the workspace ``Y``; no safe sets. Built on
  :class:`safe_deepc_gym.control.BehavioralModel` (its exact reduced parametrisation) and the
  persistent ProxQP core.
* :class:`MIPDeePC` -- the MILP path of :func:`~.mip_path.plan_mip_path` (one waypoint per
  sampling period) tracked point by point by :class:`ReferenceTrackingDeePC`.
* :class:`SubspaceSafeSetController` -- "subspace identification DeePC": an N4SID model
  (:func:`~.n4sid.n4sid`) replaces the behavioural model in problem (11) (same safe sets,
  contraction constraints, monotone betas and Algorithm 4's target switching).
* :class:`ModelMPC` -- the true model, tracking the planned path (the safe-set plan's reference
  points, time-parameterised at the input bound) with the quadratic cost, inputs in ``U``; no
  contraction, no safe sets.

All controllers share a tiny interface: ``reset(y0)``, ``control(y_t) -> u_t`` (records
``y_t``), ``observe(u_t)`` (records the applied input), ``n_fallbacks``. A failed QP never stops
the loop: the controller applies the zero input (the robot stops) and counts a fallback.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym.control.baselines.mip_path import MIPPath, plan_mip_path
from safe_deepc_gym.control.baselines.n4sid import StateSpaceModel, n4sid
from safe_deepc_gym.control.baselines.predictive import (
    ContractionQP,
    TrackingQP,
    predictor_from_deepc,
    predictor_from_state_space,
)
from safe_deepc_gym.control.deepc import BehavioralModel
from safe_deepc_gym.scenes import Scene

FloatArray = NDArray[np.float64]

__all__ = [
    "MIPDeePC",
    "ModelMPC",
    "ReferenceTrackingDeePC",
    "SubspaceSafeSetController",
    "timed_reference",
]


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


def _window(r: FloatArray, t: int, N: int) -> FloatArray:  # noqa: N803
    idx = np.minimum(np.arange(t + 1, t + N + 1), r.shape[0] - 1)
    return r[idx]


class _Loop:
    """History bookkeeping shared by the controllers (``u_{t-T..t-1}``, ``y_{t-T+1..t}``)."""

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

    def _record_y(self, y: FloatArray) -> None:
        if self._started:
            self.y_hist = np.vstack([self.y_hist[1:], y[None]])
        else:
            self.y_hist[:] = y
            self._started = True

    def observe(self, u: ArrayLike) -> None:
        """Record the input applied after the last :meth:`control` call."""
        uu = np.asarray(u, dtype=np.float64).ravel()
        if uu.shape != (self.n_u,):
            raise ValueError(f"u must have {self.n_u} entries, got shape {uu.shape}")
        self.u_hist = np.vstack([self.u_hist[1:], uu[None]])
        self.t += 1

    def _fallback(self) -> FloatArray:
        self.n_fallbacks += 1
        return np.zeros(self.n_u)


class ReferenceTrackingDeePC(_Loop):
    """Standard DeePC (10) tracking a time-indexed reference trajectory.

    Parameters
    ----------
    data : IOData
        Offline input-output data.
    reference : array_like, shape (K + 1, n_y)
        ``r_0, ..., r_K``; at time ``t`` the predicted ``y_{k|t}`` (k = 1..N) track
        ``r_{t+k}`` (held at ``r_K`` after the end).
    T_ini, N : int
        Initial length and horizon.
    Q, R : array_like
        Weights of ``||y - r||^2`` and ``||u||^2``.
    input_set : polytope
        ``U``.
    output_set : polytope, optional
        ``Y`` (the workspace) for the predicted outputs.
    lambda_g : float
        ``||g||^2`` weight (0 for exact data).
    check_data : bool
        Run the data checks of :class:`~safe_deepc_gym.control.BehavioralModel`.
    """

    def __init__(
        self,
        data: Any,
        reference: ArrayLike,
        *,
        T_ini: int,  # noqa: N803
        N: int,  # noqa: N803
        Q: ArrayLike,  # noqa: N803
        R: ArrayLike,  # noqa: N803
        input_set: Any,
        output_set: Any | None = None,
        lambda_g: float = 0.0,
        check_data: bool = True,
    ) -> None:
        self.model = BehavioralModel(data, T_ini, N, check=check_data)
        aff = self.model.parametrize(robust=False, lambda_g=lambda_g)
        self.predictor = predictor_from_deepc(aff)
        self.qp = TrackingQP(self.predictor, Q, R, input_set, output_set)
        self.reference = np.asarray(reference, dtype=np.float64).reshape(-1, data.n_y)
        self.T_ini, self.N = int(T_ini), int(N)
        super().__init__(data.n_u, data.n_y, self.T_ini)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t``."""
        yy = np.asarray(y, dtype=np.float64).ravel()
        self._record_y(yy)
        theta = np.concatenate([self.u_hist.ravel(), self.y_hist.ravel()])
        uf, sol = self.qp.solve(theta, _window(self.reference, self.t, self.N))
        self.solve_times.append(sol.solve_time)
        if uf is None or not sol.is_optimal(1e-5):
            return self._fallback()
        return uf[0].copy()


class MIPDeePC:
    """MIP-based DeePC: a MILP waypoint path tracked point by point by the standard DeePC.

    Parameters
    ----------
    scene : Scene
        Workspace, obstacles, start, target, ``d_min``.
    data : IOData
        Offline data for the DeePC.
    T_ini, N : int
        DeePC sizes.
    Q, R : array_like
        Tracking weights.
    input_set : polytope
        ``U``.
    v_max, dt : float
        Step bound of the path (``||p_{k+1} - p_k||_1 <= v_max dt``).
    mip_options : dict, optional
        Passed to :func:`~.mip_path.plan_mip_path` (``K``, ``objective``, ...).

    Attributes
    ----------
    path : MIPPath
    tracker : ReferenceTrackingDeePC
    timings : dict
        ``{"mip": s, "deepc_build": s}``.
    """

    def __init__(
        self,
        scene: Scene,
        data: Any,
        *,
        T_ini: int,  # noqa: N803
        N: int,  # noqa: N803
        Q: ArrayLike,  # noqa: N803
        R: ArrayLike,  # noqa: N803
        input_set: Any,
        v_max: float = 1.0,
        dt: float = 0.1,
        mip_options: dict[str, Any] | None = None,
    ) -> None:
        t0 = time.perf_counter()
        self.path: MIPPath = plan_mip_path(scene, v_max=v_max, dt=dt, **(mip_options or {}))
        t1 = time.perf_counter()
        self.tracker = ReferenceTrackingDeePC(
            data, self.path.points, T_ini=T_ini, N=N, Q=Q, R=R, input_set=input_set,
            output_set=scene.workspace,
        )
        self.timings = {"mip": t1 - t0, "deepc_build": time.perf_counter() - t1}

    @property
    def n_fallbacks(self) -> int:
        """Number of failed QPs (zero input applied)."""
        return self.tracker.n_fallbacks

    def reset(self, y0: ArrayLike) -> None:
        """Start an episode."""
        self.tracker.reset(y0)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input for the measured output."""
        return self.tracker.control(y)

    def observe(self, u: ArrayLike) -> None:
        """Record the applied input."""
        self.tracker.observe(u)


class ModelMPC(_Loop):
    """Model-based MPC with the true linear model, tracking a time-indexed reference.

    Parameters
    ----------
    A, B, C : array_like
        True model ``x+ = A x + B u``, ``y = C x`` (point robot: ``I``, ``dt I``, ``I``).
    reference : array_like, shape (K + 1, n_y)
        Reference trajectory (see :class:`ReferenceTrackingDeePC`).
    N : int
        Horizon.
    Q, R : array_like
        Weights.
    input_set : polytope
        ``U``.
    output_set : polytope, optional
        Workspace constraint on the predictions.
    state_from_output : callable, optional
        ``y_t -> x_t`` (default: ``x = pinv(C) y``, exact when ``C`` is invertible).
    """

    def __init__(
        self,
        A: ArrayLike,  # noqa: N803
        B: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        reference: ArrayLike,
        *,
        N: int,  # noqa: N803
        Q: ArrayLike,  # noqa: N803
        R: ArrayLike,  # noqa: N803
        input_set: Any,
        output_set: Any | None = None,
        state_from_output: Any | None = None,
    ) -> None:
        self.predictor = predictor_from_state_space(A, B, C, N)
        self.qp = TrackingQP(self.predictor, Q, R, input_set, output_set)
        self.N = int(N)
        Cm = np.atleast_2d(np.asarray(C, dtype=np.float64))
        self._Cpinv = np.linalg.pinv(Cm)
        self._x_of_y = state_from_output
        self.reference = np.asarray(reference, dtype=np.float64).reshape(-1, Cm.shape[0])
        super().__init__(self.predictor.n_u, self.predictor.n_y, 1)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t``."""
        yy = np.asarray(y, dtype=np.float64).ravel()
        self._record_y(yy)
        x = self._Cpinv @ yy if self._x_of_y is None else np.asarray(self._x_of_y(yy), float)
        uf, sol = self.qp.solve(x, _window(self.reference, self.t, self.N))
        self.solve_times.append(sol.solve_time)
        if uf is None or not sol.is_optimal(1e-5):
            return self._fallback()
        return uf[0].copy()


def _center_of(poly: Any) -> FloatArray:
    c = getattr(poly, "center", None)
    if c is None:
        raise ValueError(f"the target set {poly!r} has no .center; pass a Polytope")
    return np.asarray(c, dtype=np.float64).ravel()


class SubspaceSafeSetController(_Loop):
    """Problem (11) with an N4SID model instead of the behavioural model (Sec. 6.2 baseline).

    Parameters
    ----------
    data : IOData
        The same offline data as Algorithm 4 (identification data).
    plan : object
        ``plan.sets`` (polytopes, the last is the target) and ``plan.references``
        (``n_sets - 1`` points, ``references[i]`` in ``sets[i] ∩ sets[i + 1]``).
    N : int
        Horizon.
    input_set : polytope
        ``U``.
    window : int
        Past samples used by the least-squares state estimate (>= the observability index).
    rho, Q, R : float, array_like
        Objective of :class:`~.predictive.ContractionQP` (use the same as Algorithm 4).
    order, block_rows : int, optional
        Passed to :func:`~.n4sid.n4sid` (default automatic order, 10 block rows).
    model : StateSpaceModel, optional
        A model identified beforehand (skips the identification).
    set_tol : float
        Tolerance of the membership tests of the switching.

    Attributes
    ----------
    model : StateSpaceModel
    timings : dict
        ``{"n4sid": s, "qp_build": s}``.
    """

    def __init__(
        self,
        data: Any,
        plan: Any,
        *,
        N: int,  # noqa: N803
        input_set: Any,
        window: int = 4,
        rho: float = 1.0,
        Q: ArrayLike | None = None,  # noqa: N803
        R: ArrayLike | None = None,  # noqa: N803
        order: int | None = None,
        block_rows: int | None = None,
        model: StateSpaceModel | None = None,
        set_tol: float = 1e-9,
    ) -> None:
        t0 = time.perf_counter()
        self.model = model if model is not None else n4sid(
            data, order=order, block_rows=block_rows, feedthrough=False
        )
        t1 = time.perf_counter()
        m = self.model
        self.sets: Sequence[Any] = list(plan.sets)
        refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, m.n_y)
        if refs.shape[0] != len(self.sets) - 1:
            raise ValueError(
                f"plan.references has {refs.shape[0]} rows, expected n_sets - 1 = "
                f"{len(self.sets) - 1}"
            )
        self.references = np.vstack([refs, _center_of(self.sets[-1])[None]])
        self.predictor = predictor_from_state_space(m.A, m.B, m.C, N)
        n_faces = max(int(np.asarray(s.A).shape[0]) for s in self.sets)
        self.qp = ContractionQP(self.predictor, input_set, n_faces, rho=rho, Q=Q, R=R)
        self.N = int(N)
        self.set_tol = float(set_tol)
        self.window = max(int(window), 1)
        self.timings = {"n4sid": t1 - t0, "qp_build": time.perf_counter() - t1}
        self.active: int | None = None
        self.switch_steps: list[int] = []
        super().__init__(m.n_u, m.n_y, self.window)

    def reset(self, y0: ArrayLike) -> None:
        """Start an episode."""
        super().reset(y0)
        self.active = None
        self._qp_set: int | None = None
        self.switch_steps = []

    def _inside(self, j: int, p: FloatArray) -> bool:
        s = self.sets[j]
        return bool(np.all(np.asarray(s.A) @ p <= np.asarray(s.b) + self.set_tol))

    def _update_active(self, p: FloatArray) -> None:
        inside = [j for j in range(len(self.sets)) if self._inside(j, p)]
        if self.active is None:
            self.active = max(inside) if inside else 0
            return
        i = self.active
        if self._inside(i, p):
            while i + 1 < len(self.sets) and self._inside(i + 1, p):
                i += 1
        elif inside:
            i = max(inside)
        if i != self.active:
            self.switch_steps.append(self.t)
        self.active = i

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t`` (Algorithm 4 with the N4SID model)."""
        yy = np.asarray(y, dtype=np.float64).ravel()
        self._record_y(yy)
        self._update_active(yy)
        j = int(self.active or 0)
        if j != self._qp_set:
            self.qp.set_active(self.sets[j], self.references[j])
            self._qp_set = j
        x = self.model.estimate_current_state(self.u_hist[1:], self.y_hist)
        uf, sol = self.qp.solve(x, yy)
        self.solve_times.append(sol.solve_time)
        if uf is None or not sol.is_optimal(1e-5):
            return self._fallback()
        return uf[0].copy()
