"""Every installed qpsolvers backend on the tracker's reduced QP, at tight settings and defaults."""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.data import IOData

from .report import stats_ms
from .systems import AGREE_TOL, FIXED_MODEL, Log, System, compare, replay, tracker

#: Tight settings per qpsolvers backend for the reduced QP (names as qpsolvers forwards them).
QPSOLVERS_TIGHT: dict[str, dict[str, Any]] = {
    # interior point: gap/feasibility 1e-14, and a static KKT regularisation (default 1e-8) far
    # below the Hessian's smallest eigenvalue, removed by tight iterative refinement
    "clarabel": dict(tol_gap_abs=1e-14, tol_gap_rel=1e-14, tol_feas=1e-14, tol_ktratio=1e-12,
                     max_iter=500, static_regularization_constant=1e-13,
                     iterative_refinement_reltol=1e-16, iterative_refinement_abstol=1e-16,
                     iterative_refinement_max_iter=50),
    # proximal ALM: absolute residuals 1e-12 and a proximal weight rho (default 1e-6) below the
    # Hessian's smallest eigenvalue
    "proxqp": dict(eps_abs=1e-12, eps_rel=0.0, rho=1e-9, max_iter=100000),
    # ADMM + polishing: 1e-10 absolute, then the polishing KKT solve with a small regularisation
    # delta (default 1e-6) and enough refinement steps (default 3) to remove it
    "osqp": dict(eps_abs=1e-10, eps_rel=0.0, polishing=True, delta=1e-10, polish_refine_iter=200,
                 max_iter=1000000),
    # active set: no Hessian regularisation (default qp_regularization_value 1e-7), 1e-10
    # feasibility/optimality tolerances
    "highs": dict(qp_regularization_value=0.0, primal_feasibility_tolerance=1e-10,
                  dual_feasibility_tolerance=1e-10, optimality_tolerance=1e-10),
    # first order (Douglas-Rachford + Anderson acceleration): 1e-12 and many iterations
    "scs": dict(eps_abs=1e-12, eps_rel=1e-12, max_iters=1000000),
    # dual active set (exact linear algebra): primal tolerance 1e-10 (default 1e-6)
    "daqp": dict(primal_tol=1e-10, dual_tol=1e-12),
    # Goldfarb-Idnani dual active set: no tolerance settings
    "quadprog": {},
}


#: Why each backend's defaults are not enough on this QP (measured with this script).
QPSOLVERS_NOTES: dict[str, str] = {
    "clarabel": "defaults tol_gap 1e-8: objective-level accuracy; on the flat directions the "
                "first input then moves by ~1e-2; 1e-12 gives ~2e-4, 1e-14 with static "
                "regularisation 1e-13 agrees",
    "proxqp": "default proximal rho 1e-6 exceeds the Hessian's smallest eigenvalue: inaccurate "
              "solutions and spurious PRIMAL_INFEASIBLE; eps_abs 1e-10 alone: ~5e-4",
    "osqp": "defaults eps 1e-3: rejected steps (primal residual > 1e-5, tracker fallback); "
            "polishing with the default delta 1e-6 and 3 refinement steps is off by ~1e-3",
    "highs": "default qp_regularization_value 1e-7 adds 1e-7 I to a Hessian whose smallest "
             "eigenvalue is ~1e-7: first input off by ~0.1-0.4",
    "scs": "defaults eps 1e-4 (first order): rejected steps and ~1 differences; 1e-10 is "
           "not enough on the quadcopter-like QP (~1e-3)",
    "daqp": "dual active set: the defaults already agree (exact solve on the active set)",
    "quadprog": "dual active set without tolerances: agrees as it is",
}


def qpsolvers_tracker(cfg: System, data: IOData, backend: str, options: dict[str, Any]
                      ) -> DeePCTracker:
    """The synthetic ROPT tracker on the qpsolvers slow path (``QpsolversQP``) with ``backend``.

    Built on the slow path and then switched to ``backend``, so that names the library handles
    itself (``"daqp"``: its persistent ``DaqpDenseQP``) are also solved through qpsolvers.
    """
    from safe_deepc_gym.control.qp import QpsolversQP

    tr = tracker(cfg, data, True, solver="clarabel", **FIXED_MODEL)
    if not isinstance(tr.qp, QpsolversQP):
        raise TypeError(f"expected the qpsolvers slow path, got {type(tr.qp).__name__}")
    tr.qp.solver_name, tr.qp.options = backend, dict(options)
    return tr


def qpsolvers_backends(cfg: System, data: IOData, log: Log, ours_u: FloatArray,
                       ours_ok: np.ndarray, qpsolvers: ModuleType) -> dict[str, Any]:
    """Every installed qpsolvers backend on the reduced QP, tight settings and the defaults."""
    backends: dict[str, Any] = {}
    for s in qpsolvers.available_solvers:
        entry: dict[str, Any] = {}
        try:
            opts = QPSOLVERS_TIGHT.get(s, {})
            bu, bt, bok = replay(qpsolvers_tracker(cfg, data, s, opts), log)
            entry = {**stats_ms(bt[1:]), **compare(bu, bok, ours_u, ours_ok), "options": opts}
            if s not in QPSOLVERS_TIGHT:
                entry["options_note"] = "no tight settings known for this backend: its defaults"
            if not entry["agrees"]:
                entry["reason"] = (
                    f"not within {AGREE_TOL:g} at the tight settings ({entry['n_not_solved']} "
                    f"states not solved, max diff {entry['max_first_input_diff']}); "
                    + QPSOLVERS_NOTES.get(s, ""))
            if s in QPSOLVERS_NOTES:
                entry["note"] = QPSOLVERS_NOTES[s]
            du, dt, dok = replay(qpsolvers_tracker(cfg, data, s, {}), log)
            entry["default_tolerances"] = {**stats_ms(dt[1:]), **compare(du, dok, ours_u,
                                                                         ours_ok)}
        except Exception as e:  # noqa: BLE001
            entry = {**entry, "error": repr(e)}
        backends[s] = entry
    return backends
