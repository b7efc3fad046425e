"""Moved: see safe_deepc_gym.experiments.shape_comparison."""

from .shape_comparison import *  # noqa: F403 - every moved name
from .shape_comparison import __all__ as _moved

__all__ = list(_moved)
