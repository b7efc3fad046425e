"""Safe-set shapes, each used offline by the planner (builders) and online by the filter (growers).

* :mod:`.homothety` - the paper's ``Ybar(y_s, alpha*)`` of eq. (5);
* :mod:`.box` - axis-aligned boxes grown face by face in closed form;
* :mod:`.iris` - IRIS-style regions (planner only);
* :mod:`.factory` - the ``set_shape`` / ``safe_set`` options.
"""

from .box import BoxBuilder, BoxSetGrower, is_box_scene
from .factory import (
    SET_SHAPES,
    SetShape,
    is_set_shape,
    make_builder,
    make_set_grower,
    set_polytope,
)
from .homothety import HomothetyBuilder, HomothetySetGrower
from .iris import IrisBuilder

__all__ = [
    "SET_SHAPES",
    "BoxBuilder",
    "BoxSetGrower",
    "HomothetyBuilder",
    "HomothetySetGrower",
    "IrisBuilder",
    "SetShape",
    "is_box_scene",
    "is_set_shape",
    "make_builder",
    "make_set_grower",
    "set_polytope",
]
