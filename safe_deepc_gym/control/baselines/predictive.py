"""Moved: see safe_deepc_gym.control.deepc.predictor, .contraction and .tracking_qp."""

from safe_deepc_gym._moved import moved_names

__getattr__ = moved_names(__name__, {
    "AffinePredictor": "safe_deepc_gym.control.deepc.predictor",
    "ContractionQP": "safe_deepc_gym.control.contraction",
    "TrackingQP": "safe_deepc_gym.control.tracking_qp",
    "predictor_from_deepc": "safe_deepc_gym.control.deepc.predictor",
    "predictor_from_state_space": "safe_deepc_gym.control.deepc.predictor",
})
