"""``DeePCTracker.from_env``: collect data safely, plan the safe sets, configure from the data.

:func:`tracker_from_env` is the one-line path (``DeePCTracker.from_env(env, seed=0)``):

1. **read the env** (:func:`read_env`, the only function that reads it): scene, true input set
   ``U``, the position outputs, the equilibrium input (hover thrust for the quadcopter) and the
   slope of the map from actions to plant inputs (the quadcopter's ``thrust_from_action``);
2. **the profile** (:func:`env_profile`): the env id's entry of
   :data:`~safe_deepc_gym.envs.profiles.DEMO_SETTINGS` (horizons, set shape, planning margin,
   weights), a generic one for other envs;
3. **plan** (:func:`plan_env_sets`): Algorithms 1-3 with the profile's shape and margin;
4. **collect** (:func:`collect_env_data`): persistently exciting inputs inside ``U`` under a
   stabilising position hold (at :func:`~safe_deepc_gym.scenes.roomiest_point` for ground
   robots, around the start for the quadcopter), so the data never leave the free space;
5. **configure from the data** (:mod:`~safe_deepc_gym.control.validation`): ``lambda_g``,
   ``lambda_sigma`` and the rank by held-out prediction error, ``output_margin`` from a high
   quantile of that error (at least :data:`MIN_OUTPUT_MARGIN`), the data length doubled while
   the margin is large for the sets.

The chosen values are the tracker's ``autoconf`` attribute (a dict, see
:meth:`~safe_deepc_gym.control.validation.ValidationResult.summary`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.env_plan import plan_env_sets
from safe_deepc_gym.control.moving import ObstacleForecast, forecast_from_moving
from safe_deepc_gym.control.validation import (
    ValidationResult,
    candidate_grid,
    choose_data_length,
    select_by_validation,
)
from safe_deepc_gym.control.weights import affine_slope, plant_weight_in_actions
from safe_deepc_gym.data import IOData, collect_data
from safe_deepc_gym.data.hold import hold_position, quad_hold_position
from safe_deepc_gym.envs.profiles import DEMO_SETTINGS
from safe_deepc_gym.envs.protocol import planning_scene
from safe_deepc_gym.geometry import chebyshev_ball
from safe_deepc_gym.planning import SafeSetPlan
from safe_deepc_gym.scenes import roomiest_point

__all__ = [
    "GENERIC_PROFILE",
    "MIN_OUTPUT_MARGIN",
    "EnvView",
    "collect_env_data",
    "env_profile",
    "plan_env_sets",
    "position_hold",
    "read_env",
    "tracker_from_data",
    "tracker_from_env",
]

#: Floor of the data-driven ``output_margin`` (m): exact data validate a margin of ~1e-9 m, and
#: a QP solution on a facet of a set planned at exactly ``d_min`` would then come within the
#: solver's tolerance of ``d_min`` (the shield's margin has the same 1 mm floor).
MIN_OUTPUT_MARGIN = 1e-3

#: Profile of an env without an entry in ``DEMO_SETTINGS`` (ROPT, box sets, Remark 5.2 terms).
GENERIC_PROFILE: dict[str, Any] = dict(
    T=200, T_ini=10, N=10, robust=True, max_steps=1000, set_shape="box",
    tracker=dict(Q=30.0, R=0.5, lambda_g=0.1, lambda_sigma=1e4, solver="daqp"),
)


@dataclass(frozen=True)
class EnvView:
    """What the tracker needs of an env (read once by :func:`read_env`)."""

    env_id: str | None
    scene: Any
    input_set: Any
    output_indices: tuple[int, ...]
    equilibrium_input: FloatArray | None
    quadcopter: bool
    forecast: ObstacleForecast | None = None  # moving obstacles (control.moving)
    #: plant input per action unit, per input (``thrust_from_action``'s slope); None: 1
    input_scale: FloatArray | None = None


def read_env(env: Any) -> EnvView:
    """Read the scene, ``U``, position outputs and equilibrium input of ``env``.

    A wrapper's own ``input_set`` (e.g. a velocity loop) wins over the base env's.
    """
    base = env.unwrapped
    spec = getattr(env, "spec", None) or getattr(base, "spec", None)
    input_set = getattr(env, "input_set", None)
    if input_set is None:
        input_set = base.input_set
    own_u = input_set is not base.input_set
    hover = None if own_u else getattr(base, "hover_thrust_n", None)
    eq = None if own_u else getattr(base, "equilibrium_input", None)
    if eq is None and hover is not None:
        eq = np.full(np.asarray(input_set.A).shape[1], float(hover))
    mo = getattr(base, "moving_obstacles", None)
    to_plant = None if own_u else getattr(base, "thrust_from_action", None)
    return EnvView(
        env_id=None if spec is None else str(spec.id), scene=planning_scene(base),
        input_set=input_set,
        output_indices=tuple(int(i) for i in base.output_indices),
        equilibrium_input=None if eq is None else np.asarray(eq, dtype=np.float64),
        quadcopter=hover is not None and hasattr(base, "robot"),
        forecast=forecast_from_moving(mo, base.scene.d_min) if mo else None,
        input_scale=None if to_plant is None else affine_slope(to_plant, input_set.A.shape[1]),
    )


def env_profile(view: EnvView) -> dict[str, Any]:
    """The profile of the env id (``DEMO_SETTINGS``), :data:`GENERIC_PROFILE` otherwise."""
    return DEMO_SETTINGS.get(view.env_id or "", GENERIC_PROFILE)


def collect_env_data(env: Any, profile: dict[str, Any], *, seed: int = 0,
                     T: int | None = None) -> IOData:  # noqa: N803
    """Persistently exciting data inside ``U`` under a stabilising hold (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
    profile : dict
        ``T``, ``dither``, ``hold_gain``, ``velocity_loop`` (a wrapper that stabilises the
        robot itself: no hold).
    seed : int
    T : int, optional
        Data length (default ``profile["T"]``).
    """
    view = read_env(env)
    n = int(profile["T"] if T is None else T)
    if profile.get("velocity_loop"):
        return collect_data(env, n, seed=seed, input_set=view.input_set)
    if view.quadcopter:
        anchor = np.asarray(view.scene.start, dtype=np.float64)
        hold = quad_hold_position(env, anchor, gain=profile.get("hold_gain", 1.0))
    else:
        anchor, hold = position_hold(view.scene, view.output_indices)
    return collect_data(env, n, seed=seed, pre_controller=hold,
                        dither=profile.get("dither", 1.0), reset_options={"start": anchor})


def position_hold(scene: Any, output_indices: Sequence[int]
                  ) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """The ground robots' data-collection hold: the roomiest free point and the pull back to it.

    Used by :func:`collect_env_data` and by the shield's second-choice collection
    (:func:`~safe_deepc_gym.wrappers.filter_env.hold_settings`).
    """
    anchor = roomiest_point(scene)
    return anchor, hold_position(anchor, tuple(int(i) for i in output_indices))


def _replan(view: EnvView, prof: dict[str, Any], plan: SafeSetPlan, margin: float, seed: int,
            set_shape: str | None, report: dict[str, Any]) -> SafeSetPlan:
    """Plan again for ``d_min + plan_margin + margin``; the first plan if that fails.

    The validated error then keeps the true position clear of ``d_min`` also where the
    tracker's tightening is capped (0.45 of a set's radius); a failure is reported.
    """
    base = float(prof.get("plan_margin", 0.0))
    report["plan_margin_m"] = base
    if margin <= 1e-6:
        return plan
    try:
        new = plan_env_sets(view.scene, {**prof, "plan_margin": base + margin}, seed=seed,
                            set_shape=set_shape)
    except Exception as e:  # noqa: BLE001 - any planning failure keeps the first plan
        report["replan_failed"] = f"{type(e).__name__}: {e}"[:200]
        return plan
    report["plan_margin_m"] = round(base + margin, 5)
    return new


def _set_size(plan: SafeSetPlan) -> float:
    """Median Chebyshev radius of the planned sets (m)."""
    radii = []
    for s in plan.sets:
        ball = chebyshev_ball(np.asarray(s.A), np.asarray(s.b))
        if ball is not None:
            radii.append(float(ball[1]))
    return float(np.median(radii)) if radii else float("inf")


def _tracker_kwargs(view: EnvView, profile: dict[str, Any], n_u: int,
                    overrides: dict[str, Any]) -> dict[str, Any]:
    """The profile's tracker options (its ``R`` put in action units), ``overrides``, ``u_ref``."""
    tkw: dict[str, Any] = dict(profile.get("tracker", {}))
    if "R" in tkw:
        tkw["R"] = plant_weight_in_actions(tkw["R"], view.input_scale)
    tkw.update(overrides)
    if view.equilibrium_input is not None and view.equilibrium_input.shape == (n_u,):
        tkw.setdefault("u_ref", view.equilibrium_input)
        tkw.setdefault("stop_input", view.equilibrium_input)
    if "n_x" in profile:
        tkw.setdefault("n_x", profile["n_x"])
        tkw.setdefault("check_data", False)
    return tkw


def tracker_from_env(env: Any, tracker_cls: type, *, seed: int = 0,
                     profile: dict[str, Any] | None = None,
                     set_shape: str | None = None, T: int | None = None,  # noqa: N803
                     autoconf: bool = True, T_max: int = 4000,  # noqa: N803
                     quantile: float = 0.95, **overrides: Any) -> Any:
    """A :class:`~safe_deepc_gym.control.DeePCTracker` for ``env`` (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        Exposes ``unwrapped.scene``, ``unwrapped.input_set``, ``unwrapped.output_indices``
        (and ``hover_thrust_n`` / ``equilibrium_input`` where the stop input is not 0).
    tracker_cls : type
        :class:`~safe_deepc_gym.control.DeePCTracker` (passed in: this module sits below the
        tracker, ``DeePCTracker.from_env`` passes itself).
    seed : int
        Seeds the data collection and the planner.
    profile : dict, optional
        Overrides the env id's profile (:func:`env_profile`).
    set_shape : str, optional
        Overrides the profile's set shape.
    T : int, optional
        First data length (default the profile's; doubled while the margin is large).
    autoconf : bool
        Choose ``lambda_g``, ``lambda_sigma``, ``rank``, ``output_margin`` and ``T`` from the
        data (default). False: the profile's values, ``T`` fixed.
    T_max : int
        Cap of the automatic data length.
    quantile : float
        Quantile of the held-out prediction error used as ``output_margin``.
    **overrides
        :class:`~safe_deepc_gym.control.TrackerConfig` fields (``T_ini``, ``N``, ``robust``
        included); an override given here is never replaced by a data-driven choice.

    Returns
    -------
    DeePCTracker
        With ``tracker.autoconf`` (dict: the chosen values, ``T_history``) and
        ``tracker.plan`` (the :class:`~safe_deepc_gym.planning.SafeSetPlan`).
    """
    view = read_env(env)
    prof = env_profile(view) if profile is None else profile
    T_ini = int(overrides.pop("T_ini", prof["T_ini"]))  # noqa: N806
    N = int(overrides.pop("N", prof["N"]))  # noqa: N806
    robust = bool(overrides.pop("robust", prof["robust"]))
    plan = plan_env_sets(view.scene, prof, seed=seed, set_shape=set_shape)
    T0 = int(prof["T"] if T is None else T)  # noqa: N806
    n_u = int(np.asarray(view.input_set.A).shape[1])
    tkw = _tracker_kwargs(view, prof, n_u, overrides)
    report: dict[str, Any] = {"autoconf": bool(autoconf)}
    if autoconf:
        validate = _validator(view, tkw, overrides, T_ini, N, robust, n_u, quantile)
        data, res = choose_data_length(
            lambda n: collect_env_data(env, prof, seed=seed, T=n), T0, validate,
            size=_set_size(plan), T_max=T_max if T is None else T0)
        _apply(res, tkw, overrides, report)
        plan = _replan(view, prof, plan, res.margin, seed, set_shape, report)
    else:
        data = collect_env_data(env, prof, seed=seed, T=T0)
        report["T"] = data.T
    return _build(tracker_cls, view, data, plan, T_ini, N, robust, tkw, report)


def _build(tracker_cls: type, view: EnvView, data: IOData, plan: Any, T_ini: int,  # noqa: N803
           N: int, robust: bool, tkw: dict[str, Any], report: dict[str, Any]) -> Any:  # noqa: N803
    report["output_margin_m"] = float(tkw.get("output_margin", 0.0))
    if view.forecast is not None:  # the env's moving obstacles: plans wait or evade
        tkw.setdefault("obstacle_forecast", view.forecast)
    tracker = tracker_cls(data, plan, T_ini=T_ini, N=N, robust=robust,
                           input_set=view.input_set, output_indices=list(view.output_indices),
                           **tkw)
    setattr(tracker, "autoconf", report)  # noqa: B010 - an attribute of this path only
    setattr(tracker, "plan", plan)  # noqa: B010
    return tracker


def tracker_from_data(env: Any, tracker_cls: type, data: IOData, plan: Any,
                      profile: dict[str, Any], *,
                      autoconf: bool = True, quantile: float = 0.95,
                      **overrides: Any) -> Any:
    """The tracker of :func:`tracker_from_env` for given data and plan (no data-length search).

    ``lambda_g``, ``lambda_sigma``, ``rank`` and ``output_margin`` are validated on ``data``
    (``autoconf``) unless given in ``overrides``.
    """
    view = read_env(env)
    T_ini = int(overrides.pop("T_ini", profile["T_ini"]))  # noqa: N806
    N = int(overrides.pop("N", profile["N"]))  # noqa: N806
    robust = bool(overrides.pop("robust", profile["robust"]))
    n_u = int(np.asarray(view.input_set.A).shape[1])
    tkw = _tracker_kwargs(view, profile, n_u, overrides)
    report: dict[str, Any] = {"autoconf": bool(autoconf), "T": data.T}
    if autoconf:
        validate = _validator(view, tkw, overrides, T_ini, N, robust, n_u, quantile)
        res = validate(data)
        res.T, res.T_history = data.T, [{"T": data.T, "margin_m": round(res.margin, 5)}]
        _apply(res, tkw, overrides, report)
    return _build(tracker_cls, view, data, plan, T_ini, N, robust, tkw, report)


def _apply(res: ValidationResult, tkw: dict[str, Any], overrides: dict[str, Any],
           report: dict[str, Any]) -> None:
    chosen = {"lambda_g": res.best.lambda_g, "lambda_sigma": res.best.lambda_sigma,
              "rank": res.best.rank, "output_margin": max(res.margin, MIN_OUTPUT_MARGIN)}
    for k, v in chosen.items():
        if k not in overrides:
            tkw[k] = v
    report.update(res.summary())


def _validator(view: EnvView, tkw: dict[str, Any], overrides: dict[str, Any], T_ini: int,  # noqa: N803
               N: int, robust: bool, n_u: int,  # noqa: N803
               quantile: float) -> Callable[[IOData], ValidationResult]:
    """``data -> ValidationResult`` over the grid of :func:`candidate_grid` (overrides kept)."""
    predictor = str(tkw.get("predictor", "deepc"))
    lam_g = tkw.get("lambda_g")
    lam_g = (1e-3 if robust else 0.0) if lam_g is None else float(lam_g)
    lam_s = float(tkw.get("lambda_sigma", 1e4))
    stages = candidate_grid(lam_g, lam_s, robust=robust, predictor=predictor, n_u=n_u,
                            n_y=len(view.output_indices), T_ini=T_ini, N=N)
    # an override is never replaced: its stage is dropped (the rank stage pinned)
    if "rank" in overrides:
        stages[0] = [dataclasses.replace(stages[0][0], rank=overrides["rank"])]
    stages = [st for st in stages if not (
        ("lambda_g" in overrides and not np.isnan(st[0].lambda_g) and st[0].rank == -1)
        or ("lambda_sigma" in overrides and np.isnan(st[0].lambda_g)))]

    def validate(d: IOData) -> ValidationResult:
        return select_by_validation(
            d, T_ini, N, view.output_indices, stages, robust=robust, predictor=predictor,
            relative_outputs=bool(tkw.get("relative_outputs", False)), quantile=quantile,
            score_all=True)

    return validate
