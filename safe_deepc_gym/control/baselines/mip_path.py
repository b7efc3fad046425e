"""Moved: see safe_deepc_gym.baselines.mip_path."""

from safe_deepc_gym._moved import moved_names

__getattr__ = moved_names(__name__, {
    "MIPPath": "safe_deepc_gym.baselines.mip_path",
    "MIPPathError": "safe_deepc_gym.baselines.mip_path",
    "plan_mip_path": "safe_deepc_gym.baselines.mip_path",
})
