"""Moved: see safe_deepc_gym.planning.chain and safe_deepc_gym.geometry.sets."""

from ..geometry.sets import BoxSet, HSet, SetLike, as_polytope, enumerate_vertices, sets_intersect
from .chain import algorithm2, algorithm3

__all__ = ["BoxSet", "HSet", "SetLike", "algorithm2", "algorithm3", "as_polytope",
           "enumerate_vertices", "sets_intersect"]
