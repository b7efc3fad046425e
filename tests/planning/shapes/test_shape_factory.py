"""The set-shape options: builders for the planner, growers for the filter."""

from __future__ import annotations

import pytest

from safe_deepc_gym.planning import SET_SHAPES, PlanningError, SceneGeometry, is_set_shape
from safe_deepc_gym.planning.shapes import (
    BoxBuilder,
    BoxSetGrower,
    HomothetyBuilder,
    HomothetySetGrower,
    IrisBuilder,
    make_builder,
    make_set_grower,
)
from safe_deepc_gym.scenes import get_scene, random_scene
from safe_deepc_gym.wrappers import safe_sets


def test_make_builder() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    kinds = {s: type(make_builder(g, s, "exact", 1e-3)) for s in SET_SHAPES}
    assert kinds == {"homothety": HomothetyBuilder, "box": BoxBuilder, "iris": IrisBuilder}
    assert all(is_set_shape(s) for s in SET_SHAPES) and not is_set_shape("ball")
    with pytest.raises(PlanningError, match="set_shape"):
        make_builder(g, "ball", "exact", 1e-3)


def test_make_set_grower() -> None:
    boxes, rot = get_scene("six_obstacles"), random_scene(5, dim=2, rotated=True)
    assert isinstance(make_set_grower(boxes, "auto", 0.0), BoxSetGrower)
    assert isinstance(make_set_grower(boxes, "homothety", 0.0), HomothetySetGrower)
    assert isinstance(make_set_grower(rot, "auto", 0.0), HomothetySetGrower)
    with pytest.raises(ValueError, match="safe_set"):
        make_set_grower(boxes, "ball", 0.0)


def test_wrappers_path_still_works() -> None:
    assert safe_sets.BoxSetGrower is BoxSetGrower and safe_sets.make_set_grower is make_set_grower
