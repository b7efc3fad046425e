"""Moved: see safe_deepc_gym.control.deepc, control.contraction and control.tracking_qp."""

from safe_deepc_gym.control.contraction import ContractionQP
from safe_deepc_gym.control.deepc.predictor import (
    AffinePredictor,
    predictor_from_deepc,
    predictor_from_state_space,
)
from safe_deepc_gym.control.tracking_qp import TrackingQP

__all__ = [
    "AffinePredictor",
    "ContractionQP",
    "TrackingQP",
    "predictor_from_deepc",
    "predictor_from_state_space",
]
