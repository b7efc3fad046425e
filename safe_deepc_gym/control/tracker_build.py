"""The tracker's model and reduced QPs: built at construction, a data refresh or a stall's cut.

:class:`TrackerBuild` is the first base of :class:`~safe_deepc_gym.control.DeePCTracker`: from
the offline data, the configuration and the installed plan
(:mod:`~safe_deepc_gym.control.tracker_plan`) it builds the data model
(:class:`~safe_deepc_gym.control.deepc.BehavioralModel`), its affine parametrisation of the
position outputs (the other outputs' rows kept apart for ``Q_other``), the rows of the reduced
QP of every safe set (:class:`~safe_deepc_gym.control.contraction.ContractionRows`), the
independent solution check (:class:`~safe_deepc_gym.control.certify.SolutionCertifier`) and the
persistent solver (:func:`~safe_deepc_gym.control.qp.make_dense_qp`; the sets' rows validated
once). The per-step code reads what it builds (:mod:`~safe_deepc_gym.control.tracker`).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.certify import SolutionCertifier
from safe_deepc_gym.control.config import TrackerConfig
from safe_deepc_gym.control.contraction import ContractionRows, OtherOutputs, SetRows
from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import make_dense_qp
from safe_deepc_gym.control.tracking_setup import TrackingSetup
from safe_deepc_gym.data.iodata import IOData

__all__ = ["TrackerBuild"]


class TrackerBuild:
    """The model, the parametrisation, every set's QP rows and the solver; a tracker base."""

    config: TrackerConfig
    setup: TrackingSetup
    tightened: Any
    qp_references: FloatArray
    output_indices: tuple[int, ...]
    other_outputs: tuple[int, ...]
    n_pos: int
    lambda_g: float

    def _build(self, data: IOData) -> None:
        """Model, parametrisation, the reduced QP of every set and the solver."""
        t0 = time.perf_counter()
        c, s = self.config, self.setup
        self.model = BehavioralModel(
            data, c.T_ini, c.N, n_x=c.n_x, output_shift=c.output_shift, kind=c.kind,
            check=c.check_data, rank=c.rank,
            relative_outputs=self.output_indices if c.relative_outputs else None,
        )
        comps = self.output_indices + self.other_outputs
        aff_all = self.model.parametrize(
            robust=c.robust, lambda_g=self.lambda_g, lambda_sigma=c.lambda_sigma,
            output_components=comps, lambda_g_scaling=c.lambda_g_scaling,
            predictor=c.predictor,
        )
        N, npos, n_c = c.N, self.n_pos, len(comps)
        pos_rows = np.array([k * n_c + j for k in range(N) for j in range(npos)], dtype=int)
        oth_rows = np.array([k * n_c + j for k in range(N) for j in range(npos, n_c)], dtype=int)
        # the constrained position rows; the other rows (Q_other) are kept separately
        self.aff: AffineDeePC = aff_all if not self.other_outputs else replace(
            aff_all, output_components=self.output_indices,
            Ay_theta=aff_all.Ay_theta[pos_rows], Ay_omega=aff_all.Ay_omega[pos_rows],
        )
        other = OtherOutputs(Ay_theta=aff_all.Ay_theta[oth_rows],
                             Ay_omega=aff_all.Ay_omega[oth_rows], Q=s.Q_other,
                             y_ref=s.y_other_ref)
        nF = max(A.shape[0] for A, _ in self.tightened.qp_sets)
        core = self.contraction = ContractionRows(
            self.aff, s.Fu, s.fu, nF, rho=c.rho, beta_reg=c.beta_reg, Q=s.Q, R=s.R,
            u_ref=s.u_ref, other=other,
        )
        self._per_set: list[SetRows] = [core.set_rows(F, h, self.qp_references[j])
                                        for j, (F, h) in enumerate(self.tightened.qp_sets)]
        self._certifier = SolutionCertifier(self.aff, self._per_set, s.Fu, s.fu, c.primal_tol)
        self.n_var, self.n_con, self._H = core.n_var, core.n_con, core.H
        self._qp_set = 0
        opts = dict(c.solver_options or {})
        if c.time_budget_s is not None:
            opts["time_limit"] = c.time_budget_s
        self._qp = make_dense_qp(core.H, self._per_set[0].C, core.l, core.u, core.g,
                                 solver=c.solver, **opts)
        if hasattr(self._qp, "prevalidate_C"):  # the sets' rows: checked once, not per switch
            self._qp.prevalidate_C([ps.C for ps in self._per_set])
        if hasattr(self._qp, "shift_warm_start"):  # active-set solver: cache every set's rows
            for ps in self._per_set[::-1]:
                self._qp.update(C=ps.C)
            self._qp.solve()
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        """Not picklable: a clear error instead of one about a module or a DAQP model.

        The solver (DAQP's model, proxsuite's objects) does not pickle, and the per-step
        buffers are views of each other, which pickling would detach (an unpickled copy would
        act on stale data). The policy's own format is :meth:`save` / :meth:`load`.
        """
        raise TypeError(
            f"{type(self).__name__} cannot be pickled or deep-copied (its QP solver and its "
            "step buffers, views of each other, do not survive it); save it with "
            "policy.save(path, env=env) and load it with DeePCTracker.load(path, env) (npz, no "
            "pickle), or build it where it runs (DeePCTracker.from_env in the worker)")
