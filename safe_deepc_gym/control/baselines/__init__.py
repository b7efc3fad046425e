"""Moved: see safe_deepc_gym.baselines; the predictors and QPs stay in safe_deepc_gym.control.

The old names resolve lazily (with a DeprecationWarning): this package sits in ``control/``,
one floor below ``baselines/``, so it must not import it eagerly.
"""

from safe_deepc_gym._moved import moved_names

__getattr__ = moved_names(__name__, {
    "AffinePredictor": "safe_deepc_gym.control.deepc.predictor",
    "ContractionQP": "safe_deepc_gym.control.contraction",
    "TrackingQP": "safe_deepc_gym.control.tracking_qp",
    "predictor_from_deepc": "safe_deepc_gym.control.deepc.predictor",
    "predictor_from_state_space": "safe_deepc_gym.control.deepc.predictor",
    "IdentificationError": "safe_deepc_gym.baselines.n4sid",
    "MIPDeePC": "safe_deepc_gym.baselines.mip_deepc",
    "MIPPath": "safe_deepc_gym.baselines.mip_path",
    "MIPPathError": "safe_deepc_gym.baselines.mip_path",
    "ModelMPC": "safe_deepc_gym.baselines.mpc",
    "ReferenceTrackingDeePC": "safe_deepc_gym.baselines.mip_deepc",
    "StateSpaceModel": "safe_deepc_gym.baselines.n4sid",
    "SubspaceSafeSetController": "safe_deepc_gym.baselines.subspace",
    "n4sid": "safe_deepc_gym.baselines.n4sid",
    "plan_mip_path": "safe_deepc_gym.baselines.mip_path",
    "timed_reference": "safe_deepc_gym.baselines.loop",
})
