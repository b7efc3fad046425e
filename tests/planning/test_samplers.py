"""Samplers meet Algorithm 2's input conditions."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import SceneGeometry, astar_path, rrt_star_path
from safe_deepc_gym.scenes import SCENE_NAMES, get_scene, random_scene


def _check(geom: SceneGeometry, samples: np.ndarray) -> None:
    sc = geom.scene
    assert np.allclose(samples[0], sc.start)
    assert sc.target.contains(samples[-1])
    assert np.all(sc.workspace.contains(samples))
    assert np.all(geom.clearance(samples[1:]) > sc.d_min)
    assert np.all(geom.segment_clearance(samples[:-1], samples[1:]) > sc.d_min)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_astar_named(name: str) -> None:
    g = SceneGeometry(get_scene(name))
    _check(g, astar_path(g).samples)


@pytest.mark.parametrize("conn,dim", [(4, 2), (8, 2), (6, 3), (26, 3)])
def test_astar_connectivity(conn: int, dim: int) -> None:
    g = SceneGeometry(random_scene(11, dim=dim))
    p = astar_path(g, connectivity=conn)
    assert p.info["connectivity"] == conn
    _check(g, p.samples)


def test_backends_same_length() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    a = astar_path(g, backend="csgraph")
    b = astar_path(g, backend="heapq")
    la = np.sum(np.linalg.norm(np.diff(a.raw[1:-1], axis=0), axis=1))
    lb = np.sum(np.linalg.norm(np.diff(b.raw[1:-1], axis=0), axis=1))
    assert abs(la - lb) < 1e-9


@pytest.mark.parametrize(
    "scene", [get_scene("two_obstacles"), random_scene(2, dim=3, rotated=True)]
)
def test_rrtstar_seeded(scene) -> None:
    g = SceneGeometry(scene)
    p1 = rrt_star_path(g, seed=3)
    p2 = rrt_star_path(g, seed=3)
    assert np.array_equal(p1.samples, p2.samples)
    _check(g, p1.samples)
