"""The set-shape options: one factory for the planner's builders and one for the filter's growers.

Offline, :func:`make_builder` maps ``set_shape`` of :func:`~safe_deepc_gym.planning.plan_safe_sets`
to a builder ``y_s -> (set, alpha)`` for Algorithm 2: the paper's homothety (5), a box grown face
by face, or an IRIS-style region. Online, :func:`make_set_grower` maps the safety filter's
``safe_set`` option to a grower ``points -> h`` of a set ``{y : F y <= h}`` around the robot.
"""

from __future__ import annotations

from typing import Any, Literal, TypeGuard, get_args

from ..._typing import FloatArray
from ...geometry import Polytope
from ...scenes import Scene
from .._errors import PlanningError
from ..scene_geometry import SceneGeometry
from .box import BoxBuilder, BoxSetGrower, is_box_scene
from .homothety import HomothetyBuilder, HomothetySetGrower
from .iris import IrisBuilder

__all__ = ["SET_SHAPES", "SetShape", "is_set_shape", "make_builder", "make_set_grower",
           "set_polytope"]

#: The ``set_shape`` options of :func:`~safe_deepc_gym.planning.plan_safe_sets`.
SetShape = Literal["homothety", "box", "iris"]
#: The values of :data:`SetShape`, in order.
SET_SHAPES: tuple[SetShape, ...] = get_args(SetShape)


def is_set_shape(value: object) -> TypeGuard[SetShape]:
    """True if ``value`` is one of :data:`SET_SHAPES` (narrows ``str`` to :data:`SetShape`)."""
    return value in SET_SHAPES


def make_builder(
    geom: SceneGeometry,
    set_shape: str,
    method: Literal["exact", "bisection"],
    eps: float,
) -> HomothetyBuilder | BoxBuilder | IrisBuilder:
    """Factory for the ``set_shape`` option of :func:`plan_safe_sets`."""
    if set_shape == "homothety":
        return HomothetyBuilder(geom, method=method, eps=eps)
    if set_shape == "box":
        return BoxBuilder(geom)
    if set_shape == "iris":
        return IrisBuilder(geom)
    raise PlanningError(f"set_shape must be 'homothety', 'box' or 'iris', got {set_shape!r}")


def make_set_grower(scene: Scene, kind: str, margin: float) -> Any:
    """Set grower for ``kind`` in ``{"auto", "box", "homothety"}`` ("auto": box if possible).

    Returns a :class:`BoxSetGrower` or a :class:`HomothetySetGrower` (typed ``Any`` for the
    filter, which reads ``F`` and calls ``grow`` on either).
    """
    if kind not in ("auto", "box", "homothety"):
        raise PlanningError(f"safe_set must be 'auto', 'box' or 'homothety', got {kind!r}")
    if kind == "box" or (kind == "auto" and is_box_scene(scene)):
        return BoxSetGrower(scene, margin)
    return HomothetySetGrower(scene, margin)


def set_polytope(F: FloatArray, h: FloatArray) -> Polytope:
    """The set ``{y : F y <= h}`` as a :class:`Polytope` (diagnostics, rendering)."""
    return Polytope(F, h)
