"""Model-based MPC (Sec. 6.2): the true model tracking the planned path, no safe sets.

The third baseline of the paper's comparison replaces the behavioural model by the exact model
of the robot and drops the set contraction: the path of the safe-set plan (Algorithms 2 and 3:
the start, the reference points ``y_i^r``, the target's centre), time-parameterised at the
input bound by :func:`~.loop.timed_reference`, is the reference ``r`` of the tracking problem

    min  sum_{k=1..N} ||y_{k|t} - r_{t+k}||_Q^2 + ||u_{k-1|t}||_R^2
    s.t. x_{k+1|t} = A x_{k|t} + B u_{k|t},  y_{k|t} = C x_{k|t},  x_{0|t} = x_t,
         u_{k|t} in U,  y_{k|t} in Y (optional, the workspace),

with ``x_t`` read from the measured output (``pinv(C) y_t`` by default). For the point robot of
Sec. 6.1, ``A = C = I``, ``B = dt I`` with ``dt = 0.1`` s. Like the MIP-based DeePC, tracking
straight segments between reference points may cut obstacle corners.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.baselines.loop import BaselineLoop, reference_window
from safe_deepc_gym.control.deepc.predictor import predictor_from_state_space
from safe_deepc_gym.control.tracking_qp import TrackingQP

__all__ = ["ModelMPC"]


class ModelMPC(BaselineLoop):
    """Model-based MPC with the true linear model, tracking a time-indexed reference.

    Parameters
    ----------
    A, B, C : array_like
        True model ``x+ = A x + B u``, ``y = C x`` (point robot: ``I``, ``dt I``, ``I``).
    reference : array_like, shape (K + 1, n_y)
        Reference trajectory (see :class:`~.mip_deepc.ReferenceTrackingDeePC`).
    N : int
        Horizon.
    Q, R : array_like
        Weights.
    input_set : polytope
        ``U``.
    output_set : polytope, optional
        Workspace constraint on the predictions.
    state_from_output : callable, optional
        ``y_t -> x_t`` (default: ``x = pinv(C) y``, exact when ``C`` is invertible).
    """

    def __init__(
        self, A: ArrayLike, B: ArrayLike, C: ArrayLike, reference: ArrayLike,  # noqa: N803
        *, N: int, Q: ArrayLike, R: ArrayLike, input_set: Any,  # noqa: N803
        output_set: Any | None = None, state_from_output: Any | None = None,
    ) -> None:
        self.predictor = predictor_from_state_space(A, B, C, N)
        self.qp = TrackingQP(self.predictor, Q, R, input_set, output_set)
        self.N = int(N)
        Cm = np.atleast_2d(np.asarray(C, dtype=np.float64))
        self._Cpinv = np.linalg.pinv(Cm)
        self._x_of_y = state_from_output
        self.reference = np.asarray(reference, dtype=np.float64).reshape(-1, Cm.shape[0])
        super().__init__(self.predictor.n_u, self.predictor.n_y, 1)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t``."""
        yy = self._record_y(y)
        x = self._Cpinv @ yy if self._x_of_y is None else np.asarray(self._x_of_y(yy), float)
        uf, sol = self.qp.solve(x, reference_window(self.reference, self.t, self.N))
        return self._first_input(uf, sol)
