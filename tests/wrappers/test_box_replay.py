"""The box grower's replay of its last growth: the same box, bit for bit, as growing it."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning.shapes import BoxSetGrower, box_replay
from safe_deepc_gym.scenes import Scene, random_scene


def _grown(g: BoxSetGrower, lo: list[float], hi: list[float], u: np.ndarray
           ) -> list[float] | None:
    """The box grown without a record (a copy of ``g``: the same safety state)."""
    ref = copy.copy(g)
    ref._record = None
    return ref.grow_box(lo[:], hi[:], u)


def _nudge(rng: np.random.Generator, x: float, face: float | None, marks: list[float]
           ) -> float:
    """A seed coordinate of the next step: the same, a few ulps, a little, on the face of the
    last box or next to an obstacle's coordinate (where the obstacles ahead of a face change)."""
    r = rng.random()
    if r < 0.35:
        return x
    if r < 0.6:
        return x + float(rng.integers(-3, 4)) * math.ulp(x)
    if r < 0.85 or face is None:
        return x + float(rng.normal(0.0, 10.0 ** rng.uniform(-12.0, -3.0)))
    if r < 0.95:
        return face + float(rng.integers(-2, 3)) * math.ulp(face)  # the plan on the face
    m = min(marks, key=lambda v: abs(v - x))  # the nearest obstacle coordinate
    if abs(m - x) > 0.1:
        return x
    if rng.random() < 0.5:  # just past it: a gap term that appears (or vanishes)
        return m + float(rng.choice([-1.0, 1.0])) * 10.0 ** float(rng.uniform(-9.0, -3.0))
    off = float(rng.choice([0.0, 1e-12, -1e-12, 2e-12]))  # on the edge x - 1e-12 = c
    return m + off + float(rng.integers(-2, 3)) * math.ulp(m)


@pytest.mark.parametrize(("seed", "dim"), [(1, 2), (2, 2), (6, 2), (3, 3)])
def test_replayed_boxes_are_the_grown_boxes(seed: int, dim: int,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    replays = []
    replay = box_replay.GrowthRecord.replay

    def counted(self: box_replay.GrowthRecord, lo: list[float], hi: list[float],
                d2: float) -> bool:
        ok = replay(self, lo, hi, d2)
        replays.append(ok)
        return ok

    monkeypatch.setattr(box_replay.GrowthRecord, "replay", counted)
    sc = random_scene(seed, dim=dim, n_obstacles=8)
    g = BoxSetGrower(sc, 0.01)
    rng = np.random.default_rng(seed)
    wlo, whi = sc.workspace.bounds
    marks = [[float(v) for o in sc.obstacles for v in (o.bounds[0][k], o.bounds[1][k])]
             for k in range(dim)]
    grown = 0
    for _ in range(150):  # walks of nearby seeds, as a robot's tail boxes
        c = rng.uniform(wlo, whi)
        lo = (c - rng.uniform(0.0, 0.05, dim)).tolist()
        hi = (c + rng.uniform(0.0, 0.05, dim)).tolist()
        u = rng.normal(0.0, 1.0, dim)
        h: list[float] | None = None
        for _ in range(30):
            ref = _grown(g, lo, hi, u)
            got = g.grow_box(lo[:], hi[:], u)
            assert repr(got) == repr(ref)  # the same floats, signs of zeros included
            grown += got is not None
            h = got if got is not None else h
            faces = h[:dim] if h is not None else None
            lows = [-x for x in h[dim:]] if h is not None else None
            hi = [_nudge(rng, x, None if faces is None else faces[k], marks[k])
                  for k, x in enumerate(hi)]
            lo = [_nudge(rng, x, None if lows is None else lows[k], marks[k])
                  for k, x in enumerate(lo)]
            lo = [min(a, b) for a, b in zip(lo, hi, strict=True)]
            if rng.random() < 0.1:
                u = rng.normal(0.0, 1.0, dim)  # another face order now and then
    assert grown > 150
    assert sum(replays) > 40  # the replay was exercised
    assert not all(replays)  # and refused


def test_a_record_of_a_seed_that_is_not_finite_is_never_replayed() -> None:
    rec = box_replay.GrowthRecord([(0, 1), (0, -1)], [math.nan], [1.0])
    assert not rec.valid and not rec.replay([0.0], [1.0], 1.0)
    rec = box_replay.GrowthRecord([(0, 1), (0, -1)], [0.0], [1.0], keep=False)  # faces only
    assert not rec.valid and not rec.replay([0.0], [1.0], 1.0)
    rec = box_replay.GrowthRecord([(0, 1), (0, -1)], [0.0], [1.0])
    assert rec.valid and rec.replay([0.0], [1.0], 1.0)  # no condition recorded: any seed
    assert not rec.replay([math.nan], [1.0], 1.0)


def test_a_face_set_by_an_obstacle_beside_the_seed_is_grown_again() -> None:
    """The obstacle that stops the face lies beside the seed (a zero gap term): a seed that
    leaves its side gets a face further out, not the recorded one."""
    ws = Polytope.from_bounds([0.0, 0.0], [10.0, 10.0])
    sc = Scene(ws, (Polytope.from_bounds([5.0, 4.0], [6.0, 6.0]),), np.array([1.0, 1.0]),
               Polytope.from_bounds([8.5, 8.5], [9.5, 9.5]), 0.3)
    g = BoxSetGrower(sc, 0.01)
    u = np.array([1.0, 0.1])  # the upper x face first
    first = g.grow_box([1.0, 4.5], [2.0, 5.5], u)
    assert first is not None and first[0] == 5.0 - 0.31  # stopped by the obstacle ahead
    for y_lo, y_hi in ((4.6, 5.5), (5.99, 6.0), (6.1, 6.2)):  # inside, on the edge, beyond it
        lo, hi = [1.0, y_lo], [2.0, y_hi]
        assert repr(g.grow_box(lo[:], hi[:], u)) == repr(_grown(g, lo, hi, u))
