"""The yardsticks that scale absolute times to a quiet machine, measured in the same run.

The *planning yardstick* (:class:`Yardstick`, :func:`yardstick`) is cvxpy's Algorithm 1 per set
on six_obstacles (:class:`CvxpyBisection`, about 13 ms on a quiet reference machine,
:data:`YARDSTICK_QUIET_S`); the issue's bars scale a time by ``13 ms / yardstick``. The
*cvxpy yardstick* (:func:`.predict.cvxpy_yardstick`) is a fixed cvxpy DeePC step. This
machine's speed drifts by up to 2x within minutes, so the scripts sample the planning yardstick
*during* a measurement, between the timed calls (:func:`sampled_yardstick`).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from safe_deepc_gym.planning import plan_safe_sets
from safe_deepc_gym.scenes import Scene, get_scene


class CvxpyBisection:
    """Algorithm 1 with a parametrised cvxpy model of (7): ``h`` is a ``cp.Parameter``.

    ``Pi(alpha)`` is tested in phase-1 form (always feasible, bounded): maximise
    ``sum_i t_i`` with ``t_i <= -o_i^T mu_i - h^T lambda_i`` and ``t_i <= d_min`` over the other
    constraints of (7); ``Pi(alpha)`` is non-empty iff every ``t_i`` reaches ``d_min``.
    """

    def __init__(self, scene: Scene, solver: str = "CLARABEL") -> None:
        import cvxpy as cp

        F = scene.workspace.A
        self.F, self.f = F, scene.workspace.b
        self.h = cp.Parameter(F.shape[0])
        cons = []
        m = len(scene.obstacles)
        self.t = cp.Variable(m)
        self.d_min = scene.d_min
        for i, o in enumerate(scene.obstacles):
            lam = cp.Variable(F.shape[0], nonneg=True)
            mu = cp.Variable(o.n_constraints, nonneg=True)
            z = cp.Variable(scene.dim)
            cons += [
                self.t[i] <= -o.b @ mu - self.h @ lam,
                self.t[i] <= scene.d_min,
                o.A.T @ mu - z == 0,
                F.T @ lam + z == 0,
                cp.norm(z, 2) <= 1,
            ]
        self.prob = cp.Problem(cp.Maximize(cp.sum(self.t)), cons)
        self.solver = solver
        self.cp = cp

    def nonempty(self, y_s: np.ndarray, alpha: float) -> bool:
        self.h.value = alpha * self.f + (1 - alpha) * (self.F @ y_s)
        try:
            self.prob.solve(solver=self.solver)
        except self.cp.error.SolverError:
            self.prob.solve(solver="SCS", eps=1e-9)
        t = self.t.value
        if t is None:
            raise RuntimeError(f"cvxpy returned no solution ({self.prob.status}), alpha {alpha}")
        return bool(np.all(t >= self.d_min - 1e-7))

    def alpha(self, y_s: np.ndarray, eps: float = 1e-3) -> float:
        lo, hi, mid = 0.0, 1.0, 0.5
        while hi - lo > eps:
            if self.nonempty(y_s, mid):
                lo = mid
            else:
                hi = mid
            mid = 0.5 * (lo + hi)
        return lo


#: The cvxpy yardstick's time per set on a quiet machine (s): scaled = t x this / measured.
YARDSTICK_QUIET_S = 0.013


class Yardstick:
    """The yardstick sampled during a measurement: one center's cvxpy Algorithm 1 per sample.

    The machine's speed drifts by up to 2x within minutes here, so a yardstick measured before
    or after a benchmark can miss the speed the benchmark ran at. :meth:`sample` (called between
    timed steps, outside them) times the next of the same ``n_centers`` centers of the
    :func:`yardstick`, cycling; :meth:`result` is their median, in the format of
    :func:`yardstick`. The model is built and compiled (one solve) at construction.
    """

    def __init__(self, n_centers: int = 10) -> None:
        sc = get_scene("six_obstacles")
        self._cvx = CvxpyBisection(sc)
        centers = np.asarray(plan_safe_sets(sc).info["centers_before"])
        sel = centers[np.linspace(0, len(centers) - 1, n_centers + 1).astype(int)]
        self._cvx.alpha(sel[0])  # the first, compiling, solve left out
        self.centers = sel[1:]
        self.samples_s: list[float] = []

    def sample(self) -> float:
        """Time one center's Algorithm 1 (s), record and return it."""
        y = self.centers[len(self.samples_s) % len(self.centers)]
        t = time.perf_counter()
        self._cvx.alpha(y)
        dt = time.perf_counter() - t
        self.samples_s.append(dt)
        return dt

    def result(self, what: str = "same run") -> dict:
        """``median_s`` / ``count`` / ``samples_s`` / ``what`` of the samples so far."""
        ts = self.samples_s
        return {"median_s": statistics.median(ts) if ts else None, "count": len(ts),
                "samples_s": list(ts),
                "what": f"cvxpy (Clarabel) Algorithm 1 per set on six_obstacles, {what}"}


def yardstick_sampler(n_centers: int = 10) -> Yardstick | None:
    """A :class:`Yardstick` to sample during a measurement (``None`` without cvxpy)."""
    try:
        return Yardstick(n_centers)
    except ImportError:
        return None


def yardstick(n_centers: int = 10) -> dict:
    """cvxpy Algorithm 1 per set on six_obstacles (the first, compiling, solve left out)."""
    ys = yardstick_sampler(n_centers)
    if ys is None:
        return {"error": "cvxpy not installed"}
    for _ in range(n_centers):
        ys.sample()
    return ys.result()


def planning_yardstick() -> dict[str, Any]:
    """:func:`yardstick` in this run, with ``median_ms`` and ``quiet_ms`` (13 ms) added."""
    ys = dict(yardstick())
    if "median_s" in ys:
        ys["median_ms"] = ys["median_s"] * 1e3
    ys["quiet_ms"] = YARDSTICK_QUIET_S * 1e3
    return ys


def sampled_yardstick(sampler: Yardstick | None, what: str) -> dict[str, Any]:
    """The yardstick sampled during a measurement, in :func:`planning_yardstick`'s form."""
    if sampler is None:
        return {"error": "cvxpy not installed"}
    ys = sampler.result(what)
    ys.pop("samples_s")
    if ys["median_s"] is not None:
        ys["median_ms"] = ys["median_s"] * 1e3
    ys["quiet_ms"] = YARDSTICK_QUIET_S * 1e3
    return ys
