"""MIP-based DeePC (Sec. 6.2): a MILP waypoint path tracked point by point by the standard DeePC.

The first baseline of the paper's comparison plans a safe path offline "as many literature has
done, e.g. [20]" and tracks it with DeePC:

* :func:`~.mip_path.plan_mip_path` plans ``K + 1`` waypoints, one per sampling period
  (``||p_{k+1} - p_k||_1 <= v_max dt``), each outside every obstacle inflated by ``d_min``
  (big-M face selection);
* :class:`ReferenceTrackingDeePC` is the *standard* DeePC (10): at time ``t``

      min  sum_{k=1..N} ||y_{k|t} - r_{t+k}||_Q^2 + ||u_{k-1|t}||_R^2 + lambda_g ||g||^2
      s.t. the behavioural model (9) on the last ``T_ini`` samples,
           u_{k|t} in U,  y_{k|t} in Y (the workspace),

  with the reference ``r_{t+k}`` the waypoints (held at the last one after the end) and no safe
  sets. It is built on the exact reduced parametrisation of
  :class:`safe_deepc_gym.control.BehavioralModel` and the persistent ProxQP core.

Only the waypoints are safe: the robot tracking the straight segments between them may cut the
corners of the inflated obstacles (Fig. 1 of the paper; Fig. 12 shows it in the comparison).
:class:`MIPDeePC` is the standard DeePC whose reference is the MIP path.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.baselines.loop import BaselineLoop, reference_window
from safe_deepc_gym.baselines.mip_path import MIPPath, plan_mip_path
from safe_deepc_gym.control.deepc import BehavioralModel
from safe_deepc_gym.control.deepc.predictor import predictor_from_deepc
from safe_deepc_gym.control.tracking_qp import TrackingQP
from safe_deepc_gym.scenes import Scene

__all__ = ["MIPDeePC", "ReferenceTrackingDeePC"]


class ReferenceTrackingDeePC(BaselineLoop):
    """Standard DeePC (10) tracking a time-indexed reference trajectory.

    Parameters
    ----------
    data : IOData
        Offline input-output data.
    reference : array_like, shape (K + 1, n_y)
        ``r_0, ..., r_K``; at time ``t`` the predicted ``y_{k|t}`` (k = 1..N) track
        ``r_{t+k}`` (held at ``r_K`` after the end).
    T_ini, N : int
        Initial length and horizon.
    Q, R : array_like
        Weights of ``||y - r||^2`` and ``||u||^2``.
    input_set : polytope
        ``U``.
    output_set : polytope, optional
        ``Y`` (the workspace) for the predicted outputs.
    lambda_g : float
        ``||g||^2`` weight (0 for exact data).
    check_data : bool
        Run the data checks of :class:`~safe_deepc_gym.control.BehavioralModel`.
    """

    def __init__(
        self,
        data: Any,
        reference: ArrayLike,
        *,
        T_ini: int,  # noqa: N803
        N: int,  # noqa: N803
        Q: ArrayLike,  # noqa: N803
        R: ArrayLike,  # noqa: N803
        input_set: Any,
        output_set: Any | None = None,
        lambda_g: float = 0.0,
        check_data: bool = True,
    ) -> None:
        self.model = BehavioralModel(data, T_ini, N, check=check_data)
        aff = self.model.parametrize(robust=False, lambda_g=lambda_g)
        self.predictor = predictor_from_deepc(aff)
        self.qp = TrackingQP(self.predictor, Q, R, input_set, output_set)
        self.reference = np.asarray(reference, dtype=np.float64).reshape(-1, data.n_y)
        self.T_ini, self.N = int(T_ini), int(N)
        super().__init__(data.n_u, data.n_y, self.T_ini)

    def control(self, y: ArrayLike) -> FloatArray:
        """Input ``u_t`` for the measured output ``y_t``."""
        self._record_y(y)
        theta = np.concatenate([self.u_hist.ravel(), self.y_hist.ravel()])
        uf, sol = self.qp.solve(theta, reference_window(self.reference, self.t, self.N))
        return self._first_input(uf, sol)


class MIPDeePC(ReferenceTrackingDeePC):
    """MIP-based DeePC: the standard DeePC tracking a MILP waypoint path, outputs in the workspace.

    Parameters
    ----------
    scene : Scene
        Workspace, obstacles, start, target, ``d_min``.
    data : IOData
        Offline data for the DeePC.
    v_max, dt : float
        Step bound of the path (``||p_{k+1} - p_k||_1 <= v_max dt``).
    mip_options : dict, optional
        Passed to :func:`~.mip_path.plan_mip_path` (``K``, ``objective``, ...).
    **tracking
        The keywords of :class:`ReferenceTrackingDeePC` except the reference and the output set
        (the path and ``scene.workspace``): ``T_ini``, ``N``, ``Q``, ``R``, ``input_set``
        (required), ``lambda_g``, ``check_data``.

    Attributes
    ----------
    path : MIPPath
    timings : dict
        ``{"mip": s, "deepc_build": s}``.

    Raises
    ------
    ValueError
        If ``tracking`` holds ``reference`` or ``output_set``.
    """

    def __init__(
        self,
        scene: Scene,
        data: Any,
        *,
        v_max: float = 1.0,
        dt: float = 0.1,
        mip_options: dict[str, Any] | None = None,
        **tracking: Any,
    ) -> None:
        fixed = sorted({"reference", "output_set"} & set(tracking))
        if fixed:
            raise ValueError(
                f"MIPDeePC tracks its MIP path inside scene.workspace; drop {fixed} (use "
                "ReferenceTrackingDeePC for another reference or output set)"
            )
        t0 = time.perf_counter()
        self.path: MIPPath = plan_mip_path(scene, v_max=v_max, dt=dt, **(mip_options or {}))
        t1 = time.perf_counter()
        super().__init__(data, self.path.points, output_set=scene.workspace, **tracking)
        self.timings = {"mip": t1 - t0, "deepc_build": time.perf_counter() - t1}

    @property
    def tracker(self) -> ReferenceTrackingDeePC:
        """The tracking DeePC: the controller itself (kept for code that reads ``.tracker``)."""
        return self
