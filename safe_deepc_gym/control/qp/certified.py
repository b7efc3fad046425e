"""Certified solvers: an independent KKT check of every answer and a counted ProxQP fallback.

The dual active-set solvers (:class:`~safe_deepc_gym.control.qp.active_set.ActiveSetDenseQP`,
:class:`~safe_deepc_gym.control.qp.daqp.DaqpDenseQP`) are fast on the small strictly convex QPs
of a receding-horizon loop, but they need ``H`` positive definite, they can stop at their
iteration limit, and an infeasible QP is only a failed iteration for them. So no answer of theirs
is used unchecked. :class:`CertifiedDenseQP` runs the backend and accepts ``(x, z)`` only if the
optimality conditions hold on the returned ``x`` and multipliers ``z`` themselves, evaluated from
the QP data alone (:meth:`CertifiedDenseQP._kkt_check`):

    primal violation      max(0, C x - u, l - C x)            <= primal_tol,
    stationarity          ||H x + g + C^T z||_inf             <= stat_tol max(1, ||g||_inf),
    duality gap           sum_i z_i^+ (u - C x)_i + z_i^- (C x - l)_i
                                          <= stat_tol max(1, ||g||_inf) max(1, ||x||_inf)

(the gap is optional: it checks the multipliers' signs and complementarity, and a multiplier on
an absent bound makes it huge). Anything else -- a backend failure, a failed check, an
exception -- solves the same data with :class:`ProxQPFallback`, one persistent ProxQP per solver
object that receives every update lazily (only when it is needed) and counts its solves
(``n_fallbacks``; results are marked ``extras["active_set_fallback"]``).

Bounded time: a backend with a per-solve budget (``time_budget``, DAQP's ``time_limit``) that
stops at its time or iteration limit raises :class:`BudgetExceeded`; the solve then returns
unsolved (status ``"time_limit"`` or ``"max_iter"``, ``extras["over_budget"]``, counted in
``n_over_budget``) instead of running ProxQP, and a failed answer goes to ProxQP only while the
budget lasts. The caller applies its own certified fallback input. Likewise a backend may
settle an unsolved answer itself (:class:`BackendVerdict`, counted in ``n_verdicts``): DAQP's
``confirm_infeasible`` confirms a warm-started infeasible answer by one cold DAQP solve instead
of ProxQP.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray, IntArray
from safe_deepc_gym.control.qp.base import INF, QPSolution, _DenseQP
from safe_deepc_gym.control.qp.kkt import kkt_verdict
from safe_deepc_gym.control.qp.proxqp import PersistentDenseQP

__all__ = ["BackendVerdict", "BudgetExceeded", "Certified", "CertifiedDenseQP", "ProxQPFallback"]


class BackendVerdict(Exception):  # noqa: N818 - a signal, not an error
    """Raised by a backend whose unsolved answer is final (no ProxQP fallback; the status)."""


class BudgetExceeded(BackendVerdict):
    """Raised by a backend stopped by its time or iteration limit (the status as argument)."""


#: A backend answer that passed the KKT check: ``(x, z, primal_residual, objective,
#: iterations)``, a plain tuple (a NamedTuple's constructor costs a microsecond per solve).
Certified = tuple[FloatArray, FloatArray, float, float, int]


class ProxQPFallback:
    """A persistent ProxQP on a certified solver's data, brought up to date only when used.

    Parameters
    ----------
    H, C, l, u, g
        The owner's validated box-form data at construction.
    **proxsuite_options
        Passed to :class:`PersistentDenseQP`.

    Attributes
    ----------
    solver : PersistentDenseQP
    n_calls : int
        Solves so far (the owner's ``n_fallbacks``).
    """

    def __init__(
        self,
        H: FloatArray,  # noqa: N803
        C: FloatArray,  # noqa: N803
        l: FloatArray,  # noqa: E741
        u: FloatArray,
        g: FloatArray,
        **proxsuite_options: Any,
    ) -> None:
        self.solver = PersistentDenseQP(H, C, l, u, g, **proxsuite_options)
        self._pending: dict[str, FloatArray] = {}
        self.n_calls = 0

    def record(self, changed: dict[str, FloatArray]) -> None:
        """Remember data changed since the last fallback solve (applied at the next one)."""
        self._pending.update(changed)

    def record_gu(self, g: FloatArray, u: FloatArray) -> None:
        """``record({"g": g, "u": u})`` without the dict."""
        p = self._pending
        p["g"] = g
        p["u"] = u

    def reset_warm_start(self) -> None:
        """The next fallback solve is cold."""
        self.solver.reset_warm_start()

    def solve(self, setup: float, t1: float) -> QPSolution:
        """Solve the current data (counted).

        Parameters
        ----------
        setup : float
            The owner's set-up seconds, added to the result's ``setup_time``.
        t1 : float
            ``time.perf_counter()`` when the owner's solve began (``solve_time`` counts from it).
        """
        self.n_calls += 1
        if self._pending:
            self.solver.update(**self._pending)
            self._pending = {}
        sol = self.solver.solve()
        sol.setup_time += setup
        sol.solve_time = time.perf_counter() - t1
        sol.extras["active_set_fallback"] = True
        return sol


class CertifiedDenseQP(_DenseQP):
    """A fast backend whose answers are KKT-checked, with a counted ProxQP fallback.

    Parameters
    ----------
    H, C, l, u, g
        Box-form data (as for :class:`PersistentDenseQP`).
    **proxsuite_options
        Passed to the fallback's :class:`PersistentDenseQP`.

    Notes
    -----
    Subclasses implement the backend hooks: ``_backend_solve()`` (a :data:`Certified` answer
    or ``None``), ``_backend_update(changed)``, ``_backend_reset()``, ``_backend_warm()``
    (whether the next backend solve is warm-started) and optionally ``_backend_failed()``
    (after an exception) and ``_after_fallback(sol)``.
    """

    #: Per-solve time budget (s) or None (set by a backend that supports one).
    time_budget: float | None = None
    #: Form ``QPSolution.objective`` (two dots per solve); False: ``nan`` (a caller that never
    #: reads it, e.g. the safety filter's QP, sets it on its own solver object).
    compute_objective: bool = True

    def __init__(self, H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                 g: ArrayLike | None = None, **proxsuite_options: Any) -> None:
        super().__init__(H, C, l, u, g)
        self.fallback = ProxQPFallback(self.H, self.C, self.l, self.u, self.g,
                                       **proxsuite_options)
        # r^T r <= tol^2 margin proves ||r||_inf < tol (r of length n): 1 - margin exceeds the
        # relative rounding error of a sum of n squares in any order, n eps / (1 - n eps)
        self._sum_margin = 1.0 - 1e-9 - 2.0 * self.n * float(np.finfo(np.float64).eps)
        self.n_solves = 0
        self.n_cold_resolves = 0
        self.n_over_budget = 0
        self.n_verdicts = 0
        # _kkt_check's cache: the rows with a lower bound and [H, C^T]^T, and their data
        self._kkt: tuple[IntArray, FloatArray]
        self._kkt_of: tuple[FloatArray, FloatArray, FloatArray] | None = None
        # the compiled test loaded now (the first call of a process: ~0.2 s), not at a solve
        self._kkt_check(np.zeros(self.n), np.zeros(self.m), 1.0, 1.0, gap=True)

    @property
    def n_fallbacks(self) -> int:
        """Solves that went to the ProxQP fallback."""
        return self.fallback.n_calls

    # ------------------------------------------------------------ interface
    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        self.fallback.record(changed)
        self._backend_update(changed)

    def _apply_gu(self, g: FloatArray, u: FloatArray) -> None:
        self.fallback.record_gu(g, u)
        self._backend_update_gu(g, u)

    def reset_warm_start(self) -> None:
        """Forget the backend's warm start and the fallback's."""
        self._backend_reset()
        self.fallback.reset_warm_start()

    def solve(self) -> QPSolution:
        """Solve with the current data (the backend first, ProxQP if not certified)."""
        setup = self._setup_time
        self._setup_time = 0.0
        t1 = time.perf_counter()
        warm = self._backend_warm()
        res: Certified | None
        try:
            res = self._backend_solve()
        except BudgetExceeded as e:  # stopped by its limits: the caller's fallback input
            return self._over_budget(str(e.args[0]), setup, t1, warm)
        except BackendVerdict as e:  # e.g. infeasibility confirmed by a cold solve
            self.n_verdicts += 1
            return QPSolution(x=None, status=str(e.args[0]), setup_time=setup,
                              solve_time=time.perf_counter() - t1, solver=self.solver_name,
                              warm_started=warm)
        except Exception:  # noqa: BLE001 - any numerical trouble goes to the fallback
            res = None
            self._backend_failed()
        if res is not None:
            self.n_solves += 1
            x, z, primal, objective, iterations = res
            return QPSolution(  # positional, in field order (cheaper than 13 keywords): x, z,
                # status, found, objective, primal/dual residual, iterations, setup/solve time,
                # solver, warm_started, extras, kkt_certified
                x, z, "solved", True, objective, primal, 0.0, iterations, setup,
                time.perf_counter() - t1, self.solver_name, warm, {}, True)
        if self.time_budget is not None and time.perf_counter() - t1 >= self.time_budget:
            return self._over_budget("time_limit", setup, t1, warm)  # no time for ProxQP
        sol = self.fallback.solve(setup, t1)
        self._after_fallback(sol)
        return sol

    def _over_budget(self, status: str, setup: float, t1: float, warm: bool) -> QPSolution:
        """The result of a solve stopped by the budget (counted in ``n_over_budget``)."""
        self.n_over_budget += 1
        return QPSolution(x=None, status=status, setup_time=setup,
                          solve_time=time.perf_counter() - t1, solver=self.solver_name,
                          warm_started=warm, extras={"over_budget": True})

    def _kkt_check(self, x: FloatArray, z: FloatArray, primal_tol: float, stat_tol: float,
                   *, gap: bool) -> tuple[float, float] | None:
        """``(primal residual, objective)`` if ``(x, z)`` passes the KKT check, else ``None``.

        The objective is ``nan`` when :attr:`compute_objective` is False.

        Primal violation ``<= primal_tol``, relative stationarity ``<= stat_tol`` and, with
        ``gap``, the duality gap ``<= stat_tol max(1, ||g||_inf) max(1, ||x||_inf)``, computed
        from the current data alone. NaNs fail every comparison.

        Notes
        -----
        ``C x`` is one BLAS product (the primal residual is that float's); the rest is one
        compiled pass, :func:`~safe_deepc_gym.control.qp.kkt.kkt_verdict`. The common case
        costs no norm: a sum of squares ``r^T r <= stat_tol^2 (1 - 1e-9 - 2 n eps)`` proves
        ``||r||_inf < stat_tol`` (the margin covers the sum's rounding in any order), and
        ``max(1, ||g||_inf) >= 1`` then passes the stationarity test; a gap ``<= stat_tol``
        passes its bound, which is ``>= stat_tol``. Only otherwise are the norms formed. A row
        with ``l = -INF`` has no lower bound: only the rows with one are tested against it.
        Without a negative multiplier the gap is ``z^T (u - C x)``: the lower slacks' term is a
        sum of zeros (once the primal test passed, ``C x - l`` is finite, or NaN where ``u - C
        x`` is NaN too, unless ``l`` has a NaN), the same value up to the sign of a zero.
        """
        cx = self.C.dot(x)  # ndarray.dot: the same BLAS call as @, less overhead
        lower, ktt = self._kkt_data()
        # x, z: the backend's own arrays; u, l, g: validated data (plain arrays, _DenseQP)
        ok, res = kkt_verdict(cx, self.u, self.l, lower, self._l_has_nan, ktt, x, z, self.g,
                              primal_tol, stat_tol, self._sum_margin, gap)
        if not ok:
            return None
        if not self.compute_objective:
            return res, math.nan
        # 0.5 x^T H x + g^T x
        return res, 0.5 * float(x.dot(self.H.dot(x))) + float(self.g.dot(x))

    def _kkt_data(self) -> tuple[IntArray, FloatArray]:
        """The rows with a lower bound (``l_i > -INF``) and ``[H, C^T]^T``, for the current data."""
        if self._kkt_of is None or self._kkt_of[0] is not self.H or self._kkt_of[1] is not self.C \
                or self._kkt_of[2] is not self.l:
            ktt = np.ascontiguousarray(np.vstack([self.H.T, self.C]))
            self._kkt = (np.flatnonzero(self.l > -INF), ktt)
            self._kkt_of = (self.H, self.C, self.l)
        return self._kkt

    # -------------------------------------------------------- backend hooks
    def _backend_solve(self) -> Certified | None:
        raise NotImplementedError

    def _backend_update(self, changed: dict[str, FloatArray]) -> None:
        raise NotImplementedError

    def _backend_update_gu(self, g: FloatArray, u: FloatArray) -> None:
        """``_backend_update({"g": g, "u": u})`` (a backend may take the vectors directly)."""
        self._backend_update({"g": g, "u": u})

    def _backend_reset(self) -> None:
        raise NotImplementedError

    def _backend_warm(self) -> bool:
        raise NotImplementedError

    def _backend_failed(self) -> None:
        """After an exception in ``_backend_solve`` (default: nothing)."""

    def _after_fallback(self, sol: QPSolution) -> None:
        """After a fallback solve, e.g. to warm-start the backend from it (default: nothing)."""
