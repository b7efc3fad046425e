"""Polytopes: the sets every planner, controller and environment of the package speaks."""

from .polytope import DEFAULT_TOL, GeometryError, Polytope, bounding_box

__all__ = ["DEFAULT_TOL", "GeometryError", "Polytope", "bounding_box"]
