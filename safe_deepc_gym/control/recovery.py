"""What the safe-set tracker does when a step cannot be the QP's input: never fail the user.

:class:`TrackerRecovery` is the part of :class:`~safe_deepc_gym.control.DeePCTracker` that
handles the steps without a certified solution and the stalls: a NaN/inf output (status
``"invalid_output"``: the stop input, the output not pushed into the initial trajectory), an
exception of the step outside the solver (``"internal_error"``: the counted fallback chain of
:mod:`~safe_deepc_gym.control.fallback`), a logged warning once per episode, and the
resolution of a stall (:mod:`~safe_deepc_gym.control.stall`: the model rebuilt at the data's
rank gap or one rank lower, ROPT only). The solver's own failures (bad status, exception,
rejected solution) are handled in the tracker's step.

``DeePCTracker.stats`` counters kept here (besides ``steps, solved, fallback_shifted,
fallback_stop, switches, outside``): ``invalid_output``, ``solver_errors``, ``rejected``,
``internal_errors`` (the statuses of :mod:`~safe_deepc_gym.control.diagnostics`) and
``stalls``, ``stall_rank_cuts``, ``stalls_unresolved`` (:mod:`~safe_deepc_gym.control.stall`).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.config import TrackerConfig
from safe_deepc_gym.control.diagnostics import StepDiagnostics, ini_residual
from safe_deepc_gym.control.fallback import FallbackChain
from safe_deepc_gym.control.history import IOHistory
from safe_deepc_gym.control.stall import StallMonitor, stall_rank
from safe_deepc_gym.control.switching import SetSwitcher
from safe_deepc_gym.data.iodata import IOData

__all__ = ["TrackerRecovery"]

_log = logging.getLogger(__name__)


class TrackerRecovery:
    """Failure and stall handling of the tracker (module docstring); a base of the tracker."""

    config: TrackerConfig
    data: IOData
    history: IOHistory
    switcher: SetSwitcher
    fallback: FallbackChain
    stats: dict[str, int]
    stop_input: FloatArray
    model: Any
    aff: Any
    stall: StallMonitor
    rank: int | None
    _qp: Any
    _qp_set: int
    _t: int
    _warned: bool
    _stall_warned: bool

    _per_set: list[Any]

    def _build(self, data: IOData) -> None:  # pragma: no cover - the tracker's
        raise NotImplementedError

    def update_data(self, data: IOData) -> None:
        """Replace the offline data and rebuild the model and the QP (history is kept)."""
        self.data = data
        self._build(data)

    def _refresh(self) -> None:
        """The online data refresh: the episode so far appended to the data, model rebuilt."""
        exp = self.history.online_experiment(self.config.T_ini + self.config.N + 1)
        if exp is not None:
            self._build(self.data.append_experiment(*exp))
            self._qp_set = 0
            self._qp.update(C=self._per_set[0].C)

    def _residuals(self, theta: FloatArray, x: FloatArray | None
                   ) -> tuple[float, float, tuple[FloatArray, FloatArray] | None]:
        """``(||sigma||, OPT's y_ini residual, its lazy source)`` of a step.

        ``||sigma||`` only with ``detailed_diagnostics`` (NaN otherwise); OPT's residual
        (:func:`~safe_deepc_gym.control.diagnostics.ini_residual`) now with
        ``detailed_diagnostics``, otherwise its source ``(ini_residual_map, theta)`` for the
        record to form it when read (ROPT: 0).
        """
        c, aff = self.config, self.aff
        sigma_norm = float("nan")
        if c.robust:
            if x is not None and c.detailed_diagnostics:
                sigma = aff.recover(theta, x[: aff.n_omega])["sigma"]
                sigma_norm = float(np.linalg.norm(sigma)) if sigma is not None else sigma_norm
            return sigma_norm, 0.0, None
        if c.detailed_diagnostics:
            return sigma_norm, ini_residual(aff.ini_residual_map, theta), None
        return sigma_norm, 0.0, (aff.ini_residual_map, theta)

    def _maybe_refresh(self) -> None:
        """The online data refresh when due; a failed one keeps the model (and warns)."""
        c, h = self.config, self.history
        if (c.refresh_every and self._t > 0 and self._t % c.refresh_every == 0
                and len(h.online_u) >= c.T_ini + c.N + 1):
            try:
                self._refresh()
            except Exception as e:  # the next refresh retries
                self._warn(f"the online data refresh failed ({e!r}); keeping the model")

    def _warn(self, message: str) -> None:
        """A logged warning once per episode (the steps are counted in ``stats``)."""
        if not self._warned:
            _log.warning("DeePCTracker: %s", message)
            self._warned = True

    def _reset_solver(self) -> None:
        try:
            self._qp.reset_warm_start()
        except Exception:  # a broken solver object fails again at solve: counted there
            self._qp_set = -1

    def _invalid_output(self, y: FloatArray) -> tuple[FloatArray, StepDiagnostics]:
        """NaN/inf output: the stop input; the window repeats its last valid output."""
        h = self.history
        if h.y is not None:
            h.push(self.stop_input if h.pending is None else h.pending, h.y[-1].copy())
            h.pending = None
        self.fallback.reset()  # the certified plan no longer matches what is applied
        self.stats["steps"] += 1
        self.stats["invalid_output"] += 1
        self._warn(f"invalid output {y.tolist()} at step {self._t} (NaN or inf); applying "
                   "the stop input")
        return self._record(self.stop_input.copy(), "invalid_output", "stop")

    def _fallback_step(self, y: FloatArray, status: str,
                       error: str) -> tuple[FloatArray, StepDiagnostics]:
        """A step that raised outside the solver: the counted fallback chain."""
        self.stats["internal_errors"] += 1
        self._reset_solver()
        action, kind = self.fallback.next()
        self.stats[f"fallback_{kind}"] += 1
        self._warn(f"step {self._t} raised {error}; applying the {kind} fallback input")
        return self._record(action, status, kind, error)

    def _record(self, action: FloatArray, status: str, fallback: str,
                error: str | None = None) -> tuple[FloatArray, StepDiagnostics]:
        nan = float("nan")
        return action, StepDiagnostics(
            t=self._t, active_set=int(self.switcher.active or 0), switched=False,
            outside_set=False, status=status, fallback=fallback, action=action.copy(),
            betas=None, solve_time=0.0, setup_time=0.0, total_time=0.0, objective=nan,
            primal_residual=nan, iterations=0, error=error,
        )

    def _resolve_stall(self) -> None:
        """Count the stall, warn once per episode, rebuild at a lower rank if allowed.

        The rank goes to the data's clear gap (:func:`rank_gap`) if there is one below the
        model's rank, else one below the model's rank (the least excited data direction), not
        under ``n_u (T_ini + N)`` (:func:`~safe_deepc_gym.control.stall.stall_rank`); ROPT
        only (OPT's hard ``y_ini`` would be infeasible for a truncated model: reported only).
        """
        self.stats["stalls"] += 1
        m, c = self.model, self.config
        # OPT keeps y_ini hard: a truncated model would make it infeasible, so ROPT only
        r = stall_rank(m.singular_values, m.rank, m.n_u * (c.T_ini + c.N)) if c.robust else None
        cut = False
        if r is not None:
            saved = dict(self.__dict__)
            try:
                self.config = replace(c, rank=r)
                self.rank = r
                self._build(self.data)
                cut = True
            except Exception:  # keep the model as it was; the stall stays reported
                self.__dict__.update(saved)
        self.stats["stall_rank_cuts" if cut else "stalls_unresolved"] += 1
        if not self._stall_warned:
            _log.warning(
                f"DeePCTracker: no progress toward set {self.switcher.active}'s reference for "
                f"{self.stall.steps} solved steps (step {self._t}); "
                + (f"rebuilt the model at rank {r} (was {m.rank})" if cut
                   else "no resolution available (OPT, or the rank at its floor)"),
            )
            self._stall_warned = True
