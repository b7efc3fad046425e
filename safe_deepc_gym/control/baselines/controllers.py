"""Moved: see safe_deepc_gym.baselines.mip_deepc, .subspace, .mpc and .loop."""

from safe_deepc_gym.baselines.loop import timed_reference
from safe_deepc_gym.baselines.mip_deepc import MIPDeePC, ReferenceTrackingDeePC
from safe_deepc_gym.baselines.mpc import ModelMPC
from safe_deepc_gym.baselines.subspace import SubspaceSafeSetController

__all__ = [
    "MIPDeePC",
    "ModelMPC",
    "ReferenceTrackingDeePC",
    "SubspaceSafeSetController",
    "timed_reference",
]
