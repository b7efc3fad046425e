"""Moved: see safe_deepc_gym.experiments.reproduction.plots."""

from .reproduction.plots import draw_scene, draw_sets, mpl, proj, scene_views

__all__ = ["draw_scene", "draw_sets", "mpl", "proj", "scene_views"]
