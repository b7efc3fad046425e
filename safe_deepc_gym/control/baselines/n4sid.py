"""Moved: see safe_deepc_gym.baselines.n4sid."""

from safe_deepc_gym.baselines.n4sid import IdentificationError, StateSpaceModel, n4sid

__all__ = ["IdentificationError", "StateSpaceModel", "n4sid"]
