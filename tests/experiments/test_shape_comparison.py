"""Quick checks of the closed-loop shape comparison."""

from __future__ import annotations

import json

import numpy as np
import pytest

from safe_deepc_gym.experiments.shape_comparison import (
    CASES,
    compare_shapes,
    covered_measure,
    markdown_table,
    run_scene,
)
from safe_deepc_gym.planning import plan_safe_sets


def test_covered_measure_of_boxes_is_larger() -> None:
    h = covered_measure(plan_safe_sets("six_obstacles"), n=4000)
    b = covered_measure(plan_safe_sets("six_obstacles", set_shape="box"), n=4000)
    assert 0 < h < b < 7.5


def test_compare_shapes_quick() -> None:
    res = compare_shapes(["six_obstacles"], seeds=[0], shapes=["homothety", "box"], max_steps=60)
    json.dumps(res)  # JSON-safe
    assert [r["shape"] for r in res["summary"]] == ["homothety", "box"]
    for r in res["runs"]:
        assert r["error"] == ""
        assert 1 <= r["steps"] <= 60
        assert np.isfinite(r["min_clearance"]) and r["min_clearance"] > 0
        assert r["sets"] >= 2 and r["covered"] > 0
    table = markdown_table(res)
    assert table.count("\n") == 3 and "six_obstacles | box" in table


def test_bad_names_raise() -> None:
    with pytest.raises(ValueError, match="unknown scene"):
        run_scene("nowhere", 0)
    with pytest.raises(ValueError, match="unknown shapes"):
        run_scene("six_obstacles", 0, shapes=["circle"])
    assert set(CASES) == {"six_obstacles", "two_obstacles", "mecanum_lab"}
