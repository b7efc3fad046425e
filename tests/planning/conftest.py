"""Shared fixtures of the planning tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import SafeSetPlan, SceneGeometry, plan_safe_sets
from safe_deepc_gym.scenes import SCENE_NAMES, Scene


@pytest.fixture(scope="session")
def named_plans() -> dict[str, SafeSetPlan]:
    return {name: plan_safe_sets(name) for name in SCENE_NAMES}


def _hexagon() -> Scene:
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    ws = Polytope.from_vertices(np.c_[2 + 2 * np.cos(t), 2 + 1.5 * np.sin(t)])
    rot = [
        Polytope.from_vertices(c + np.array([[0.3, 0.1], [-0.1, 0.3], [-0.3, -0.1], [0.1, -0.3]]))
        for c in (np.array([1.5, 2.0]), np.array([2.6, 1.4]))
    ]
    return Scene(
        workspace=ws,
        obstacles=tuple(rot),
        start=np.array([0.6, 2.0]),
        target=Polytope.from_center_size([3.3, 2.0], 0.3),
        d_min=0.05,
        name="hexagon",
    )


@pytest.fixture(scope="session")
def hexagon_scene() -> Scene:
    """A hexagonal (non-box) workspace with two rotated obstacles."""
    return _hexagon()


@pytest.fixture(scope="session")
def free_points() -> Callable[..., np.ndarray]:
    """``(geom, k, seed, factor, draws) -> k`` workspace points, clearance ``> factor * d_safe``.

    ``draws * k`` uniform points in the workspace's bounding box are filtered.
    """

    def draw(geom: SceneGeometry, k: int, seed: int, factor: float = 1.05,
             draws: int = 40) -> np.ndarray:
        rng = np.random.default_rng(seed)
        Y = geom.ws_lo + rng.random((draws * k, geom.dim)) * (geom.ws_hi - geom.ws_lo)
        Y = Y[geom.ws.contains(Y)]
        return Y[geom.clearance(Y) > geom.d_safe * factor][:k]

    return draw


@pytest.fixture(scope="session")
def check_samples() -> Callable[[SceneGeometry, np.ndarray], None]:
    """Assert Algorithm 2's input conditions on a sampler's samples."""

    def check(geom: SceneGeometry, samples: np.ndarray) -> None:
        sc = geom.scene
        assert np.allclose(samples[0], sc.start)
        assert sc.target.contains(samples[-1])
        assert np.all(sc.workspace.contains(samples))
        assert np.all(geom.clearance(samples[1:]) > sc.d_min)
        assert np.all(geom.segment_clearance(samples[:-1], samples[1:]) > sc.d_min)

    return check
