"""ProxQP (proxsuite's dense backend) built once, updated and warm-started every step.

ProxQP (Bambade, El-Kazdadi, Taylor and Carpentier, RSS 2022) is an augmented-Lagrangian
method: outer proximal method-of-multipliers iterations, each minimising a primal-dual
augmented Lagrangian by a semismooth Newton method on the dense KKT system. It accepts a
positive *semi*definite ``H`` (the proximal term regularises it) and reports infeasibility,
which is why it is both the controllers' default and the fallback of the certified
active-set solvers (:mod:`~safe_deepc_gym.control.qp.certified`).

:class:`PersistentDenseQP` does ProxQP's ``init`` once; ``update`` only records the changed
items and passes them to ProxQP in one ``update`` call right before the next solve (several
updates per step cost one call), and every solve after the first warm-starts from the previous
result. Guard against a ProxQP 0.8 issue: a warm-started solve before any cold solve can return
NaN. The object therefore solves cold the first time (and after :meth:`reset_warm_start`) and
re-solves cold whenever a warm-started result contains NaN or is not solved (counted in
``n_cold_resolves``).

Reuse (e.g. a DeePC safety filter): assemble ``H, g, C, l, u`` from the affine behavioural maps
of :class:`safe_deepc_gym.control.deepc.AffineDeePC`, create ``PersistentDenseQP(H, C, l, u, g)``
once, then per step call ``qp.update(g=..., l=..., u=...)`` and ``sol = qp.solve()``; check
``sol.found`` and ``sol.primal_residual`` before using ``sol.x``.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.qp.base import QPError, QPSolution, _DenseQP, primal_residual

__all__ = ["PersistentDenseQP"]


class PersistentDenseQP(_DenseQP):
    """ProxQP dense solver built once and updated/warm-started every step.

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric positive semidefinite Hessian.
    C : array_like, shape (m, n)
        Inequality matrix (``m`` fixed for the object's life; pad unused rows with zeros).
    l, u : array_like, shape (m,)
        Bounds (use ``-INF`` / ``INF`` for absent ones).
    g : array_like, shape (n,), optional
        Linear term (zeros by default).
    eps_abs, eps_rel : float
        ProxQP stopping tolerances.
    max_iter : int
        Iteration limit.
    warm_start : bool
        Warm-start from the previous result after the first (cold) solve.
    verbose : bool

    Notes
    -----
    ``update`` only records new values; they are passed to ProxQP in one ``update`` call right
    before the next solve, so several updates per step cost one call. ``setup_time`` of the next
    :class:`QPSolution` includes that call.
    """

    solver_name = "proxsuite"

    def __init__(self, H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                 g: ArrayLike | None = None, *, eps_abs: float = 1e-7,
                 eps_rel: float = 0.0, max_iter: int = 2000, warm_start: bool = True,
                 verbose: bool = False) -> None:
        try:
            import proxsuite
        except ImportError as e:  # pragma: no cover - proxsuite is a dependency
            raise QPError("proxsuite is not installed: pip install proxsuite") from e
        self._proxsuite = proxsuite
        t0 = time.perf_counter()
        super().__init__(H, C, l, u, g)
        n, m = self.n, self.m
        self.warm_start = bool(warm_start)
        self._qp = proxsuite.proxqp.dense.QP(n, 0, m)
        s = self._qp.settings
        s.eps_abs = float(eps_abs)
        s.eps_rel = float(eps_rel)
        s.max_iter = int(max_iter)
        s.verbose = bool(verbose)
        s.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        self._qp.init(self.H, self.g, None, None, self.C, self.l, self.u)
        self._has_solution = False
        self._pending: dict[str, FloatArray] = {}
        self._setup_time = time.perf_counter() - t0
        self.n_solves = 0
        self.n_cold_resolves = 0

    # ----------------------------------------------------------------- update
    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        self._pending.update(changed)  # one ProxQP update call at the next solve

    def reset_warm_start(self) -> None:
        """Forget the previous solution: the next solve is cold."""
        self._has_solution = False

    # ------------------------------------------------------------------ solve
    def _flush(self) -> None:
        if self._pending:
            self._qp.update(**self._pending, update_preconditioner=False)
            self._pending = {}

    def _run(self, warm: bool) -> None:
        ig = self._proxsuite.proxqp.InitialGuess
        self._qp.settings.initial_guess = (
            ig.WARM_START_WITH_PREVIOUS_RESULT if warm else ig.NO_INITIAL_GUESS
        )
        self._qp.solve()

    def solve(self) -> QPSolution:
        """Solve with the current data.

        Returns
        -------
        QPSolution
            Never raises for solver failures; inspect ``found``/``status``.
        """
        t0 = time.perf_counter()
        self._flush()
        setup = self._setup_time + (time.perf_counter() - t0)
        self._setup_time = 0.0
        t1 = time.perf_counter()
        warm = self.warm_start and self._has_solution
        try:
            self._run(warm)
            status, x = self._status_x()
            if warm and (status != "solved"):
                # ProxQP 0.8 can return NaN / stall from a bad warm start: retry cold
                self.n_cold_resolves += 1
                warm = False
                self._run(False)
                status, x = self._status_x()
        except Exception as e:  # noqa: BLE001 - a solver crash must not stop the loop
            return QPSolution(
                None, status="error", solver=self.solver_name, setup_time=setup,
                solve_time=time.perf_counter() - t1, extras={"exception": repr(e)},
            )
        solve_time = time.perf_counter() - t1
        self.n_solves += 1
        res = self._qp.results
        found = status == "solved"
        self._has_solution = found
        if x is None:
            return QPSolution(None, status=status, solver=self.solver_name, setup_time=setup,
                              solve_time=solve_time, iterations=int(res.info.iter))
        obj = float(0.5 * x @ self.H @ x + self.g @ x)
        return QPSolution(
            x=x,
            z=np.array(res.z),
            status=status,
            found=found,
            objective=obj,
            primal_residual=primal_residual(self.C, self.l, self.u, x),
            dual_residual=float(res.info.dua_res),
            iterations=int(res.info.iter),
            setup_time=setup,
            solve_time=solve_time,
            solver=self.solver_name,
            warm_started=warm,
        )

    def _status_x(self) -> tuple[str, FloatArray | None]:
        out = self._proxsuite.proxqp.QPSolverOutput
        res = self._qp.results
        st = res.info.status
        x = np.array(res.x)
        if not np.all(np.isfinite(x)):
            return "nan", None
        names = {
            out.PROXQP_SOLVED: "solved",
            out.PROXQP_MAX_ITER_REACHED: "max_iter",
            out.PROXQP_PRIMAL_INFEASIBLE: "primal_infeasible",
            out.PROXQP_DUAL_INFEASIBLE: "dual_infeasible",
            out.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: "closest_primal_feasible",
            out.PROXQP_NOT_RUN: "not_run",
        }
        return names.get(st, str(st)), x
