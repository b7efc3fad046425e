"""BoxSetGrower: the culled, nearest-first face growth equals testing every obstacle in order."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safe_deepc_gym.planning.shapes import BoxSetGrower
from safe_deepc_gym.scenes import random_scene


def _reference(g: BoxSetGrower, points: np.ndarray, direction: np.ndarray | None
               ) -> list[float] | None:
    """The greedy growth with every obstacle evaluated, in the scene's order (no culling)."""
    P = points.reshape(-1, g.dim)  # noqa: N806
    lo, hi = P.min(axis=0).tolist(), P.max(axis=0).tolist()
    if not g.is_safe(lo, hi):
        return None
    d2 = g.d * g.d
    for k, side in g.face_order(None if direction is None else direction.tolist()):
        lim = g.ws_hi[k] if side > 0 else g.ws_lo[k]
        for ol, oh in zip(g.olo.tolist(), g.ohi.tolist(), strict=True):
            if (side > 0 and not ol[k] >= hi[k] - 1e-12) or (
                    side < 0 and not oh[k] <= lo[k] + 1e-12):
                continue
            r2 = 0.0
            for j in range(g.dim):
                gj = max(ol[j] - hi[j], lo[j] - oh[j])
                if j != k and gj > 0.0:
                    r2 += gj * gj
            if r2 < d2:
                s = math.sqrt(d2 - r2)
                lim = min(lim, ol[k] - s) if side > 0 else max(lim, oh[k] + s)
        if side > 0:
            hi[k] = max(hi[k], float(lim))
        else:
            lo[k] = min(lo[k], float(lim))
    return hi + [-x for x in lo]


def _points(rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray, dim: int) -> np.ndarray:
    """1-10 points scattered by 5 cm around a uniform point of the box ``[lo, hi]``."""
    return rng.uniform(lo, hi) + rng.normal(0.0, 0.05, (int(rng.integers(1, 11)), dim))


@pytest.mark.parametrize(("seed", "dim"), [(1, 2), (2, 2), (3, 3)])
def test_grown_boxes_are_those_of_testing_every_obstacle(seed: int, dim: int) -> None:
    sc = random_scene(seed, dim=dim, n_obstacles=8)
    g = BoxSetGrower(sc, 0.01)
    rng = np.random.default_rng(seed)
    lo, hi = sc.workspace.bounds
    grown = 0
    for _ in range(300):
        pts = _points(rng, lo, hi, dim)
        u = None if rng.random() < 0.1 else rng.normal(0.0, 1.0, dim)
        ref = _reference(g, pts, u)
        got = g.grow_list(pts, u)
        assert got == ref  # the same Python floats
        h = g.grow(pts, u)
        assert (h is None) == (ref is None)
        if h is not None:
            assert h.tolist() == ref
            grown += 1
    assert grown > 50
