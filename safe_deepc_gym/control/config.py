"""Configuration of the safe-set tracker: one frozen, validated record of its options.

:class:`TrackerConfig` holds every option of :class:`~safe_deepc_gym.control.DeePCTracker`
(problem (11) or (12), the Remark 5.2 weights, the set tightening, the solver, the data model).
It checks what can be checked without data and plan (signs, finiteness); the checks that need
the data (shapes of ``Q``, ``R``, ``stop_input``, output indices) run when the tracker is built.
``DeePCTracker(data, plan, config)`` and ``DeePCTracker(data, plan, T_ini=..., N=..., ...)`` are
the same; keywords given together with a config replace its fields.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym.data.excitation import check_int

__all__ = ["TrackerConfig", "TrackerConfigError", "as_count"]


class TrackerConfigError(ValueError):
    """Invalid tracker configuration (sets, references, weights, shapes)."""


def as_count(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an ``int >= minimum`` (integral floats converted), else TrackerConfigError."""
    return check_int(name, value, minimum, integral_floats=True, error=TrackerConfigError)


@dataclass(frozen=True, kw_only=True, eq=False)
class TrackerConfig:
    """Options of :class:`~safe_deepc_gym.control.DeePCTracker` (validated on construction).

    Parameters
    ----------
    T_ini, N : int
        Initial length and horizon (integers >= 1; an integral float such as ``10.0`` is
        converted, ``2.5``, booleans and strings are refused, see :func:`as_count`; the same
        holds for ``rank``, ``n_x`` and ``refresh_every``).
    robust : bool
        ROPT (12) if True, OPT (11) otherwise. With ``output_shift=1`` the measured ``y_t``
        belongs to ``y_ini`` and ROPT softens it by ``sigma`` like the older samples: a large
        mismatch is absorbed by the slack instead of making the QP infeasible (watch
        ``diagnostics.outside_set`` and ``sigma_norm``); OPT keeps ``y_ini`` hard and then falls
        back instead.
    lambda_g, lambda_sigma : float
        Regularisation weights (``lambda_g`` default 1e-3 for ROPT, 0 for OPT:
        :attr:`effective_lambda_g`).
    output_indices : sequence of int, optional
        Output components constrained to the sets (default ``range(n_pos)``).
    input_set : polytope or (A, b), optional
        ``U``; every predicted input is constrained to it. ``None``: unconstrained inputs.
    stop_input : array_like, optional
        Last-resort fallback input (default zeros); must lie in ``U``.
    solver : str
        "daqp" (default: :class:`~safe_deepc_gym.control.qp.DaqpDenseQP`, a persistent DAQP
        dual active-set model, warm-started, every answer KKT-checked, ProxQP as the counted
        fallback; the fastest, see docs/online.md), "proxsuite" (persistent ProxQP alone),
        "active_set" (:class:`~safe_deepc_gym.control.qp.ActiveSetDenseQP`: the same kind of
        method as DAQP in numpy) or a qpsolvers backend name (slow path).
    time_budget_s : float, optional
        Per-step time budget of the solve (s; DAQP only): DAQP's ``time_limit``. A solve
        stopped by it (or by DAQP's iteration limit, ``solver_options={"iter_limit": k}``)
        is not handed to the ProxQP fallback: the step applies the tracker's certified fallback
        input (the shifted plan, then the stop input), counted in ``stats["over_budget"]``.
        ``None`` (default): no budget (bitwise reproducible runs; a budget depends on the
        machine's speed).
    rho : float
        Weight of ``beta_N``.
    Q, R : array_like, optional
        Remark 5.2 weights on ``y_pos - y_r`` (n_pos x n_pos) and ``u - u_ref`` (n_u x n_u);
        scalars mean multiples of the identity. ``None``: pure (11)/(12) objective.
    u_ref : array_like, optional
        Input reference of the ``R`` term (e.g. the hover thrust), default zeros.
    Q_other : array_like or float, optional
        Quadratic weight on the *non-position* output components ``other_outputs`` of every
        predicted output, ``sum_k ||y^o_{k|t} - y_other_ref||_{Q_other}^2`` (a scalar, a
        diagonal (n_other,) or an (n_other, n_other) PSD matrix). Pulls e.g. the velocities,
        attitudes and rates of a quadcopter towards the equilibrium (0) -- damping that a short
        horizon on a chain of integrators needs. ``None`` (default): off, the QP is unchanged.
    other_outputs : sequence of int, optional
        Output components of the ``Q_other`` term (default: every component not in
        ``output_indices``). Must not overlap ``output_indices``.
    y_other_ref : array_like, optional
        Reference of the ``Q_other`` term (n_other,), default zeros (the equilibrium).
    lookahead : float, optional
        Carrot distance (output units, > 0) of the ``Q`` term: it tracks the point of the segment
        from the measured position ``y_t`` to ``y_r`` that is at most ``lookahead`` away from
        ``y_t`` (``y_r`` itself once closer). Without it the unconstrained closed loop is a linear
        feedback, so its speed is proportional to the distance to ``y_r`` (fast far away, an
        exponentially slow final approach); with it the Q term pulls equally hard everywhere
        until ``y_r`` is within ``lookahead``. The constraints and ``beta_N`` still use ``y_r``.
        ``None`` (default): off.
    beta_reg : float
        Quadratic weight on ``beta_N`` (default 1e-3). ``rho beta + beta_reg beta^2`` is strictly
        increasing on ``[0, 1]``, so the pure objective keeps its minimisers in ``beta_N``, and
        the QP is not LP-like. The objective is also divided by its largest curvature before the
        solver sees it (same minimisers; ``diagnostics.objective`` is in the original units).
    lambda_g_scaling : {"none", "columns"}
        See :mod:`safe_deepc_gym.control.deepc` (``||g||^2`` of a fixed trajectory shrinks like
        ``1/K`` with ``K`` data columns; "columns" multiplies ``lambda_g`` by ``K``).
    output_margin : float
        Constraint tightening in output units (metres): every set but the target shrinks by
        ``m_i = min(output_margin, 0.45 r_i)`` (``r_i`` its Chebyshev radius) along each facet
        normal; the references move to the Chebyshev centres of the tightened intersections
        (margins halved where an intersection would be empty). 0: off.
    final_approach : bool
        Contract the set before the target onto the target's centre, and use that set's
        constraints while the (small) target is active (default True).
    rank : int, optional
        Truncate the data factorisation to this rank (see
        :class:`~safe_deepc_gym.control.deepc.BehavioralModel`).
    predictor : {"deepc", "least_squares"}
        See :mod:`safe_deepc_gym.control.deepc.least_squares`: "least_squares" uses the
        least-squares prediction (projection regulariser in its limit), robust to noise / mild
        nonlinearity.
    relative_outputs : bool
        Treat the constrained output components (positions) as translation invariant: the data
        and the initial trajectory are re-centred on their last sample (exact for robots; removes
        the position bias of noisy predictors far from where the data were taken).
    n_x : int, optional
        State-dimension bound used by the data checks.
    output_shift : {1, 0}
        Prediction indexing (see :mod:`safe_deepc_gym.control.tracker`).
    kind : {"hankel", "page"}
    check_data : bool
        Run the data checks (length, excitation, lag).
    refresh_every : int, optional
        Every so many steps, append the online trajectory of the current episode to the data as
        an extra experiment and rebuild the model (online data refresh). ``None``: off.
    obs_to_output : callable, optional
        ``observation -> y_t`` used when ``predict`` gets neither ``output`` nor ``info``.
    set_tol : float
        Tolerance of the set-membership tests of the switching logic (default 1e-6: an output
        the QP placed on a facet of the active set counts as inside; with 1e-9 the solver's
        rounding moved it "outside" and the switching chattered between two sets).
    primal_tol : float
        Largest accepted primal residual (and input-set violation) of a solution.
    solver_options : dict, optional
        Passed to the solver (``eps_abs``, ``max_iter``, ...).
    detailed_diagnostics : bool
        Also recover ``sigma`` (ROPT slack norm) every step (costs a few extra products).
    max_diagnostics : int or None
        Records kept in ``DeePCTracker.diagnostics`` (default 10000): the most recent steps',
        the oldest dropped in blocks of a tenth, so that a long run's memory stays bounded (a
        record holds its step's solution and ``theta``). ``None``: every step's.
    stall_steps : int or None
        Solved steps without progress toward the active set's reference that make a stall
        (:mod:`~safe_deepc_gym.control.stall`). ``None`` (default): ``stall_time`` of the data's
        sampling time, at least 10 steps (10 steps if the data have no ``dt``).
    stall_time : float or None
        The stall window in seconds when ``stall_steps`` is None (default 1.0: 10 steps of the
        ground robots, 100 of the quadcopter). Both ``None``: no stall detection.
    stall_tol : float
        Smallest decrease of the distance to the reference (output units, default 1e-3) that
        counts as progress.

    Raises
    ------
    TrackerConfigError
        For a negative or non-finite ``output_margin``, ``beta_reg``, ``rho`` or ``lookahead``;
        a length, horizon or rank that is not an integer >= 1 (``output_shift`` not 0 or 1).
    """

    T_ini: int  # noqa: N815
    N: int
    robust: bool = True
    lambda_g: float | None = None
    lambda_sigma: float = 1e4
    output_indices: Sequence[int] | None = None
    input_set: Any | None = None
    stop_input: ArrayLike | None = None
    solver: str = "daqp"
    time_budget_s: float | None = None
    rho: float = 1.0
    Q: ArrayLike | float | None = None
    R: ArrayLike | float | None = None
    u_ref: ArrayLike | None = None
    Q_other: ArrayLike | float | None = None  # noqa: N815
    other_outputs: Sequence[int] | None = None
    y_other_ref: ArrayLike | None = None
    lookahead: float | None = None
    beta_reg: float = 1e-3
    lambda_g_scaling: Literal["none", "columns"] = "none"
    output_margin: float = 0.0
    final_approach: bool = True
    rank: int | None = None
    predictor: Literal["deepc", "least_squares"] = "deepc"
    relative_outputs: bool = False
    n_x: int | None = None
    output_shift: int = 1
    kind: Literal["hankel", "page"] = "hankel"
    check_data: bool = True
    refresh_every: int | None = None
    obs_to_output: Callable[[Any], ArrayLike] | None = None
    set_tol: float = 1e-6
    primal_tol: float = 1e-5
    solver_options: dict[str, Any] | None = field(default=None)
    detailed_diagnostics: bool = False
    max_diagnostics: int | None = 10_000
    stall_steps: int | None = None
    stall_time: float | None = 1.0
    stall_tol: float = 1e-3

    def __post_init__(self) -> None:
        raw = {"output_margin": self.output_margin, "beta_reg": self.beta_reg, "rho": self.rho}
        norm: dict[str, Any] = {
            "T_ini": as_count("T_ini", self.T_ini), "N": as_count("N", self.N),
            "robust": bool(self.robust),
            "lambda_g": None if self.lambda_g is None else float(self.lambda_g),
            "lambda_sigma": float(self.lambda_sigma),
            "solver_options": dict(self.solver_options or {}), "rho": float(self.rho),
            "beta_reg": float(self.beta_reg), "output_margin": float(self.output_margin),
            "rank": None if self.rank is None else as_count("rank", self.rank),
            "n_x": None if self.n_x is None else as_count("n_x", self.n_x),
            "relative_outputs": bool(self.relative_outputs),
            "final_approach": bool(self.final_approach), "set_tol": float(self.set_tol),
            "primal_tol": float(self.primal_tol),
            "output_shift": as_count("output_shift", self.output_shift, 0),
            "check_data": bool(self.check_data),
            "refresh_every": None if self.refresh_every is None
            else as_count("refresh_every", self.refresh_every),
            "detailed_diagnostics": bool(self.detailed_diagnostics),
            "max_diagnostics": None if self.max_diagnostics is None
            else as_count("max_diagnostics", self.max_diagnostics),
            "stall_steps": None if self.stall_steps is None
            else as_count("stall_steps", self.stall_steps),
            "stall_tol": float(self.stall_tol),
            "stall_time": None if self.stall_time is None else float(self.stall_time),
        }
        for name, value in norm.items():
            object.__setattr__(self, name, value)
        tb = self.time_budget_s
        if tb is not None:
            if not (isinstance(tb, int | float) and np.isfinite(tb) and tb > 0):
                raise TrackerConfigError(
                    f"time_budget_s must be a positive number of seconds (or None), got {tb!r}")
            if self.solver != "daqp":
                raise TrackerConfigError(
                    f"time_budget_s needs solver='daqp' (its time limit), got solver="
                    f"{self.solver!r}: use solver='daqp' or time_budget_s=None")
            object.__setattr__(self, "time_budget_s", float(tb))
        if self.output_shift not in (0, 1):
            raise TrackerConfigError(f"output_shift must be 0 or 1, got {self.output_shift}")
        if not np.isfinite(self.output_margin) or self.output_margin < 0:
            raise TrackerConfigError(
                "output_margin must be a finite distance >= 0 in output units, got "
                f"{raw['output_margin']}"
            )
        if not np.isfinite(self.beta_reg) or self.beta_reg < 0:
            raise TrackerConfigError(f"beta_reg must be finite and >= 0, got {raw['beta_reg']}")
        if not np.isfinite(self.stall_tol) or self.stall_tol < 0:
            raise TrackerConfigError(f"stall_tol must be finite and >= 0, got {self.stall_tol}")
        if self.stall_time is not None and not (np.isfinite(self.stall_time)
                                                and self.stall_time > 0):
            raise TrackerConfigError(f"stall_time must be > 0 s (or None), got {self.stall_time}")
        if self.rho < 0:
            raise TrackerConfigError(f"rho must be >= 0, got {raw['rho']}")
        la = self.lookahead
        if la is not None and (not np.isfinite(la) or float(la) <= 0):
            raise TrackerConfigError(
                f"lookahead must be a finite distance > 0 in output units (or None), got {la}"
            )
        object.__setattr__(self, "lookahead", None if la is None else float(la))

    def stall_window(self, dt: float) -> int | None:
        """Steps of the stall window for the sampling time ``dt`` (s; NaN: unknown)."""
        if self.stall_steps is not None or self.stall_time is None:
            return self.stall_steps
        if not (np.isfinite(dt) and dt > 0):
            return 10
        return max(10, int(np.ceil(self.stall_time / dt - 1e-9)))

    @property
    def effective_lambda_g(self) -> float:
        """``lambda_g``, or its default (1e-3 for ROPT, 0 for OPT) when not given."""
        return float((1e-3 if self.robust else 0.0) if self.lambda_g is None else self.lambda_g)
