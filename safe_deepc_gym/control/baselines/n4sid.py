"""Moved: see safe_deepc_gym.baselines.n4sid."""

from safe_deepc_gym._moved import moved_names

__getattr__ = moved_names(__name__, {
    "IdentificationError": "safe_deepc_gym.baselines.n4sid",
    "StateSpaceModel": "safe_deepc_gym.baselines.n4sid",
    "n4sid": "safe_deepc_gym.baselines.n4sid",
})
