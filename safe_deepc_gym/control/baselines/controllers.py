"""Moved: see safe_deepc_gym.baselines (mip_deepc, subspace, mpc, loop)."""

from safe_deepc_gym._moved import moved_names

__getattr__ = moved_names(__name__, {
    "MIPDeePC": "safe_deepc_gym.baselines.mip_deepc",
    "ModelMPC": "safe_deepc_gym.baselines.mpc",
    "ReferenceTrackingDeePC": "safe_deepc_gym.baselines.mip_deepc",
    "SubspaceSafeSetController": "safe_deepc_gym.baselines.subspace",
    "timed_reference": "safe_deepc_gym.baselines.loop",
})
