"""Moved: see safe_deepc_gym.baselines (the predictors and QPs stay in .predictive here)."""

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
