"""Moved: see safe_deepc_gym.baselines.mip_path."""

from safe_deepc_gym.baselines.mip_path import MIPPath, MIPPathError, plan_mip_path

__all__ = ["MIPPath", "MIPPathError", "plan_mip_path"]
