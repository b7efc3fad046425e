"""Baselines of the paper's comparison (Sec. 6.2, Table 1).

Modules
-------
:mod:`~safe_deepc_gym.control.baselines.mip_path`
    :func:`plan_mip_path`: MILP waypoint path with big-M obstacle avoidance (HiGHS).
:mod:`~safe_deepc_gym.control.baselines.n4sid`
    :func:`n4sid`: PO-MOESP subspace identification, :class:`StateSpaceModel`.
:mod:`~safe_deepc_gym.control.baselines.predictive`
    Affine predictors (DeePC or state space) and the tracking / contraction QPs on the control
    room's persistent ProxQP core.
:mod:`~safe_deepc_gym.control.baselines.controllers`
    :class:`MIPDeePC`, :class:`ReferenceTrackingDeePC`, :class:`SubspaceSafeSetController`,
    :class:`ModelMPC`.
"""

from safe_deepc_gym.control.baselines.controllers import (
    MIPDeePC,
    ModelMPC,
    ReferenceTrackingDeePC,
    SubspaceSafeSetController,
    timed_reference,
)
from safe_deepc_gym.control.baselines.mip_path import MIPPath, MIPPathError, plan_mip_path
from safe_deepc_gym.control.baselines.n4sid import IdentificationError, StateSpaceModel, n4sid
from safe_deepc_gym.control.baselines.predictive import (
    AffinePredictor,
    ContractionQP,
    TrackingQP,
    predictor_from_deepc,
    predictor_from_state_space,
)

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
