"""Subspace identification DeePC (Sec. 6.2): problem (11) on an identified state-space model.

The second baseline of the paper's comparison keeps everything of Algorithm 4 except the
predictor: the same safe-set plan (sets ``Y_0, ..., Y_target`` and reference points ``y_i^r`` in
``Y_i ∩ Y_{i+1}``), the same contraction constraints and objective (Remark 5.2)

    min  rho beta_N + sum_k ||y_{k|t} - y_i^r||_Q^2 + ||u_{k|t}||_R^2
    s.t. y_{k|t} in (1 - beta_k) y_i^r + beta_k Y_i  (k = 0..N, y_{0|t} = y_t measured),
         1 >= beta_0 >= ... >= beta_N >= 0,  u_{k|t} in U,

and the same target switching, but the behavioural model (9) is replaced by a model
``x+ = A x + B u``, ``y = C x`` identified from the same data by PO-MOESP
(:func:`~.n4sid.n4sid`, [36] of the paper). The current state is the least-squares estimate
from the last ``window`` samples (:meth:`~.n4sid.StateSpaceModel.estimate_current_state`).

Target switching (Algorithm 4, lines 4-6): the first active set is the highest-index set
containing ``y_0`` (the first set if none does); afterwards the index advances while ``y_t``
lies in the current and the next set, and jumps to the highest set containing ``y_t`` only when
``y_t`` has left the current set. The target's reference is its centre.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.baselines.loop import BaselineLoop
from safe_deepc_gym.baselines.n4sid import StateSpaceModel, n4sid
from safe_deepc_gym.control.contraction import ContractionQP
from safe_deepc_gym.control.deepc.predictor import predictor_from_state_space
from safe_deepc_gym.control.switching import next_active_set
from safe_deepc_gym.geometry import as_halfspaces

__all__ = ["SubspaceSafeSetController"]


def _center_of(poly: Any) -> FloatArray:
    c = getattr(poly, "center", None)
    if c is None:
        raise ValueError(f"the target set {poly!r} has no .center; pass a Polytope")
    return np.asarray(c, dtype=np.float64).ravel()


class SubspaceSafeSetController(BaselineLoop):
    """Problem (11) with an N4SID model instead of the behavioural model (Sec. 6.2 baseline).

    Parameters
    ----------
    data : IOData
        The same offline data as Algorithm 4 (identification data).
    plan : object
        ``plan.sets`` (polytopes, the last is the target) and ``plan.references``
        (``n_sets - 1`` points, ``references[i]`` in ``sets[i] ∩ sets[i + 1]``).
    N : int
        Horizon.
    input_set : polytope
        ``U``.
    window : int
        Past samples used by the least-squares state estimate (>= the observability index).
    rho, Q, R : float, array_like
        Objective of :class:`~safe_deepc_gym.control.contraction.ContractionQP` (use
        the same as Algorithm 4).
    order, block_rows : int, optional
        Passed to :func:`~.n4sid.n4sid` (default automatic order, 10 block rows).
    model : StateSpaceModel, optional
        A model identified beforehand (skips the identification).
    set_tol : float
        Tolerance of the membership tests of the switching.

    Attributes
    ----------
    model : StateSpaceModel
    active : int or None
        Index of the active safe set (``None`` before the first step).
    switch_steps : list of int
        Steps ``t`` at which the active set changed in this episode.
    timings : dict
        ``{"n4sid": s, "qp_build": s}``.
    """

    def __init__(
        self,
        data: Any,
        plan: Any,
        *,
        N: int,  # noqa: N803
        input_set: Any,
        window: int = 4,
        rho: float = 1.0,
        Q: ArrayLike | None = None,  # noqa: N803
        R: ArrayLike | None = None,  # noqa: N803
        order: int | None = None,
        block_rows: int | None = None,
        model: StateSpaceModel | None = None,
        set_tol: float = 1e-9,
    ) -> None:
        t0 = time.perf_counter()
        self.model = model if model is not None else n4sid(
            data, order=order, block_rows=block_rows, feedthrough=False
        )
        t1 = time.perf_counter()
        m = self.model
        self.sets: Sequence[Any] = list(plan.sets)
        self._halfspaces = [as_halfspaces(s, f"plan.sets[{j}]", allow_tuple=False)
                            for j, s in enumerate(self.sets)]
        refs = np.asarray(plan.references, dtype=np.float64).reshape(-1, m.n_y)
        if refs.shape[0] != len(self.sets) - 1:
            raise ValueError(
                f"plan.references has {refs.shape[0]} rows, expected n_sets - 1 = "
                f"{len(self.sets) - 1}"
            )
        self.references = np.vstack([refs, _center_of(self.sets[-1])[None]])
        self.predictor = predictor_from_state_space(m.A, m.B, m.C, N)
        n_faces = max(F.shape[0] for F, _ in self._halfspaces)
        self.qp = ContractionQP(self.predictor, input_set, n_faces, rho=rho, Q=Q, R=R)
        self.N = int(N)
        self.set_tol = float(set_tol)
        self.window = max(int(window), 1)
        self.timings = {"n4sid": t1 - t0, "qp_build": time.perf_counter() - t1}
        self.active: int | None = None
        self.switch_steps: list[int] = []
        super().__init__(m.n_u, m.n_y, self.window)

    def reset(self, y0: ArrayLike) -> None:
        """Start an episode."""
        super().reset(y0)
        self.active = None
        self._qp_set: int | None = None
        self.switch_steps = []

    def _inside(self, j: int, p: FloatArray) -> bool:
        F, h = self._halfspaces[j]
        return bool(np.all(F @ p <= h + self.set_tol))

    def _update_active(self, p: FloatArray) -> None:
        inside = [self._inside(j, p) for j in range(len(self.sets))]
        self.active, switched, _ = next_active_set(self.active, inside)
        if switched:
            self.switch_steps.append(self.t)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t`` (Algorithm 4 with the N4SID model)."""
        yy = self._record_y(y)
        self._update_active(yy)
        j = int(self.active or 0)
        if j != self._qp_set:
            self.qp.set_active(self.sets[j], self.references[j])
            self._qp_set = j
        x = self.model.estimate_current_state(self.u_hist[1:], self.y_hist)
        uf, sol = self.qp.solve(x, yy)
        return self._first_input(uf, sol)
