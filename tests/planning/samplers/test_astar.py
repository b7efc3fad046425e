"""A* / Dijkstra on the grid: Algorithm 2's input conditions, connectivities, backends, errors."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, astar_path, default_resolution
from safe_deepc_gym.scenes import SCENE_NAMES, get_scene, random_scene


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_astar_named(name: str, check_samples) -> None:
    g = SceneGeometry(get_scene(name))
    check_samples(g, astar_path(g).samples)


@pytest.mark.parametrize("conn,dim", [(4, 2), (8, 2), (6, 3), (26, 3)])
def test_astar_connectivity(conn: int, dim: int, check_samples) -> None:
    g = SceneGeometry(random_scene(11, dim=dim))
    p = astar_path(g, connectivity=conn)
    assert p.info["connectivity"] == conn
    check_samples(g, p.samples)


def test_backends_same_length() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    a = astar_path(g, backend="csgraph")
    b = astar_path(g, backend="heapq")
    la = np.sum(np.linalg.norm(np.diff(a.raw[1:-1], axis=0), axis=1))
    lb = np.sum(np.linalg.norm(np.diff(b.raw[1:-1], axis=0), axis=1))
    assert abs(la - lb) < 1e-9


def test_default_resolution_and_bad_options() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    ext = g.ws_hi - g.ws_lo
    assert np.prod(ext) / default_resolution(g) ** 2 == pytest.approx(4000.0)
    with pytest.raises(PlanningError, match="resolution"):
        astar_path(g, resolution=-1.0)
    with pytest.raises(PlanningError, match="backend"):
        astar_path(g, backend="bfs")  # type: ignore[arg-type]
