"""Moved: see safe_deepc_gym.experiments.reproduction.scenes (figures: .reproduction.plots)."""

from .reproduction.plots import plot_sets_before_after, plot_tracking
from .reproduction.scenes import *  # noqa: F403 - every moved name
from .reproduction.scenes import __all__ as _moved

__all__ = [*_moved, "plot_sets_before_after", "plot_tracking"]
