"""DAQP, a dual active-set solver in C, through a persistent ``daqp.Model``, certified.

DAQP (Arnstroem, Bemporad and Axehill, IEEE TAC 2022) solves small dense strictly convex QPs
for embedded MPC. Like Goldfarb-Idnani (:mod:`~safe_deepc_gym.control.qp.active_set`) it
works in the dual: with ``H = R^T R`` the QP is a least-distance problem (the distance of
``R x + R^-T g`` to the origin), whose dual is a nonnegative least-squares problem in the
multipliers. A dual active-set iteration adds the most violated constraint and removes rows
whose multipliers would turn negative, updating an LDL^T factorisation of
``M_AA = C_A H^-1 C_A^T`` at each change of the working set instead of refactorising it.
A singular ``H`` (OPT on exact data has a flat direction) is regularised by proximal outer
iterations ``H + eps I`` around the previous iterate (setting ``eta_prox``), which converge to
a solution of the original QP.

:class:`DaqpDenseQP` sets the model up once; ``update`` passes the changed vectors (or ``H``,
``C``) at the next solve, and every solve warm-starts from the previous working set. DAQP's
answer is checked independently with the duality-gap KKT check of
:mod:`~safe_deepc_gym.control.qp.certified`; anything else goes to the counted ProxQP fallback.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import F64, FloatArray
from safe_deepc_gym.control.qp.base import QPError, QPSolution, _check_budget
from safe_deepc_gym.control.qp.certified import (
    BackendVerdict,
    BudgetExceeded,
    Certified,
    CertifiedDenseQP,
)

__all__ = ["DaqpDenseQP"]

#: Our names of the QP data -> DAQP's keywords of ``Model.update``.
_DAQP_NAMES = {"H": "H", "g": "f", "C": "A", "u": "bupper", "l": "blower"}
#: DAQP exit flags of a solve stopped by its limits (iterations, time).
_LIMIT_FLAGS = {-4: "max_iter", -7: "time_limit"}
#: DAQP's exit flag of a primal infeasible QP.
_INFEASIBLE = -1


class DaqpDenseQP(CertifiedDenseQP):
    """DAQP (dual active-set, C) through a persistent ``daqp.Model``, certified, ProxQP fallback.

    Same interface as :class:`~safe_deepc_gym.control.qp.proxqp.PersistentDenseQP`. Each
    result is checked independently of DAQP on the returned ``x`` and multipliers: primal
    violation ``<= primal_tol``, stationarity ``||H x + g + C^T z||_inf <= stat_tol max(1,
    ||g||_inf)`` and the duality gap (signs and complementarity of the multipliers). Anything
    else (a DAQP status other than optimal, a failed check, an exception) goes to a persistent
    ProxQP on the same data, counted in ``n_fallbacks``.

    Parameters
    ----------
    H, C, l, u, g
        As for :class:`PersistentDenseQP` (box form; ``+-INF`` for absent bounds).
    primal_tol : float
        DAQP's primal tolerance and the accepted violation of the check (default 1e-7).
    stat_tol : float
        Relative stationarity tolerance of the check (default 1e-7).
    iter_limit : int
        DAQP iteration limit (default 1000).
    time_limit : float, optional
        A per-solve time budget (s): DAQP's ``time_limit``. A solve stopped by it or by
        ``iter_limit`` then returns status ``"time_limit"`` / ``"max_iter"`` without the
        ProxQP fallback, and the fallback runs only while the budget lasts (counted in
        ``n_over_budget``): the caller applies its own fallback input. ``None`` (default): no
        budget, a stopped solve goes to the fallback.
    confirm_infeasible : bool
        Confirm an infeasible answer by DAQP itself instead of ProxQP: a warm-started one is
        solved again cold (``n_cold_confirmations``), and an infeasible cold answer is returned
        as status ``"primal_infeasible"`` (counted in ``n_verdicts``; tens of microseconds
        instead of a ProxQP solve). Default False: ProxQP confirms.
    daqp_settings : dict, optional
        Further DAQP settings (keys of ``daqp.Model().settings``). Default ``eta_prox =
        1e-9``: DAQP regularises a singular ``H`` (OPT on exact data) with proximal outer
        iterations, and this tolerance makes their result pass the stationarity check.
    **proxsuite_options
        Passed to the fallback :class:`PersistentDenseQP`.
    """

    solver_name = "daqp"

    def __init__(self, H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                 g: ArrayLike | None = None, *, primal_tol: float = 1e-7,
                 stat_tol: float = 1e-7, iter_limit: int = 1000,
                 time_limit: float | None = None, confirm_infeasible: bool = False,
                 daqp_settings: dict[str, float] | None = None,
                 **proxsuite_options: Any) -> None:
        try:
            import daqp
        except ImportError as e:  # pragma: no cover - daqp is a dependency
            raise QPError("daqp is not installed: pip install daqp") from e
        t0 = time.perf_counter()
        super().__init__(H, C, l, u, g, **proxsuite_options)
        for name, val in (("primal_tol", primal_tol), ("stat_tol", stat_tol)):
            if not (np.isfinite(val) and val > 0):
                raise QPError(f"{name} must be a positive number, got {val}")
        if int(iter_limit) < 1:
            raise QPError(f"iter_limit must be >= 1, got {iter_limit}")
        self.primal_tol, self.stat_tol = float(primal_tol), float(stat_tol)
        self._model = daqp.Model()
        known = set(self._model.settings)
        extra = dict(daqp_settings or {})
        unknown = sorted(set(extra) - known)
        if unknown:
            raise QPError(f"unknown DAQP settings {unknown}; valid keys: {sorted(known)}")
        self.time_budget = _check_budget(time_limit)
        self.confirm_infeasible = bool(confirm_infeasible)
        self.n_cold_confirmations = 0
        self._settings = {"primal_tol": self.primal_tol, "iter_limit": int(iter_limit),
                          "eta_prox": 1e-9, **extra}
        if self.time_budget is not None:
            self._settings["time_limit"] = self.time_budget
        self._setup_model()
        self._pending: dict[str, FloatArray] = {}
        self._setup_time = time.perf_counter() - t0

    def _setup_model(self) -> None:
        """(Re)build the DAQP workspace from the current data: the next solve is cold."""
        self._model.setup(self.H, self.g, self.C, self.u, self.l,
                          np.zeros(self.m, dtype=np.int32))
        self._model.settings = self._settings
        self._cold = True

    # ---------------------------------------------------------- backend hooks
    def _backend_update(self, changed: dict[str, FloatArray]) -> None:
        self._pending.update(changed)  # DAQP's model at the next solve

    def _backend_update_gu(self, g: FloatArray, u: FloatArray) -> None:
        p = self._pending  # = _backend_update({"g": g, "u": u})
        p["g"] = g
        p["u"] = u

    def _backend_reset(self) -> None:
        """Forget the working set: the next DAQP solve is cold."""
        self._pending = {}
        self._setup_model()

    def _backend_warm(self) -> bool:
        return not self._cold

    def _backend_failed(self) -> None:
        self._pending = {}
        self._setup_model()

    def _after_fallback(self, sol: QPSolution) -> None:
        self._cold = True  # DAQP's working set is not the fallback's solution's

    def _backend_solve(self) -> Certified | None:
        """DAQP's answer if it is optimal and passes the KKT check (with the duality gap)."""
        if p := self._pending:  # the changed items only (DAQP parses every keyword it is given)
            if len(p) == 2 and "g" in p and "u" in p:  # a step's g and u, without the renaming
                self._model.update(f=p["g"], bupper=p["u"])
            else:
                self._model.update(**{_DAQP_NAMES[k]: v for k, v in p.items()})
            self._pending = {}
        warm = not self._cold
        x_, _, flag, info = self._model.solve()
        self._cold = False
        if flag == _INFEASIBLE and self.confirm_infeasible and warm:
            self._setup_model()  # a cold solve: no stale working set behind the verdict
            x_, _, flag, info = self._model.solve()
            self._cold = False
            self.n_cold_confirmations += 1
        if flag != 1:
            if self.time_budget is not None and flag in _LIMIT_FLAGS:
                raise BudgetExceeded(_LIMIT_FLAGS[flag])  # the next solve resumes from here
            if flag == _INFEASIBLE and self.confirm_infeasible:
                raise BackendVerdict("primal_infeasible")
            return None
        z_ = info["lam"]  # DAQP's float64 arrays as they are (asarray would return them)
        x = x_ if type(x_) is np.ndarray and x_.dtype is F64 else np.asarray(x_, dtype=np.float64)
        z = z_ if type(z_) is np.ndarray and z_.dtype is F64 else np.asarray(z_, dtype=np.float64)
        if x.shape != (self.n,) or z.shape != (self.m,):
            return None
        ok = self._kkt_check(x, z, self.primal_tol, self.stat_tol, gap=True)
        if ok is None:
            return None
        return x, z, ok[0], ok[1], int(info["iterations"])
