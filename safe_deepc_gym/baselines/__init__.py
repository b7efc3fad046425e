"""The baselines of the paper's comparison (Sec. 6.2, Table 1), one module a concept.

Modules
-------
:mod:`~safe_deepc_gym.baselines.loop`
    :class:`~.loop.BaselineLoop`, the closed loop every baseline shares, and
    :func:`timed_reference` (a path, one point per sampling period).
:mod:`~safe_deepc_gym.baselines.mip_path`
    :func:`plan_mip_path`: MILP waypoint path with big-M obstacle avoidance (HiGHS).
:mod:`~safe_deepc_gym.baselines.mip_deepc`
    :class:`ReferenceTrackingDeePC` (the standard DeePC (10)) and :class:`MIPDeePC` (it,
    tracking the MILP path).
:mod:`~safe_deepc_gym.baselines.n4sid`
    :func:`n4sid`: PO-MOESP subspace identification, :class:`StateSpaceModel`.
:mod:`~safe_deepc_gym.baselines.subspace`
    :class:`SubspaceSafeSetController`: problem (11) and Algorithm 4 on the N4SID model.
:mod:`~safe_deepc_gym.baselines.mpc`
    :class:`ModelMPC`: the true model tracking the planned path.

The affine predictors and the tracking / contraction QPs they solve (:class:`AffinePredictor`,
:class:`TrackingQP`, :class:`ContractionQP`) belong to the control room and are re-exported.
"""

from safe_deepc_gym.control.contraction import ContractionQP
from safe_deepc_gym.control.deepc.predictor import (
    AffinePredictor,
    predictor_from_deepc,
    predictor_from_state_space,
)
from safe_deepc_gym.control.tracking_qp import TrackingQP

from .loop import timed_reference
from .mip_deepc import MIPDeePC, ReferenceTrackingDeePC
from .mip_path import MIPPath, MIPPathError, plan_mip_path
from .mpc import ModelMPC
from .n4sid import IdentificationError, StateSpaceModel, n4sid
from .subspace import SubspaceSafeSetController

__all__ = [
    "AffinePredictor",
    "ContractionQP",
    "IdentificationError",
    "MIPDeePC",
    "MIPPath",
    "MIPPathError",
    "ModelMPC",
    "ReferenceTrackingDeePC",
    "StateSpaceModel",
    "SubspaceSafeSetController",
    "TrackingQP",
    "n4sid",
    "plan_mip_path",
    "predictor_from_deepc",
    "predictor_from_state_space",
    "timed_reference",
]
