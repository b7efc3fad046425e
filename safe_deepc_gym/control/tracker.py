"""Data-enabled predictive tracking of a sequence of safe sets (Sec. 5.2-5.4, Algorithm 4).

:class:`DeePCTracker` is a policy with an SB3-like ``predict``: at every step it reads the
output ``y_t``, updates the initial trajectory (:mod:`~safe_deepc_gym.control.history`), picks
the active safe set with the switching of Algorithm 4 (:mod:`~safe_deepc_gym.control.switching`),
solves OPT (11) or ROPT (12) -- optionally with the quadratic terms of Remark 5.2 -- in the
reduced form of :mod:`~safe_deepc_gym.control.contraction` over the exact DeePC parametrisation
(:mod:`~safe_deepc_gym.control.deepc`) with a persistent, warm-started solver
(:mod:`~safe_deepc_gym.control.qp`), and applies the first input or a counted fallback
(:mod:`~safe_deepc_gym.control.fallback`). Options: :class:`~.config.TrackerConfig`; sets
tightened by ``output_margin`` and the final approach: :mod:`~safe_deepc_gym.control.tightening`.

Indexing: with the default ``output_shift=1`` the measured ``y_t`` is the last sample of
``y_ini`` and the N predicted outputs ``y_{1..N|t}`` follow the inputs ``u_{0..N-1|t}``; the
paper's ``k = 0`` contraction constraint is applied to the measured ``y_t`` (it only bounds
``beta_0`` from below, so it is the test ``y_t in Y_i``). With ``output_shift=0`` the
predictions are ``y_{0..N-1|t}`` and prediction ``k`` is paired with ``beta_{k+1}``. If ``y_t``
lies outside the active set (disturbance), the ``beta_0`` bound is dropped
(``diagnostics.outside_set``) and the predictions are still forced into the set.

Every set's constraint matrix is precomputed (a switch updates ``C`` once, other steps only
``g, u``). A solution is applied only if solved, within ``primal_tol`` and certified by
:class:`~safe_deepc_gym.control.certify.SolutionCertifier`; otherwise (a solver that raises
included) the counted fallback chain runs, with a logged warning once per episode. NaN/inf
outputs, stalls and the statuses: :mod:`~safe_deepc_gym.control.recovery`,
:mod:`~safe_deepc_gym.control.stall`, :mod:`~safe_deepc_gym.control.diagnostics`.

SB3: ``evaluate_policy(tracker, env)`` works as is: the output is read from the observation
(:func:`~safe_deepc_gym.control.diagnostics.read_output`; a one-env ``VecEnv`` batch gives a
batched action), the returned input completes the transition at the next ``predict``
(``observe`` overrides it) and ``episode_start`` resets the episode.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.config import TrackerConfig, TrackerConfigError
from safe_deepc_gym.control.diagnostics import StepDiagnostics, all_finite, read_output, unbatch
from safe_deepc_gym.control.fallback import FallbackChain
from safe_deepc_gym.control.history import IOHistory
from safe_deepc_gym.control.moving import ObstacleForecast, TrackerMoving
from safe_deepc_gym.control.persistence import TrackerPersistence
from safe_deepc_gym.control.qp import QPSolution
from safe_deepc_gym.control.recovery import TrackerRecovery
from safe_deepc_gym.control.stall import StallMonitor, distance
from safe_deepc_gym.control.switching import carrot_point, carrot_reference
from safe_deepc_gym.control.tracker_build import TrackerBuild
from safe_deepc_gym.control.tracker_plan import TrackerPlan
from safe_deepc_gym.data.iodata import IOData

__all__ = ["DeePCTracker", "StepDiagnostics", "TrackerConfig", "TrackerConfigError"]

_MIRRORED = ("T_ini", "N", "robust", "lambda_sigma", "lambda_g_scaling", "solver",
             "time_budget_s", "solver_options", "rho", "beta_reg", "output_margin", "rank",
             "predictor", "relative_outputs", "final_approach", "set_tol", "primal_tol",
             "output_shift", "kind", "n_x", "check_data", "refresh_every", "obs_to_output",
             "detailed_diagnostics", "lookahead", "stall_steps", "stall_tol", "stall_time",
             "max_diagnostics")
_STATS = ("steps", "solved", "fallback_shifted", "fallback_stop", "switches", "outside",
          "invalid_output", "solver_errors", "rejected", "internal_errors", "stalls",
          "stall_rank_cuts", "stalls_unresolved", "over_budget")
#: ``(sigma_norm, ini_residual, ini_source)`` of ROPT's cheap record (``_residuals``' values)
_NO_RESIDUALS = (float("nan"), 0.0, None)


class DeePCTracker(TrackerBuild, TrackerRecovery, TrackerPlan, TrackerPersistence,
                   TrackerMoving):
    """Safe-set tracking DeePC policy (Algorithm 4) with an SB3-like ``predict``.

    Parameters
    ----------
    data : IOData
        Offline input-output data (mosaic if several experiments).
    plan : object
        ``plan.sets`` (sequence of polytopes ``.A``, ``.b`` or ``(A, b)`` tuples; the last is
        the target) and ``plan.references`` (array (n_sets - 1, n_pos)).
    config : TrackerConfig, optional
        The options; keyword arguments (the fields of :class:`TrackerConfig`, e.g. ``T_ini``,
        ``N``, ``robust``, ``Q``) build one or replace fields of ``config``.
    obstacle_forecast : ObstacleForecast, optional
        Moving obstacles' forecast: plans too close to it wait or evade (:mod:`.moving`).

    Attributes
    ----------
    config, setup, tightened : TrackerConfig, TrackingSetup, TightenedSets
        Options; validated plan, input set and weights; sets and references after the
        tightening (``margins``, ``facet_weights``, ``references``, ``qp_references``).
    history, switcher, fallback : IOHistory, SetSwitcher, FallbackChain
        The initial trajectory, the active set and the fallback chain.
    model, aff : BehavioralModel, AffineDeePC
        The data model and its parametrisation of the position outputs.
    stats : dict
        Counters ``steps, solved, fallback_shifted, fallback_stop, switches, outside`` and those
        of :mod:`~safe_deepc_gym.control.recovery`.
    diagnostics : list of StepDiagnostics
        One record per ``predict``, the most recent ``max_diagnostics`` (at least) of them.
    """

    def __init__(self, data: IOData, plan: Any, config: TrackerConfig | None = None, *,
                 obstacle_forecast: ObstacleForecast | None = None, **kwargs: Any) -> None:
        if not isinstance(data, IOData):
            raise TrackerConfigError(f"data must be an IOData, got {type(data).__name__}")
        if config is None:
            config = TrackerConfig(**kwargs)
        elif kwargs:
            config = replace(config, **kwargs)
        c = self.config = config
        self.data = data
        self.n_u, self.n_y = data.n_u, data.n_y
        for name in _MIRRORED:  # read-only mirrors of the configuration
            setattr(self, name, getattr(c, name))
        self.lambda_g = c.effective_lambda_g
        self._install_plan(plan)  # sets, references, tightening, switcher (tracker_plan)
        self.history = IOHistory(c.T_ini, self.n_u, self.n_y, output_shift=c.output_shift,
                                 record=bool(c.refresh_every))
        self.fallback = FallbackChain(self.stop_input, horizon=c.N)
        self.stall = StallMonitor(c.stall_window(data.dt), c.stall_tol)
        self._build(data)
        self.stats: dict[str, int] = {}
        self.diagnostics: list[StepDiagnostics] = []
        self.reset()
        self._install_forecast(obstacle_forecast)  # moving obstacles (None: no review)

    # ------------------------------------------------------------- episodes
    def reset(self) -> None:
        """Start a new episode: clear the history, the active set and the fallback state."""
        self.history.reset()
        self.switcher.reset()
        self.fallback.reset()
        self.stall.reset()
        self._warned = self._stall_warned = False
        self._t = 0
        self._reset_solver()
        for k in _STATS:
            self.stats.setdefault(k, 0)

    def set_history(self, u_ini: ArrayLike, y_ini: ArrayLike) -> None:
        """Set the initial trajectory explicitly.

        Parameters
        ----------
        u_ini : array_like (T_ini, n_u)
            ``u_{t-T_ini..t-1}``.
        y_ini : array_like (T_ini + 1, n_y)
            ``y_{t-T_ini..t}`` (the last row is the current output).
        """
        self.history.set(u_ini, y_ini)

    def observe(self, u: ArrayLike, y: ArrayLike) -> None:
        """Record a transition: input ``u`` was applied at the current time, then ``y`` measured.

        Use it when the applied input differs from the returned action (a safety filter, a
        different controller during warm-up) or to fill the history; the next ``predict`` then
        uses ``y`` as the current output. A NaN/inf ``y`` is replaced by the last valid output.

        Parameters
        ----------
        u : array_like (n_u,)
        y : array_like (n_y,)
        """
        uu = np.asarray(u, dtype=np.float64).ravel()
        yy = np.asarray(y, dtype=np.float64).ravel()
        if uu.shape != (self.n_u,) or yy.shape != (self.n_y,) or not all_finite(uu):
            raise TrackerConfigError(f"observe expects a finite u ({self.n_u},) and y "
                                     f"({self.n_y},), got {uu.tolist()}, shape {yy.shape}")
        if not all_finite(yy):
            if self.history.y is None:
                return
            yy = self.history.y[-1].copy()
        self.history.observe(uu, yy, self.stop_input)

    # -------------------------------------------------------------- predict
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
        *,
        output: ArrayLike | None = None,
        info: dict[str, Any] | None = None,
    ) -> tuple[FloatArray, Any]:
        """Input for the current output (SB3 ``predict``); returns ``(action, state)``.

        ``y_t``: ``output``, ``info["output"]``, else from the observation (:func:`read_output`).
        ``state`` is passed through; ``episode_start`` (true) resets first; ``deterministic``
        is ignored. Never raises for a solver failure or a NaN/inf output (statuses: module doc).
        """
        if episode_start is not None and bool(np.any(episode_start)):
            self.reset()
        t_start = time.perf_counter()
        obs, batched = unbatch(observation)
        y = read_output(obs, output, info, self.config.obs_to_output, self.n_y)
        if not all_finite(y):
            action, diag = self._invalid_output(y)
        else:
            self.history.measure(y, self.stop_input)
            if self.config.refresh_every:  # the online data refresh when enabled
                self._maybe_refresh()
            try:
                action, diag = self._step(y, t_start)
            except Exception as e:  # never propagates: a counted fallback
                action, diag = self._fallback_step(y, "internal_error", repr(e))
        self.history.pending = action.copy()
        self._t += 1
        d = self.diagnostics
        d.append(diag)
        if (cap := self.config.max_diagnostics) is not None and len(d) > cap + cap // 10:
            del d[: len(d) - cap]  # the oldest, a block at a time (amortised O(1) per step)
        return (action[None, :] if batched else action), state

    def __call__(self, y: ArrayLike) -> FloatArray:
        """Shorthand for ``predict(None, output=y)[0]``."""
        return self.predict(None, output=y)[0]

    def _step(self, y: FloatArray, t_start: float) -> tuple[FloatArray, StepDiagnostics]:
        ps, sw, st, core = self._pos_slice, self.switcher, self.stats, self.contraction
        p = y[self._pos] if ps is None else y[ps].copy()  # the same new array
        switched, outside = sw.update(p, pl := p.tolist())
        j = sw.active or 0
        st["steps"] += 1
        if switched:
            st["switches"] += 1
        if outside:
            st["outside"] += 1
        rows = self._per_set[j]
        theta = self.history.theta()
        r = self._qp_ref_lists[j]  # = qp_references[j] (rows.yr) as Python floats
        dist = distance(p, self.qp_references[j])  # = np.linalg.norm: the stall's progress
        t0 = time.perf_counter()
        g, u, shift, la = core.g, core.u, None, self.config.lookahead
        if la is not None:  # the Q term's reference q_reference(j, p) minus the set's
            shift = np.array([a - b for a, b in zip(carrot_point(r, pl, la, dist), r,
                                                       strict=True)])
        core.fill(rows, theta, g, u, shift)  # in place, into the solver's vectors
        # contraction at k = 0 on the measured output: feasible iff phi(y_t) <= 1, i.e. y_t in Y_j
        if not sw.contains_active(p):  # = contains(j, p)
            outside = True
        prep = time.perf_counter() - t0  # the filling; the solver times its update (setup_time)
        qp = self._qp
        try:
            if j != self._qp_set:
                self._qp_set = j
                qp.update(g=g, u=u, C=rows.C)
            else:
                qp.update(g=g, u=u)
            sol = qp.solve()
        except Exception as e:  # a solver that raises is a counted fallback (status below)
            self._qp_set, prep = -1, 0.0  # re-send the set's rows next step
            st["solver_errors"] += 1
            sol = QPSolution(x=None, status="solver_error", extras={"error": repr(e)})
        return self._finish(sol, theta, p, j, switched, outside, prep, t_start, dist)

    def _finish(self, sol: QPSolution, theta: FloatArray, p: FloatArray, j: int,
                switched: bool, outside: bool, prep: float, t_start: float,
                dist: float) -> tuple[FloatArray, StepDiagnostics]:
        """Check the solution, apply it or the fallback chain, record the step."""
        fallback, useq, x, st = None, None, sol.x, self.stats
        status, reason, stalled = sol.status, None, False
        cert = self._certifier  # this step's (a stall below may rebuild the model)
        ok = x is not None and sol.found and sol.primal_residual <= self.config.primal_tol
        if ok and x is not None:  # never the solver's status alone: check the solution
            reason, _viol, useq = cert.inputs_ok(j, x, theta, finite=sol.kkt_certified)
            if reason is not None:
                ok, status = False, "rejected"
                st["rejected"] += 1
        if (ex := sol.extras) and ex.get("over_budget"):
            over = True
            st["over_budget"] += 1
        else:
            over = False
        if ok and useq is not None:
            action = useq[0].copy()
            self.fallback.accept(useq)
            st["solved"] += 1
        else:
            if not over:  # a stopped solve's working set is progress: the next one resumes it
                self._reset_solver()
            action, fallback = self.fallback.next()
            st[f"fallback_{fallback}"] += 1
            self._warn(f"QP not solved at step {self._t} (status {status}"
                       f"{'' if reason is None else ', failed check ' + reason}, residual "
                       f"{sol.primal_residual:.2e}); applying the {fallback} fallback input")
        mv = None if self._forecast is None else self._review_moving(j, theta, action, (
            useq, cert.outputs(x, theta)) if ok and x is not None and useq is not None else None)
        if mv is not None:  # the plan runs at a moving obstacle: wait or evade
            action, status, useq, ok = mv.action, mv.status, mv.inputs, False
            self.fallback.accept(mv.inputs)
        at_target = j == self.n_sets - 1 and not outside  # arrived: nothing to progress to
        if self.stall.update(j, dist, ok and not at_target):
            status, stalled = "stalled", True
            self._resolve_stall()
        c = self.config  # ROPT's cheap record: no residuals to form (see _residuals)
        sigma_norm, ini_res, ini_src = (_NO_RESIDUALS if c.robust and not c.detailed_diagnostics
                                        else self._residuals(theta, x if ok else None))
        # a certified step's predictions are formed when read; a rejected one's now
        lazy = (cert, j, x, theta, p) if ok and useq is not None and x is not None else None
        yseq = mv.outputs if mv is not None else (
            cert.outputs(x, theta) if not ok and useq is not None and x is not None else None)
        diag = StepDiagnostics(  # positional, in the order of its signature (a keyword call of
            # 23 arguments costs microseconds): t .. fallback, action, betas, the 3 times,
            self._t, j, switched, outside, status, fallback, action.copy(), None, sol.solve_time,
            prep + sol.setup_time, time.perf_counter() - t_start,
            # objective, primal_residual, iterations, sigma_norm, ini_residual, predictions
            sol.objective / self.contraction.obj_scale, sol.primal_residual, sol.iterations,
            sigma_norm, ini_res, useq, yseq,
            # certificate, error, stalled, lazy, ini_source
            reason, ex.get("error") if ex else None, stalled, lazy, ini_src)
        if c.detailed_diagnostics:  # the full record now
            diag.betas  # noqa: B018 - forms the outputs and the betas
        return action, diag

    # ------------------------------------------------------------ accessors
    def current_theta(self) -> FloatArray:
        """``theta = [u_ini; y_ini]`` of the current history (physical units)."""
        return self.history.theta()

    def q_reference(self, j: int, p: ArrayLike) -> FloatArray:
        """Reference of the ``Q`` term for active set ``j`` at position ``p`` (``lookahead``).

        Returns ``qp_references[j]`` without ``lookahead``; otherwise the point of the segment
        from ``p`` to it at distance at most ``lookahead`` from ``p``
        (:func:`~safe_deepc_gym.control.switching.carrot_reference`).
        """
        return carrot_reference(self.qp_references[j], p, self.config.lookahead)

    @property
    def active_set(self) -> int | None:
        """Index of the active safe set (``None`` before the first step)."""
        return self.switcher.active

    @property
    def last_diagnostics(self) -> StepDiagnostics | None:
        """Diagnostics of the most recent step."""
        return self.diagnostics[-1] if self.diagnostics else None

    @property
    def t(self) -> int:
        """Steps of the current episode."""
        return self._t

    @property
    def qp(self) -> Any:
        """The persistent solver of the reduced QP."""
        return self._qp

    @property
    def hessian(self) -> FloatArray:
        """Hessian of the reduced QP (constant between data refreshes)."""
        return self._H

    # -------------------------------------------------------- data refresh
    @classmethod
    def from_env(cls, env: Any, *, seed: int = 0, **overrides: Any) -> DeePCTracker:
        """Collect data safely, plan and configure from the data (see ``tracker_from_env``)."""
        from safe_deepc_gym.control.from_env import tracker_from_env

        return tracker_from_env(env, cls, seed=seed, **overrides)  # type: ignore[no-any-return]
