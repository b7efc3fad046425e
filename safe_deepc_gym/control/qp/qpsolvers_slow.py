"""Any :mod:`qpsolvers` backend behind the same interface: a slow path for cross-checks.

:mod:`qpsolvers` offers one ``solve_problem`` call for many solvers (Clarabel, OSQP, ProxQP,
HiGHS, ...) on the one-sided form

    minimize 1/2 x^T P x + q^T x   subject to  G x <= h,  A x = b.

:class:`QpsolversQP` keeps the box-form data ``l <= C x <= u`` and converts it at every solve:
rows with ``l_i = u_i`` (to ``1e-12`` relative) become equalities ``A x = b``, every finite
upper bound a row ``C_i x <= u_i`` of ``G`` and every finite lower bound a row
``-C_i x <= -l_i``. The multipliers are mapped back to the box-form ``z`` (positive for an
upper bound) when there are no equality rows. Nothing persists between solves -- no warm start,
the problem is rebuilt on every call -- so this is for choosing a backend and for references in
tests, not for the control loop.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.qp.base import INF, QPError, QPSolution, _DenseQP, primal_residual

__all__ = ["QpsolversQP"]


class QpsolversQP(_DenseQP):
    """Same interface as :class:`PersistentDenseQP` through :mod:`qpsolvers` (rebuilds per call).

    Parameters
    ----------
    H, C, l, u, g
        As for :class:`PersistentDenseQP`.
    solver : str
        Any name in ``qpsolvers.available_solvers`` (e.g. "clarabel", "osqp", "proxqp", "highs").
    **solver_options
        Passed to :func:`qpsolvers.solve_problem`.
    """

    def __init__(self, H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                 g: ArrayLike | None = None, *, solver: str = "clarabel",
                 **solver_options: Any) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise QPError(
                f"qpsolvers backend {solver!r} is not installed; available: "
                f"{qpsolvers.available_solvers}"
            )
        self._qpsolvers = qpsolvers
        self.solver_name = solver
        super().__init__(H, C, l, u, g)
        self.options = solver_options
        self.n_solves = 0

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        """Nothing to do: the problem is rebuilt at every solve anyway."""

    def reset_warm_start(self) -> None:
        """No-op (the slow path never warm-starts)."""

    def solve(self) -> QPSolution:
        """Build a :class:`qpsolvers.Problem` from the current data and solve it."""
        t0 = time.perf_counter()
        eq = np.abs(self.u - self.l) <= 1e-12 * np.maximum(1.0, np.abs(self.u))
        up = (self.u < INF / 2) & ~eq
        lo = (self.l > -INF / 2) & ~eq
        G = np.vstack([self.C[up], -self.C[lo]])
        h = np.concatenate([self.u[up], -self.l[lo]])
        prob = self._qpsolvers.Problem(
            self.H, self.g, G if G.size else None, h if h.size else None,
            self.C[eq] if eq.any() else None, self.u[eq] if eq.any() else None,
        )
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        try:
            sol = self._qpsolvers.solve_problem(prob, solver=self.solver_name, **self.options)
        except Exception as e:  # noqa: BLE001
            return QPSolution(None, status="error", solver=self.solver_name, setup_time=setup,
                              solve_time=time.perf_counter() - t1,
                              extras={"exception": repr(e)})
        solve_time = time.perf_counter() - t1
        self.n_solves += 1
        x = sol.x
        if x is None or not np.all(np.isfinite(x)):
            return QPSolution(None, status="primal_infeasible" if x is None else "nan",
                              solver=self.solver_name, setup_time=setup, solve_time=solve_time)
        x = np.asarray(x, dtype=np.float64)
        z = None
        if sol.z is not None and len(sol.z) == int(up.sum() + lo.sum()) and not eq.any():
            z = np.zeros(self.m)
            z[up] += sol.z[: int(up.sum())]
            z[lo] -= sol.z[int(up.sum()):]
        return QPSolution(
            x=x,
            z=z,
            status="solved" if sol.found is not False else "not_found",
            found=sol.found is not False,
            objective=float(0.5 * x @ self.H @ x + self.g @ x),
            primal_residual=primal_residual(self.C, self.l, self.u, x),
            setup_time=setup,
            solve_time=solve_time,
            solver=self.solver_name,
        )
