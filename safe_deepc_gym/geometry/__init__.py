"""Polytopes: the sets every planner, controller and environment of the package speaks."""

from .errors import GeometryError
from .halfspaces import as_halfspaces, chebyshev_ball
from .polytope import DEFAULT_TOL, Polytope, bounding_box

__all__ = ["DEFAULT_TOL", "GeometryError", "Polytope", "as_halfspaces", "bounding_box",
           "chebyshev_ball"]
