"""Errors of the planning package."""

from __future__ import annotations


class PlanningError(ValueError):
    """Raised for planning input that cannot give a safe-set chain (the message names the fix)."""
