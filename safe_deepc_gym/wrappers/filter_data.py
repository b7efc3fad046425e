"""The shield's data: collection, the behavioural model, the noise level and the margin.

:class:`FilterData` is the part of :class:`~safe_deepc_gym.wrappers.safety_filter.SafetyFilter`
that turns the env (or the user's data) into the fitted model and the data-driven choices
(``docs/filter.md``, "Robustness"):

1. the data: ``T_data`` uniform samples through ``env.unwrapped`` (the quadcopter under its
   hold), more when the model's checks reject them (:func:`~safe_deepc_gym.wrappers.filter_env.
   collect_and_fit`), or the user's ``data``;
2. the model (:func:`~safe_deepc_gym.control.filter_qp.filter_model`);
3. the noise level ``sigma`` from a held-out recording
   (:func:`~safe_deepc_gym.wrappers.filter_margin.noise_from_data`; the user's data are
   cross-validated when no recording gives a window). Noisy data at the default length are
   replaced by ``T_DATA_NOISY`` samples;
4. the margin ``1 mm + 5 sigma`` (unless given) and, by default, one terminal step on noisy data
   (two on exact data).

The outcome is ``SafetyFilter.autoconf`` (``T_data``, ``noise_std_m``, ``margin_m``,
``n_terminal``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.filter_qp import SafetyFilterError, filter_model
from safe_deepc_gym.data.collect import collect_data
from safe_deepc_gym.data.iodata import CollectionError, IOData
from safe_deepc_gym.wrappers.filter_env import (
    OutputFn,
    collect_and_fit,
    collection_settings,
    default_data_length,
    hold_settings,
)
from safe_deepc_gym.wrappers.filter_margin import (
    NOISE_FLOOR,
    VAL_SEED,
    data_margin,
    noise_from_data,
    noise_from_folds,
)

__all__ = ["FilterData"]


class FilterData:
    """Data, model and data-driven margin of the safety filter (mixin of the SafetyFilter)."""

    env: gym.Env[Any, Any]
    n_u: int
    n_y: int
    T_ini: int
    N: int
    T_data: int
    n_terminal: int
    data_seed: int
    output_indices: tuple[int, ...]
    output_fn: OutputFn | None
    model_order: str | int | None
    robust: bool | None
    lambda_sigma: float
    check_data: bool
    _auto_T: bool  # noqa: N815
    data: IOData
    model: BehavioralModel
    aff: AffineDeePC
    robust_model: bool
    collection: str  # "uniform" or "hold" (:meth:`_collect`)
    scene: Any  # the planning scene (set by the filter before the data are fitted)

    def _fit_data(self, base: Any, data: IOData | None, margin: float | None,
                  n_terminal_auto: bool) -> None:
        """Collect (or take) the data, fit the model, estimate the noise, set the margin.

        The noise level comes from the data (:func:`~safe_deepc_gym.wrappers.filter_margin.
        noise_from_data`); noisy data collected at the exact default length are replaced by
        ``T_DATA_NOISY`` samples when ``T_data`` was not given.
        """
        settings = collection_settings(base, self.output_fn)
        self.collection = "uniform" if data is None else "given"
        if data is None:
            data, settings = self._collect(base, settings)
        else:
            self._fit(data)
        sigma, held_out = self._noise(base, data, settings, None)
        if self._auto_T and sigma > NOISE_FLOOR:
            T_noisy = default_data_length(1.0, self.n_u, data.n_y, self.T_ini + self.N)  # noqa: N806
            if T_noisy > self.T_data:
                self.T_data = T_noisy
                data, settings = self._collect(base, settings)
                sigma, _ = self._noise(base, data, settings, held_out)
        self.noise_estimate = sigma
        if margin is None:
            if not np.isfinite(sigma):
                raise SafetyFilterError(
                    f"the data (T = {data.T}, experiments {data.lengths}) are too short to "
                    f"estimate the noise for T_ini = {self.T_ini}, N = {self.N}; give "
                    "margin=... (m) or more data (T_data=...)")
            margin = data_margin(sigma)
            room = 0.5 * float(np.min(np.ptp(self.scene.workspace.vertices(), axis=0)))
            if margin >= room:
                raise SafetyFilterError(
                    f"the data-driven predictor does not fit this env's data: its held-out "
                    f"error ({sigma:.3g} m per axis, T = {data.T}) gives a margin of "
                    f"{margin:.3g} m, more than half the workspace ({room:.3g} m); give "
                    "margin=... (m) and more data (T_data=...), or shield an input the "
                    "predictor fits (e.g. behind an inner attitude/velocity loop)")
        self.margin = float(margin)
        if n_terminal_auto and sigma > NOISE_FLOOR:
            # noisy data: the two-step equilibrium is often infeasible for the data-driven
            # predictor (docs/filter.md); one terminal step
            self.n_terminal = 1
        #: what the data chose: length, noise level (per axis, m), margin (m)
        self.autoconf: dict[str, Any] = {
            "T_data": int(data.T), "noise_std_m": float(sigma), "margin_m": self.margin,
            "n_terminal": self.n_terminal, "collection": self.collection}

    def _collect(self, base: Any, settings: dict[str, Any]
                 ) -> tuple[IOData, dict[str, Any]]:
        """``T_data`` samples fitted; under a hold when the uniform excitation ends too often.

        A :class:`~safe_deepc_gym.data.CollectionError` of the uniform inputs (the robot leaves
        the free space more than ``max_restarts`` times) is retried under
        :func:`~safe_deepc_gym.wrappers.filter_env.hold_settings`; ``self.collection`` says
        which one the data came from. Returns the data and the settings used.
        """
        try:
            data, _ = collect_and_fit(base, self.T_data, self.data_seed, self._fit, **settings)
            return data, settings
        except CollectionError:
            held = hold_settings(base, self.output_fn)
            if held is None or "pre_controller" in settings:
                raise
        data, _ = collect_and_fit(base, self.T_data, self.data_seed, self._fit, **held)
        self.collection = "hold"
        return data, held

    def _noise(self, base: Any, data: IOData, settings: dict[str, Any],
               held_out: IOData | None) -> tuple[float, IOData | None]:
        """Noise level of the fitted model: on a held-out recording, else cross-validated.

        The recording is made through ``env.unwrapped`` like the data, else through the
        wrapper stack (an ``output_fn`` that reads a wrapper's info); when neither gives a
        window, the data are cross-validated on themselves (``inf``: too short).
        """
        if held_out is None:
            T_val = default_data_length(0.0, self.n_u, data.n_y, self.T_ini + self.N)  # noqa: N806
            sigma, held_out = self._held_out_noise(base, T_val, settings)
        else:
            sigma = noise_from_data(self.aff, held_out, self.T_ini, self.N, self.output_indices)
        if held_out is not None and np.isfinite(sigma):
            return sigma, held_out
        return noise_from_folds(data, self.T_ini, self.N, self.output_indices,
                                rank=int(self.model.rank), robust=bool(self.robust_model),
                                lambda_sigma=self.lambda_sigma), None

    def _fit(self, data: IOData) -> None:
        """Behavioural model of ``data`` (a ``DataError`` asks :func:`collect_and_fit` for more)."""
        if not isinstance(data, IOData):
            raise SafetyFilterError(f"data must be an IOData, got {type(data).__name__}")
        if data.n_u != self.n_u:
            raise SafetyFilterError(f"data have n_u={data.n_u}, the env's U has {self.n_u}")
        self.data, self.n_y = data, data.n_y
        self.model, self.aff, self.robust_model = filter_model(
            data, self.T_ini, self.N, model_order=self.model_order, robust=self.robust,
            lambda_sigma=self.lambda_sigma, output_indices=self.output_indices,
            check=self.check_data)

    def _held_out_noise(self, base: Any, T_val: int, settings: dict[str, Any]  # noqa: N803
                ) -> tuple[float, IOData | None]:
        """Noise level on a held-out recording through ``base``, else the wrapper stack.

        ``(inf, None)`` when neither source gives a recording with a window.
        """
        for src in (base, self.env):
            try:
                rec = collect_data(src, T_val, signal="uniform",
                                   seed=self.data_seed + VAL_SEED, **settings)
            except Exception:  # noqa: BLE001, S112 - the next source, then cross-validation
                continue
            sigma = noise_from_data(self.aff, rec, self.T_ini, self.N, self.output_indices)
            if np.isfinite(sigma):
                return sigma, rec
        return float("inf"), None
