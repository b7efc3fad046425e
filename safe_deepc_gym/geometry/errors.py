"""The geometry room's exception (its own module, so that every geometry module can raise it)."""

from __future__ import annotations


class GeometryError(ValueError):
    """Raised for invalid polytopes or failed geometric computations."""


__all__ = ["GeometryError"]
