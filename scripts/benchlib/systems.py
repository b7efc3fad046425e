"""The synthetic LTI systems of the paper's sizes, their data, trackers and logged closed loops.

The cross-checks solve the same problem two ways on the same states: :func:`closed_loop` logs
(history, output, active set) per step, :func:`replay` solves every logged state again with
another tracker, :func:`compare` compares the first inputs.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control import DeePCTracker, StepDiagnostics
from safe_deepc_gym.data import IOData, excitation_signal
from safe_deepc_gym.geometry import Polytope

from .report import stats_ms

#: A system of :func:`mecanum_system` / :func:`quad_system` (matrices, sets, sizes, noise).
System = dict[str, Any]

#: A logged step: the history ``(u, y)`` the solve used, the measured output, the active set.
Step = tuple[FloatArray, FloatArray, FloatArray, int | None]

#: A logged closed loop, one :data:`Step` per ``predict`` call.
Log = list[Step]

#: Largest first-input difference for two solutions of the same problem to "agree".
AGREE_TOL = 1e-4


def mecanum_system() -> System:
    """The mecanum-like system: velocity-commanded base with a first-order motor lag."""
    dt = 0.1
    # velocity-commanded base with a first-order motor lag: x = (p, v), y = p
    a = 0.6
    A = np.block([[np.eye(2), dt * np.eye(2)], [np.zeros((2, 2)), a * np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), (1 - a) * np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    U = Polytope(np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]), np.ones(4))
    plan = SimpleNamespace(
        sets=[Polytope.from_bounds([-0.2, -0.2], [3.0, 0.6]),
              Polytope.from_bounds([2.5, -0.2], [3.3, 1.5]),
              Polytope.from_bounds([3.2, 1.1], [3.4, 1.3])],
        references=np.array([[2.75, 0.3], [3.25, 1.2]]),
    )
    return dict(name="mecanum", A=A, B=B, C=C, U=U, plan=plan, T_ini=20, N=10, T=200,
                noise=1e-3, u_eq=np.zeros(2), n_x=4, out_idx=(0, 1))


def quad_system() -> System:
    """The quadcopter-like system: linearised hover under a stabilising state feedback."""
    dt = 0.01
    g = 9.81
    # linearised hover: position/velocity/attitude/rate (12 states), thrust deviations (4)
    A = np.eye(12)
    A[0:3, 3:6] = dt * np.eye(3)
    A[3, 7] = dt * g
    A[4, 6] = -dt * g
    A[6:9, 9:12] = dt * np.eye(3)
    mix = np.array([[1, 1, 1, 1], [0, -1, 0, 1], [1, 0, -1, 0], [-1, 1, -1, 1.0]])
    B = np.zeros((12, 4))
    B[5] = dt * mix[0] / 1.0
    B[9:12] = dt * np.diag([4.0, 4.0, 2.0]) @ mix[1:]
    # stabilising state feedback to emulate closed-loop data (the paper's "controlled quadcopter")
    from scipy.linalg import solve_discrete_are
    P = solve_discrete_are(A, B, np.eye(12), np.eye(4))
    K = np.linalg.solve(B.T @ P @ B + np.eye(4), B.T @ P @ A)
    Acl = A - B @ K
    C = np.eye(12)
    hover = 9.81 / 4
    U = Polytope.from_bounds(np.full(4, -hover), np.full(4, hover))  # deviations from hover
    plan = SimpleNamespace(
        sets=[Polytope.from_bounds([-0.2, -0.2, -0.2], [3.0, 0.6, 0.6]),
              Polytope.from_bounds([2.5, -0.2, -0.2], [3.3, 1.5, 1.5]),
              Polytope.from_bounds([3.2, 1.1, 1.1], [3.3, 1.2, 1.2])],
        references=np.array([[2.75, 0.3, 0.3], [3.25, 1.15, 1.15]]),
    )
    return dict(name="quadcopter", A=Acl, B=B, C=C, U=U, plan=plan, T_ini=10, N=10, T=246,
                noise=1e-4, u_eq=np.zeros(4), n_x=12, out_idx=(0, 1, 2))


def make_data(cfg: System, T: int, seed: int = 0, experiments: int = 1) -> IOData:
    """``T`` samples of uniform excitation with output noise (``experiments`` pieces, mosaic)."""
    rng = np.random.default_rng(seed)
    datas: list[IOData] = []
    per = T // experiments
    for e in range(experiments):
        us = excitation_signal(cfg["U"], per, "uniform", seed=seed + e)
        x = np.zeros(cfg["A"].shape[0])
        ys: list[FloatArray] = []
        for u in us:
            ys.append(cfg["C"] @ x + cfg["noise"] * rng.standard_normal(cfg["C"].shape[0]))
            x = cfg["A"] @ x + cfg["B"] @ u
        datas.append(IOData(us, np.array(ys), 0.1))
    return datas[0] if experiments == 1 else IOData.concatenate(datas)


#: The cross-checks' trackers keep their model: no stall detection, so no rank cut during a
#: replay (a cut changes the problem mid-replay, and the direct form uses one model for all).
FIXED_MODEL = {"stall_steps": None, "stall_time": None}


def tracker(cfg: System, data: IOData, robust: bool, solver: str = "proxsuite",
            **kw: Any) -> DeePCTracker:
    """The tracker of the cross-checks on ``cfg`` (ROPT with ``lambda_g`` 1e-2 if ``robust``)."""
    return DeePCTracker(
        data, cfg["plan"], T_ini=cfg["T_ini"], N=cfg["N"], robust=robust,
        lambda_g=1e-2 if robust else 0.0, lambda_sigma=1e4, input_set=cfg["U"],
        output_indices=cfg["out_idx"], stop_input=cfg["u_eq"], n_x=cfg["n_x"], solver=solver,
        check_data=kw.pop("check_data", True), **kw,
    )


def closed_loop(cfg: System, tr: DeePCTracker, steps: int, seed: int = 1
                ) -> tuple[dict[str, Any], Log]:
    """``steps`` closed-loop steps on ``cfg``: per-step times, sizes and the log."""
    rng = np.random.default_rng(seed)
    x = np.zeros(cfg["A"].shape[0])
    log: Log = []
    for _ in range(steps):
        y = cfg["C"] @ x + cfg["noise"] * rng.standard_normal(cfg["C"].shape[0])
        u, _ = tr.predict(None, output=y)
        log.append(logged_step(tr, y))
        x = cfg["A"] @ x + cfg["B"] @ u
    D = tr.diagnostics[1:]  # skip the cold first solve
    return {
        "update_plus_solve": stats_ms([d.setup_time + d.solve_time for d in D]),
        "total_predict": stats_ms([d.total_time for d in D]),
        "iterations_median": float(np.median([d.iterations for d in D])),
        "n_omega": tr.aff.n_omega, "n_var": tr.n_var, "n_con": tr.n_con,
        "stats": dict(tr.stats),
        "final_set": tr.active_set,
    }, log


def logged_step(tr: DeePCTracker, y: FloatArray) -> Step:
    """What the last ``predict`` solved for: history (copied), output ``y``, active set.

    The history is the one the solve used: it stays unchanged until the next ``predict``.
    """
    u_hist, y_hist = tr.history.u, tr.history.y
    if u_hist is None or y_hist is None:
        raise RuntimeError("predict() left no initial trajectory")
    return u_hist.copy(), y_hist.copy(), y, tr.active_set


def last_diagnostics(tr: DeePCTracker) -> StepDiagnostics:
    """``tr.last_diagnostics`` of the ``predict`` call just made."""
    d = tr.last_diagnostics
    if d is None:
        raise RuntimeError("predict() recorded no diagnostics")
    return d


def replay(tr: DeePCTracker, log: Log) -> tuple[FloatArray, list[float], np.ndarray]:
    """Same states as a logged run.

    Returns the first inputs, the per-step update+solve times and whether the tracker accepted
    the solver's solution on each state (``False``: it applied a fallback input instead). The
    tracker's fallback state is cleared before every replayed state, so a failed solve never
    reuses the optimal sequence of the previously *replayed* state.
    """
    us: list[FloatArray] = []
    ts: list[float] = []
    ok: list[bool] = []
    for u_hist, y_hist, y, active in log:
        tr.set_history(u_hist, y_hist)
        tr.switcher.active = active
        tr.fallback.reset()
        u, _ = tr.predict(None, output=y)
        d = last_diagnostics(tr)
        us.append(u)
        ts.append(d.setup_time + d.solve_time)
        ok.append(d.fallback is None)
    return np.array(us), ts, np.array(ok, dtype=bool)


def compare(u: FloatArray, ok: np.ndarray, ours_u: FloatArray, ours_ok: np.ndarray,
            tol: float = AGREE_TOL) -> dict[str, Any]:
    """First-input comparison on the states where both sides solved."""
    both = ok & ours_ok
    diff = float(np.max(np.abs(u[both] - ours_u[both]))) if both.any() else None
    return {"max_first_input_diff": diff, "n_compared": int(both.sum()),
            "n_not_solved": int((~ok).sum()),
            "agrees": bool(diff is not None and diff <= tol and ok.all() and ours_ok.all())}


def reduced_hessian(tr: DeePCTracker) -> dict[str, float | None]:
    """Eigenvalues of the reduced QP's Hessian as the solver sees it (objective scaled)."""
    ev = np.linalg.eigvalsh(tr.hessian)
    return {"eig_min": float(ev[0]), "eig_max": float(ev[-1]),
            "condition": float(ev[-1] / ev[0]) if ev[0] > 0 else None}
