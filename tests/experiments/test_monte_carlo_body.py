"""The scenes of the mecanum-with-its-body Monte Carlo cells fit the body."""

from __future__ import annotations

import pytest

from safe_deepc_gym.experiments.monte_carlo_body import BODY_D_MIN, body_lab, body_scene
from safe_deepc_gym.experiments.monte_carlo_runs import CORE_ENVS, ENVS, make_env


@pytest.mark.parametrize("scene", ["named", "random_1", "random_2", "random_3"])
def test_body_cells_make_envs_the_body_fits(scene: str) -> None:
    env = make_env("mecanum-body", 0.0, scene, 10)
    base = env.unwrapped
    assert base.footprint.kind == "polygon" and base.scene.d_min == BODY_D_MIN
    _, info = env.reset(seed=0)
    assert info["cost"] == 0.0 and info["clearance"] >= BODY_D_MIN
    assert "mecanum-body" in ENVS and "mecanum-body" not in CORE_ENVS


def test_body_scenes_are_seeded() -> None:
    assert body_scene(3).to_dict() == body_scene(3).to_dict()
    assert body_lab().start.tolist() == [0.3, 0.25]
