"""The math of one safety-filter step: certificate, grown set, verified QP, fallback, recovery.

:class:`FilterProjection` is the part of :class:`~safe_deepc_gym.wrappers.safety_filter.
SafetyFilter` that maps a proposal (already in ``U``) and the episode's history to the applied
input (the order of the module docstring of ``safety_filter``). Every QP solution is verified
independently (:meth:`~safe_deepc_gym.control.filter_qp.FilterQP.certified_plan`) before it is
applied; a solver that raises is a counted fallback (``stats["solver_errors"]``); an output with
no safe set gets the recovery input (:mod:`~safe_deepc_gym.wrappers.filter_recovery`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_certificate import BrakingCertificate
from safe_deepc_gym.control.filter_qp import FilterQP
from safe_deepc_gym.wrappers.filter_episode import FilterEpisode
from safe_deepc_gym.wrappers.filter_recovery import band_recovery, recovery_input, room
from safe_deepc_gym.wrappers.filter_sets import FilterSets

__all__ = ["FilterProjection", "Projected", "position_index"]

#: :meth:`FilterProjection._project`'s ``(applied, status, solve time, fallback kind or None,
#: correction)``: the correction ``||applied - u_p||`` when the step computed it (0.0 for a
#: copy of the proposal), else None (the caller forms it).
Projected = tuple[FloatArray, str, float, str | None, float | None]


def position_index(indices: tuple[int, ...]) -> slice | NDArray[np.intp]:
    """``y[index]``: the position components of an output (a slice, a view, if contiguous)."""
    if indices and indices == tuple(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices, dtype=np.intp)


class FilterProjection:
    """Certify a proposal or solve the filter QP (mixin of the SafetyFilter)."""

    filter_qp: FilterQP
    certificate: BrakingCertificate
    sets: FilterSets
    _episode: FilterEpisode
    _pos_idx: slice | NDArray[np.intp]
    stats: dict[str, int]
    stop_input: FloatArray
    soft_margin_max: float
    primal_tol: float
    pass_tol: float
    scene: Any

    def _project(self, u_p: FloatArray) -> Projected:
        """Certify the proposal or solve the filter QP (:data:`Projected`).

        The grown set contains the remaining certified trajectory, so one QP per step in the
        common case; the active set is only tried when the grown one fails.
        """
        qp, cert, sets, ep = self.filter_qp, self.certificate, self.sets, self._episode
        th, p = ep.theta, ep.y[self._pos_idx]  # type: ignore[index]
        if sets.h is None:
            sets.start(p, u_p, soft=self.soft_margin_max > 0.0)
            if sets.h is None:  # in the margin band: regain clearance fastest
                return self._recover(th, p)
        if sets.in_band_set:
            if room(self.scene, p) < sets.margin - 1e-9:  # the recovery stops on the edge
                # still in the margin band: regain the full margin first, inside the band set
                out = self._recover_in_band(th, sets.h, sets.band_inner)  # type: ignore[arg-type]
                if out is not None:
                    return out
            else:  # the full margin regained: the agent must not drive back into the band
                sets.leave_band(p, u_p)
        base = None  # the candidate's values (formed at most once), tested in one or two sets
        if sets.h is not None and not cert.rejects(th, u_p, sets.h):
            base = cert.values(th, u_p)
            if cert.check_values(base, sets.h):
                return self._keep(None, cert.plan(th, u_p), u_p.copy(), "certified", 0.0)
        h_new = None
        if not sets.excludes(p):
            finite = False  # the box grower's one compiled call, if it is the grower
            if sets.box_grower:
                finite, h_new = sets.grow_tail(*ep.tail_rows(), p, u_p)
            if not finite:  # another grower, or a point not finite
                h_new = sets.grow(ep.tail(p), u_p)
        if h_new is not None and cert.check_values(
                cert.values(th, u_p) if base is None else base, h_new):
            return self._keep(h_new, cert.plan(th, u_p), u_p.copy(), "certified", 0.0)
        qp.prepare(th, u_p)
        solve_time, status = 0.0, "no_safe_set"
        for h in (h_new, sets.h):
            if h is None:
                continue
            s_max = sets.slack_max(h)
            try:
                sol = qp.solve(h, s_max)
            except Exception:  # noqa: BLE001 - a solver that raises is a counted fallback
                self.stats["solver_errors"] += 1
                status = "solver_error"
                qp.reset_warm_start()
                continue
            solve_time += sol.solve_time
            status = sol.status
            if sol.is_optimal(self.primal_tol):
                plan = qp.certified_plan(th, sol.x, h, s_max, self.primal_tol,
                                         finite=sol.kkt_certified)
                if plan is not None and sol.x is not None:
                    return self._solved(u_p, sol.x, plan, h, status, solve_time)
                self.stats["uncertified_solutions"] += 1  # "solved" but not a certified plan
                status = "uncertified"
            if h is h_new:
                self.stats["set_switch_rejected"] += 1
        self.stats["qp_failures"] += 1
        qp.reset_warm_start()
        u, kind = ep.fallback()
        self.stats[f"fallback_{kind}"] += 1
        return u, status, solve_time, kind, None

    def _recover(self, th: FloatArray, p: FloatArray) -> Projected:
        """The recovery input of an output with no safe set (counted; stop input if none)."""
        self.stats["recovery"] += 1
        guard = getattr(self, "moving_guard", None)  # moving obstacles: evade their motion
        u = (recovery_input(self.filter_qp, self.scene, th, p) if guard is None
             else guard.recovery_input(self.filter_qp, th, p))
        if u is None:
            self.stats["fallback_stop"] += 1
            return self.stop_input.copy(), "recovery", 0.0, "stop", None
        if guard is not None:
            self._episode.keep(*guard.plan(self.stop_input))
        return u, "recovery", 0.0, None, None

    def _recover_in_band(self, th: FloatArray, h: FloatArray, h_inner: FloatArray
                         ) -> Projected | None:
        """The certified band recovery plan's first input (None: no certified plan)."""
        xi = band_recovery(self.filter_qp, th, h, h_inner)
        if xi is None:
            return None
        if self.soft_margin_max > 0.0:
            xi = np.append(xi, 0.0)  # no soft margin: the plan stays in the band set itself
        plan = self.filter_qp.certified_plan(th, xi, h, self.sets.slack_max(h), self.primal_tol)
        if plan is None:
            self.stats["uncertified_solutions"] += 1
            return None
        self.stats["recovery"] += 1
        self._episode.keep(*plan)
        return plan[0][0].copy(), "recovery", 0.0, None, None

    def _solved(self, u_p: FloatArray, xi: FloatArray, plan: tuple[FloatArray, FloatArray],
                h: FloatArray, status: str, solve_time: float) -> Projected:
        """Apply the certified QP solution ``xi`` (its ``plan``) in ``h`` (or the proposal)."""
        u0 = plan[0][0]  # u_{0|t} of xi (FilterQP.first_input)
        du = u0 - u_p
        if self.filter_qp.slack(xi) > 1e-9:  # 0.0 without a slack variable
            self.stats["soft_margin_steps"] += 1
        corr = math.sqrt(du.dot(du))  # the record's ||applied - u_p|| when u0 is applied
        if corr <= self.pass_tol:
            return self._keep(h, plan, u_p.copy(), status, solve_time)
        return self._keep(h, plan, u0.copy(), status, solve_time, corr)

    def _keep(self, h: FloatArray | None, plan: tuple[FloatArray, FloatArray], u: FloatArray,
              status: str, solve_time: float, corr: float = 0.0) -> Projected:
        """Switch to ``h`` if it is new, keep the certified ``plan`` and count the outcome.

        ``corr``: ``||u - u_p||`` (0.0: ``u`` is a copy of the proposal ``u_p``).
        """
        if h is not None and h is not self.sets.h:
            self.sets.switch(h)
        self._episode.keep(*plan)
        self.stats["certified" if status == "certified" else "solved"] += 1
        return u, status, solve_time, None, corr
