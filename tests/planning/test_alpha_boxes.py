"""The box closed form of the exact alpha: one center in Python floats = the batch, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.planning import PlanningError, SceneGeometry, alpha_exact, alpha_exact_batch
from safe_deepc_gym.planning.alpha_boxes import alpha_box_one, alpha_boxes
from safe_deepc_gym.planning.scene_geometry import check_samples, clearance_error
from safe_deepc_gym.planning.shapes import HomothetyBuilder, HomothetySetGrower
from safe_deepc_gym.scenes import get_scene, random_scene

BOX_SCENES = {
    "mecanum": lambda: get_scene("mecanum_lab"),
    "six": lambda: get_scene("six_obstacles"),
    "quad": lambda: get_scene("quadcopter_walls"),
    "rand2d": lambda: random_scene(2, dim=2, rotated=False),
    "rand3d": lambda: random_scene(12, dim=3, rotated=False),
}


def _centers(g: SceneGeometry, n: int, seed: int) -> np.ndarray:
    """Valid centers, many of them just outside ``d_safe`` or near a wall (the hard cases)."""
    rng = np.random.default_rng(seed)
    Y = g.ws_lo + rng.random((40 * n, g.dim)) * (g.ws_hi - g.ws_lo)
    c = g.clearance(Y)
    near = Y[(c > g.d_safe) & (c < g.d_safe * 1.01)][: n // 2]
    return np.vstack([near, Y[c > g.d_safe][: n - len(near)]])


@pytest.mark.parametrize("margin", [1e-8, 0.03])
@pytest.mark.parametrize("name", list(BOX_SCENES))
def test_one_center_in_floats_is_the_batch(name: str, margin: float) -> None:
    g = SceneGeometry(BOX_SCENES[name](), margin=margin)
    Y = _centers(g, 300, 7)
    a, k = alpha_boxes(g, Y)
    for i, y in enumerate(Y):
        a1, k1, bad, _, _ = alpha_box_one(g, y)
        assert not bad
        assert a1 == a[i]  # the same bits
        if a1 < 1.0:  # the same first binding obstacle (none where alpha = 1)
            assert k1 == k[i]
        assert alpha_exact(g, y) == (a1, k1 if a1 < 1.0 else -1)
    ab, kb = alpha_exact_batch(g, Y[:1])
    assert ab.tolist() == [a[0]] and kb.tolist() == [k[0] if a[0] < 1.0 else -1]


@pytest.mark.parametrize("name", ["mecanum", "rand3d"])
def test_certainly_valid_or_invalid_as_check_samples(name: str) -> None:
    g = SceneGeometry(BOX_SCENES[name]())
    rng = np.random.default_rng(3)
    Y = g.ws_lo - 0.1 + rng.random((2000, g.dim)) * (g.ws_hi - g.ws_lo + 0.2)
    # and points on the d_safe boundary of an obstacle face, a few ulps either side
    j = rng.integers(0, g.n_obs, 2000)
    k = rng.integers(0, g.dim, 2000)
    B = g.olo[j] + rng.random((2000, g.dim)) * (g.ohi[j] - g.olo[j])
    r = np.arange(2000)
    B[r, k] = np.where(r % 2, g.ohi[j, k] + g.d_safe, g.olo[j, k] - g.d_safe)
    B += rng.integers(-3, 4, B.shape) * np.spacing(B)
    n = {1: 0, 0: 0, -1: 0, -2: 0}
    for y in np.vstack([Y, B]):
        _, _, _, valid, clear = alpha_box_one(g, y)
        n[valid] += 1
        if valid == 1:
            check_samples(g, y[None])  # must not raise
        elif valid == -1:
            with pytest.raises(PlanningError, match="d_min|outside the workspace"):
                check_samples(g, y[None])
            with pytest.raises(PlanningError, match="d_min"):
                alpha_exact(g, y, quick=True)
        elif valid == -2:  # check_samples' own error, word for word
            with pytest.raises(PlanningError) as e:
                check_samples(g, y[None])
            assert str(e.value) == str(clearance_error(g, y, clear))
    assert n[1] and n[-1] and n[0] and n[-2]


@pytest.mark.parametrize(
    ("y", "match"),
    [
        ([0.75, 0.3], "d_min"),  # inside an obstacle
        ([0.5, 0.3], "d_min"),  # within d_safe of one
        ([-0.5, 0.3], "outside the workspace"),
        ([1e300, 0.3], "outside the workspace"),
        ([np.inf, 0.3], "finite"),
        ([np.nan, 0.3], "finite"),
    ],
)
def test_invalid_center_raises_as_check_samples(y: list[float], match: str) -> None:
    g = SceneGeometry(get_scene("mecanum_lab"))
    with pytest.raises(PlanningError, match=match):
        alpha_exact(g, np.array(y))
    with pytest.raises(PlanningError, match=match):
        alpha_exact_batch(g, np.array([y]))
    with pytest.raises(PlanningError, match=match):
        HomothetyBuilder(g).alpha(np.array(y))


def test_garbage_in_floats_raises_nothing_else() -> None:
    """Unvalidated garbage must not crash the float evaluator (it is validated after)."""
    g = SceneGeometry(get_scene("mecanum_lab"))
    for y in ([np.nan, np.nan], [np.inf, -np.inf], [1e308, -1e308], [0.75, 0.3], [-3.0, 9.0]):
        _, _, _, valid, _ = alpha_box_one(g, np.array(y))
        assert valid < 1


def test_grower_in_the_band_raises() -> None:
    """The shield's grower raises PlanningError around a point within d_min + margin."""
    sc = get_scene("mecanum_lab")
    grower = HomothetySetGrower(sc, margin=0.01)
    with pytest.raises(PlanningError, match="d_min"):
        grower.grow(np.array([0.5, 0.3]))  # 0.1 m from an obstacle
    with pytest.raises(PlanningError, match="d_min"):
        grower.grow(np.array([0.9 + 0.255, 0.3]))  # in the band of 0.25 m + 0.01 m
    assert grower.grow(np.array([0.9 + 0.3, 0.3])) is not None
