"""DeePC predictive safety filter as a Gymnasium wrapper (any agent, no model: only env data).

Every proposal ``u_p`` is replaced by the closest input ``u_{0|t}`` whose N-step data-driven
prediction stays in a convex safe set ``S = {y_pos : F y_pos <= h}`` around the robot, keeps the
inputs in ``U`` and ends at an equilibrium (last ``n_t`` inputs at the stop input, constant
outputs): the QP of :mod:`safe_deepc_gym.control.filter_qp`. The terminal equilibrium makes the
filter recursively feasible; the N-step prediction lets lagging robots (the mecanum wheels follow
the command with a delay) stop in time. One step (:meth:`SafetyFilter.filter`: bookkeeping,
:meth:`SafetyFilter._project`: the math):

1. closed-form certificate of ``u_p`` in the active set
   (:mod:`safe_deepc_gym.control.filter_certificate`): ``u_p`` is applied unchanged;
2. the same in a set grown around the output and the rest of the certified plan
   (:mod:`safe_deepc_gym.wrappers.filter_sets`; switched to if it certifies);
3. the QP in the grown set (switched to if solved), then in the active set;
4. the fallback chain: the certified plan shifted by its age, then the stop input
   (:mod:`safe_deepc_gym.wrappers.filter_episode`). Every use is counted (``stats``).

A QP solution is applied only if :meth:`~safe_deepc_gym.control.filter_qp.FilterQP.certified_plan`
certifies it independently of the solver's status (else ``stats["uncertified_solutions"]``,
fallback); a solver that raises is a counted fallback (``status="solver_error"``); an output
with no safe set (inside the margin band) gets the recovery input
(:mod:`~safe_deepc_gym.wrappers.filter_recovery`, ``status="recovery"``). A non-finite output
(``info["output"]``, ``output_fn`` or ``filter(output=...)``) gives ``status="invalid_output"``
and the stop input; it does not enter the history. A non-finite proposal is replaced by the
stop input, which is then certified as any proposal (``status="invalid_action"``). Nothing
raises in ``step``; timings are on ``timing`` (:mod:`~safe_deepc_gym.wrappers.filter_timing`),
not in ``info`` (``check_env`` passes).

Sets keep ``d_min + margin`` from obstacles, ``margin`` from the workspace boundary; defaults of
margin and data length: :mod:`safe_deepc_gym.wrappers.filter_env`. ``enabled=False`` (or
``filter_enabled = False`` at run time) passes actions through, still reported;
``correction_penalty`` subtracts ``penalty ||u_applied - u_p||`` from the reward. Moving
obstacles: :mod:`~safe_deepc_gym.wrappers.filter_moving`. Measurements: docs/filter.md.
"""

from __future__ import annotations

import math
import time
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.diagnostics import all_finite
from safe_deepc_gym.control.filter_certificate import BrakingCertificate
from safe_deepc_gym.control.filter_qp import (
    HARD_MARGIN,
    SOFT_MARGIN_WEIGHT,
    FilterQP,
    SafetyFilterError,
    check_solver,
    slack_bound,
)
from safe_deepc_gym.data.excitation import check_int, select_rank
from safe_deepc_gym.data.iodata import IOData
from safe_deepc_gym.envs.protocol import planning_scene
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.wrappers.filter_data import FilterData
from safe_deepc_gym.wrappers.filter_env import (
    T_DATA_EXACT,
    T_DATA_NOISY,
    OutputFn,
    default_data_length,
    default_margin,
    env_noise_std,
    equilibrium_input,
    interior_stop_input,
    into_input_set,
    is_zero,
    read_env,
    read_output,
)
from safe_deepc_gym.wrappers.filter_episode import FilterEpisode
from safe_deepc_gym.wrappers.filter_moving import MovingGuard, moving_guard
from safe_deepc_gym.wrappers.filter_persistence import FilterPersistence
from safe_deepc_gym.wrappers.filter_project import FilterProjection, position_index
from safe_deepc_gym.wrappers.filter_sets import FilterSets, SceneWatch
from safe_deepc_gym.wrappers.filter_timing import FilterTiming

__all__ = ["HARD_MARGIN", "SOFT_MARGIN_WEIGHT", "T_DATA_EXACT", "T_DATA_NOISY", "SafetyFilter",
           "SafetyFilterError", "default_data_length", "default_margin", "env_noise_std",
           "select_rank", "wrap_filter"]

_STATS = ("steps", "interventions", "certified", "solved", "qp_failures", "fallback_shifted",
          "fallback_stop", "set_switches", "set_switch_rejected", "band_start_sets",
          "band_exits", "soft_margin_steps", "solver_errors", "uncertified_solutions", "recovery",
          "invalid_outputs", "invalid_actions", "internal_errors")


class SafetyFilter(FilterData, FilterProjection, FilterPersistence,
                   gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """DeePC predictive safety filter for any env exposing a Scene and ``info["output"]``.

    Parameters
    ----------
    env : gymnasium.Env
        ``env.unwrapped.scene`` (Scene), ``env.unwrapped.input_set`` (Polytope ``U``),
        ``env.unwrapped.output_indices`` (position components of ``info["output"]``), and
        ``info["output"]`` from ``reset`` and ``step``.
    data : IOData, optional
        Offline input-output data. ``None``: ``T_data`` samples of uniform inputs in ``U`` are
        collected through ``env.unwrapped`` first (seed ``data_seed``,
        :func:`~safe_deepc_gym.wrappers.filter_env.collect_and_fit`); the env is then reset by
        the caller's next ``reset``.
    T_ini, N : int
        Initial-trajectory length and prediction horizon (mecanum settings: 20 and 10).
    T_data : int, optional
        Samples to collect when ``data`` is None (default: the persistently exciting length
        of :func:`default_data_length`, 200 on the ground robots; 1000 when those data show
        noise, :mod:`~safe_deepc_gym.wrappers.filter_margin`). The env's declared noise
        level is not read.
    n_terminal : int, optional
        ``n_t``: number of final predicted inputs fixed to the stop input (outputs constant).
        Default from the data: 2 on exact data (the equilibrium of the lagged robots), 1 when
        the data show noise (the two-step equilibrium is then often infeasible for the
        data-driven predictor: 8 % of a random agent's steps on the noisy Workspace2D).
    margin : float, optional
        Robustness margin (m) of the safe sets (default: ``1 mm + 5 sigma`` with the noise
        level ``sigma`` estimated from the data by held-out prediction,
        :func:`~safe_deepc_gym.wrappers.filter_margin.data_margin`; ``autoconf`` reports it).
    safe_set : {"auto", "box", "homothety"}
        Online set construction (``"auto"``: boxes for box scenes, else homotheties).
    stop_input : array_like, optional
        Equilibrium input in the interior of ``U`` (default
        :func:`~safe_deepc_gym.wrappers.filter_env.equilibrium_input`: the env's
        ``equilibrium_input``, else ``hover_thrust_n`` per rotor, else zeros).
    model_order : "auto", int or None
        Rank truncation of the data matrix (:func:`~safe_deepc_gym.control.filter_qp.
        filter_model`): ``"auto"`` (largest gap), ``n_x`` or None (numerical rank).
    robust : bool, optional
        ROPT-style slack on ``y_ini`` (weight ``lambda_sigma``) instead of the exact OPT
        elimination (default: iff the data are noisy, i.e. have no exact low rank).
    lambda_sigma, u_reg : float
        Weights of the robust model's slack and of ``w_u``, the future inputs' deviation from the
        stop input (uniqueness).
    correction_penalty : float
        Reward penalty per m/s of correction (0: off).
    enabled, data_seed : bool, int
        Filter active (False: pass-through with diagnostics); seed of the data collection.
    pass_tol, primal_tol : float
        A certified first input within ``pass_tol`` of the proposal applies the proposal as is
        (certified to within the solver tolerance); the largest accepted primal residual.
    solver : {"daqp", "active_set", "proxsuite"}
        QP solver (:mod:`safe_deepc_gym.control.qp`): ``"daqp"`` (default; persistent DAQP,
        warm-started, KKT-checked, ProxQP fallback), ``"active_set"`` (numpy) or ``"proxsuite"``.
    solver_options : dict, optional
        Settings over the filter's defaults (:meth:`~safe_deepc_gym.control.filter_qp.
        FilterQP.solver_settings`), e.g. DAQP's ``primal_tol``, ProxQP's ``eps_abs``.
    check_data : bool
        Run the core's data checks (length, excitation, lag) on the data.
    soft_margin : bool
        Make the margin beyond 1 mm soft (box sets only; ``soft_margin_max`` is the largest
        facet widening, 0 when off; uses are counted in ``stats["soft_margin_steps"]``).
    output_fn : callable ``(obs, info) -> y``, optional
        Reads the measured output (default ``info["output"]``); also used for the data.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        data: IOData | None = None,
        *,
        T_ini: int = 20, N: int = 10, T_data: int | None = None,  # noqa: N803
        n_terminal: int | None = None, margin: float | None = None, safe_set: str = "auto",
        stop_input: ArrayLike | None = None, model_order: str | int | None = "auto",
        robust: bool | None = None, lambda_sigma: float = 1e4, u_reg: float = 1e-4,
        correction_penalty: float = 0.0, enabled: bool = True, data_seed: int = 0,
        pass_tol: float = 1e-6, primal_tol: float = 1e-6, solver: str = "daqp",
        solver_options: dict[str, Any] | None = None, check_data: bool = True,
        soft_margin: bool = True, output_fn: OutputFn | None = None,
    ) -> None:
        args = {k: v for k, v in locals().items() if k not in ("self", "env", "__class__")}
        gym.utils.RecordConstructorArgs.__init__(self, **args)  # env.spec.make() rebuilds it
        gym.Wrapper.__init__(self, env)
        base, self.output_indices, self._Fu, self._fu = read_env(env)
        self._base = base  # env.unwrapped (step: the scene watch)
        self.scene = planning_scene(base)  # the footprint's scene (a point: base.scene)
        self._scene_watch = SceneWatch(getattr(base, "scene", None))
        self._pos_idx = position_index(self.output_indices)
        self.n_u = self._Fu.shape[1]
        self.T_ini, self.N = int(T_ini), int(N)
        self.n_terminal = 2 if n_terminal is None else int(n_terminal)  # None: from the data
        if self.T_ini < 1 or self.N < 2:
            raise SafetyFilterError(f"need T_ini >= 1 and N >= 2, got T_ini={T_ini}, N={N}")
        if not 1 <= self.n_terminal < self.N:
            raise SafetyFilterError(
                f"n_terminal must be in [1, N-1] = [1, {self.N - 1}], got {n_terminal}")
        depth = self.T_ini + self.N
        self._auto_T = T_data is None and data is None  # noisy data then ask for T_DATA_NOISY
        if T_data is None and data is None:  # the output dimension from one reset of the env
            obs0, info0 = base.reset(seed=data_seed)
            n_y = read_output(info0, -1, obs0, output_fn).size
            T_data = default_data_length(0.0, self.n_u, n_y, depth)
        elif T_data is None:
            T_data = data.T if isinstance(data, IOData) else default_data_length(0.0)
        self.T_data = check_int("T_data", T_data, 1, "(samples)", integral_floats=True,
                                error=SafetyFilterError)
        if margin is not None:
            margin = float(margin)
            if not np.isfinite(margin) or margin < 0:
                raise SafetyFilterError(f"margin must be finite and >= 0, got {margin}")
        self.safe_set_kind = safe_set
        self.stats: dict[str, int] = dict.fromkeys(_STATS, 0)
        self.stop_input, self._fu_slack = interior_stop_input(
            equilibrium_input(base, self.n_u) if stop_input is None else stop_input, self._Fu,
            self._fu)
        self._zero_stop = is_zero(self.stop_input)  # into_input_set: u - stop is u
        self.output_fn = output_fn
        self.timing = FilterTiming()
        self.model_order, self.robust = model_order, robust
        self.lambda_sigma, self.u_reg = float(lambda_sigma), float(u_reg)
        if not np.isfinite(self.u_reg) or self.u_reg <= 0:
            raise SafetyFilterError(f"u_reg must be finite and > 0, got {u_reg}")
        self.correction_penalty = float(correction_penalty)
        if not np.isfinite(self.correction_penalty) or self.correction_penalty < 0:
            raise SafetyFilterError(
                f"correction_penalty must be finite and >= 0, got {correction_penalty}")
        self.filter_enabled, self.data_seed = bool(enabled), int(data_seed)
        self.pass_tol, self.primal_tol = float(pass_tol), float(primal_tol)
        self.solver, self.solver_options = check_solver(solver), dict(solver_options or {})
        self.check_data, self.soft_margin = bool(check_data), bool(soft_margin)
        t0 = time.perf_counter()
        self._fit_data(base, data, margin, n_terminal is None)
        self.sets = FilterSets(self.scene, safe_set, self.margin, self.stats)
        #: sets swept over the moving obstacles' predicted motion (None: the env has none)
        self.moving_guard: MovingGuard | None = moving_guard(base, self.N)
        self._build_qp()
        self.build_time = time.perf_counter() - t0
        self._episode = FilterEpisode(self.T_ini, self.N, self.n_y, self.stop_input)
        self._reset_history(None)
        self._invalid = False  # the last output was not finite

    def _build_qp(self) -> None:
        """The filter QP of the fitted model and its certificate."""
        soft = self.soft_margin and self.sets.is_box  # a polytope's vertices move further
        self.soft_margin_max = slack_bound(self.margin, len(self.output_indices)) if soft else 0.0
        self.filter_qp = FilterQP(
            self.aff, self._Fu, self._fu, self.sets.F, self.stop_input, N=self.N,
            n_terminal=self.n_terminal, u_reg=self.u_reg, soft_margin_max=self.soft_margin_max,
            solver=self.solver, solver_options=self.solver_options)
        self.certificate: BrakingCertificate = self.filter_qp.certificate

    def _reset_history(self, y: FloatArray | None) -> None:
        """A new episode at rest at ``y``: history, safe set, plan, warm start, episode stats."""
        self._episode.reset(y)
        self.sets.reset()
        self.filter_qp.reset_warm_start()
        self.episode_stats: dict[str, float] = {"steps": 0, "interventions": 0, "fallbacks": 0,
                                                "correction_sum": 0.0, "filter_time_sum": 0.0}

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the filter's history, safe set and fallback state."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._new_scene()  # options["scene"] may have changed it
        y = read_output(info, self.n_y, obs, self.output_fn)
        self._reset_history(y if np.all(np.isfinite(y)) else None)
        self._invalid = not np.all(np.isfinite(y))
        if self.moving_guard:
            self.moving_guard.update(self)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Filter ``action``, apply the certified input, record the transition."""
        if self._episode.y is None and not self._invalid:
            raise SafetyFilterError("call reset() before step()")
        if self.moving_guard:  # the obstacles' predicted motion from now on
            self.moving_guard.update(self)
        applied, rec = self.filter(action, np.full(self.n_y, np.nan) if self._invalid else None)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        if self._scene_watch.changed(getattr(self._base, "scene", None)):
            self._new_scene()  # an obstacle appeared or moved: new sets from the next step
        u_env = np.asarray(info.get("applied_action", applied), dtype=np.float64).ravel()
        y = read_output(info, self.n_y, obs, self.output_fn)
        self._invalid = not all_finite(y)
        if not self._invalid and self._episode.y is None:  # a non-finite one never enters
            self._reset_history(y)  # the first finite output of the episode
        elif not self._invalid:
            self._episode.push(u_env, y)
        if self.correction_penalty:
            reward = float(reward) - self.correction_penalty * rec["correction"]
        info["safety_filter"] = rec
        return obs, reward, terminated, truncated, info

    def _new_scene(self) -> None:
        """Read the env's (footprint) scene; a changed one drops the active set."""
        self._scene_watch.reset(getattr(self.env.unwrapped, "scene", None))
        self.scene = scene = planning_scene(self.env.unwrapped)  # any env exposing a Scene
        if scene is not self.sets.scene:
            self.sets.set_scene(scene)
            self.sets.reset()

    # ------------------------------------------------------------------ filter
    def filter(self, proposed: ArrayLike, output: ArrayLike | None = None
               ) -> tuple[FloatArray, dict[str, Any]]:
        """Certify ``proposed`` for the current history; returns ``(applied, record)``.

        ``output`` (default: the last one seen) replaces the current output ``y_t``. The
        record is ``info["safety_filter"]``: ``proposed``, ``applied``, ``intervened``,
        ``correction``, ``status``, ``fallback``, ``active_set``, ``safe_set_h`` (all
        deterministic; times: :attr:`timing`). ``status`` is ``"certified"``, a QP status
        (``"solved"``: verified), ``"recovery"``, ``"invalid_output"``, ``"invalid_action"``,
        ``"solver_error"``, ``"uncertified"``, ``"no_safe_set"`` or ``"disabled"``.
        """
        t0 = time.perf_counter()
        u_p = np.asarray(proposed, dtype=np.float64).ravel()
        if u_p.shape != (self.n_u,):
            raise SafetyFilterError(f"proposed action must be {self.n_u} numbers, got {proposed!r}")
        y = None if output is None else np.asarray(output, dtype=np.float64).ravel()
        if y is not None and y.shape != (self.n_y,):
            raise SafetyFilterError(f"output must have {self.n_y} entries, got shape {y.shape}")
        if y is not None and not all_finite(y):
            if not self.filter_enabled:
                return u_p, self._record(u_p, u_p, u_p, "disabled", 0.0, None, t0)
            self.stats["invalid_outputs"] += 1
            stop = self.stop_input.copy()
            return stop, self._record(u_p, stop, stop, "invalid_output", 0.0, "stop", t0)
        if y is not None and self._episode.y is None:
            self._reset_history(y)
        elif y is not None:
            self._episode.replace_output(y)
        if self._episode.y is None:
            raise SafetyFilterError("no output yet: call reset() or pass output=")
        if not self.filter_enabled:
            return u_p, self._record(u_p, u_p, u_p, "disabled", 0.0, None, t0)
        finite = all_finite(u_p)
        if not finite:
            self.stats["invalid_actions"] += 1
        u_in = (into_input_set(u_p, self.stop_input, self._Fu, self._fu_slack,
                               zero_stop=self._zero_stop) if finite else self.stop_input.copy())
        try:
            applied, status, solve_time, fallback, corr = self._project(u_in)
        except Exception:  # noqa: BLE001 - never crash the episode: a counted stop input
            self.stats["internal_errors"] += 1
            self.filter_qp.reset_warm_start()
            applied, status, solve_time, fallback, corr = (
                self.stop_input.copy(), "internal_error", 0.0, "stop", None)
        status = status if finite else "invalid_action"
        return applied, self._record(u_p, u_in, applied, status, solve_time, fallback, t0, corr)

    def _record(self, u_p: FloatArray, u_in: FloatArray, applied: FloatArray, status: str,
                solve_time: float, fallback: str | None, t0: float,
                corr: float | None = None) -> dict[str, Any]:
        """``info["safety_filter"]``, counted unless disabled (``corr``: ``||applied - u_in||``)."""
        if corr is None:  # else the caller formed it
            du = applied - u_in
            corr = math.sqrt(du.dot(du))
        intervened = fallback is not None or corr > 0.0
        ft, enabled = time.perf_counter() - t0, status != "disabled"
        if enabled:
            st, es = self.stats, self.episode_stats
            st["steps"] += 1
            st["interventions"] += intervened  # a bool: int + bool is an int
            es["steps"] += 1
            es["interventions"] += intervened
            es["fallbacks"] += fallback is not None
            es["correction_sum"] += corr
            es["filter_time_sum"] += ft
            self.timing.record(ft, solve_time)
        return {"proposed": u_p.copy(), "applied": applied.copy(), "intervened": intervened,
                "correction": corr, "status": status, "fallback": fallback,
                "active_set": self.sets.set_id,
                "safe_set_h": None if self.sets.h is None or not enabled else self.sets.h.copy()}

    # ------------------------------------------------------------------ accessors
    @property
    def initial_trajectory(self) -> FloatArray:
        """A copy of ``theta = [u_ini; y_ini]``, the last ``T_ini`` inputs and outputs."""
        return self._episode.theta.copy()

    @property
    def active_safe_set(self) -> Polytope | None:
        """The active safe set ``{y_pos : F y_pos <= h}`` (``None`` before the first step)."""
        return self.sets.polytope

    @property
    def planned_outputs(self) -> FloatArray | None:
        """Predicted positions ``y_{1..N}`` of the last certified plan."""
        y = self._episode.plan_y
        return None if y is None else y.copy()


def wrap_filter(**kwargs: Any) -> Any:
    """``gym.make_vec(..., wrappers=[wrap_filter(N=10)])`` helper: a picklable wrapper factory."""
    return _FilterFactory(kwargs)


class _FilterFactory:
    def __init__(self, kwargs: dict[str, Any]) -> None:
        self.kwargs = kwargs

    def __call__(self, env: gym.Env[Any, Any]) -> SafetyFilter:
        return SafetyFilter(env, **self.kwargs)

