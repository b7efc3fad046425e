"""The old module paths of the experiments re-export the moved names (the same objects)."""

from __future__ import annotations

import importlib

import pytest

MOVED = {
    "safe_deepc_gym.experiments.shapes": "safe_deepc_gym.experiments.shape_comparison",
    "safe_deepc_gym.experiments.repro_scenes": "safe_deepc_gym.experiments.reproduction",
    "safe_deepc_gym.experiments.repro_plot": "safe_deepc_gym.experiments.reproduction.plots",
}


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_paths_re_export_the_new_objects(old: str) -> None:
    shim = importlib.import_module(old)
    new = importlib.import_module(MOVED[old])
    assert shim.__all__
    for name in shim.__all__:
        assert getattr(shim, name) is getattr(new, name), name


def test_demo_and_ppo_keep_their_names() -> None:
    demo = importlib.import_module("safe_deepc_gym.experiments.demo")
    for name in demo.__all__:
        assert hasattr(demo, name), name
    from safe_deepc_gym.experiments import figures, ppo

    assert demo.write_figures is figures.write_figures
    for name in ("adversarial_action", "build_demo_tracker"):
        assert callable(getattr(ppo, name))
