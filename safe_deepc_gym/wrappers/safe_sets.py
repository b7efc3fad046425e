"""Moved: see safe_deepc_gym.planning.shapes (box.py, homothety.py, factory.py)."""

from safe_deepc_gym.planning.shapes import (
    BoxSetGrower,
    HomothetySetGrower,
    make_set_grower,
    set_polytope,
)

__all__ = ["BoxSetGrower", "HomothetySetGrower", "make_set_grower", "set_polytope"]
