"""Single safe sets: exact alpha vs Algorithm 1, Lemma 4.1 certificates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.planning import (
    PlanningError,
    SceneGeometry,
    alpha_bisection,
    alpha_exact,
    alpha_exact_batch,
    lemma41_certificate,
    pi_nonempty,
)
from safe_deepc_gym.scenes import get_scene, random_scene


def _free_points(geom: SceneGeometry, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Y = geom.ws_lo + rng.random((20 * k, geom.dim)) * (geom.ws_hi - geom.ws_lo)
    return Y[geom.clearance(Y) > geom.d_safe * 1.05][:k]


@pytest.mark.parametrize(
    "scene",
    [
        get_scene("six_obstacles"),
        get_scene("quadcopter_walls"),
        random_scene(3, dim=2, rotated=True),
        random_scene(4, dim=3, rotated=True),
    ],
    ids=["six", "quad", "rot2d", "rot3d"],
)
def test_exact_matches_bisection(scene) -> None:
    g = SceneGeometry(scene)
    Y = _free_points(g, 12, 0)
    a_ex, _ = alpha_exact_batch(g, Y)
    for y, ae in zip(Y, a_ex, strict=True):
        ab = alpha_bisection(g, y, eps=1e-3)
        assert 0.0 <= ae - ab <= 1e-3 + 1e-9
        # exact alpha is feasible and (when < 1) tight
        d = g.set_distances(y, ae)
        assert d.min() >= scene.d_min
        if ae < 1:
            assert d.min() - scene.d_min < 1e-5
            assert not pi_nonempty(g, y, min(1.0, ae + 1e-4))


def test_socp_feasibility_agrees_with_distance() -> None:
    g = SceneGeometry(random_scene(5, dim=2, rotated=True))
    for y in _free_points(g, 3, 1):
        assert alpha_bisection(g, y, feasibility="socp") == alpha_bisection(g, y)


def test_lemma41_certificate_is_feasible() -> None:
    sc = random_scene(6, dim=3, rotated=True)
    g = SceneGeometry(sc)
    y = _free_points(g, 1, 2)[0]
    a, k = alpha_exact(g, y)
    if k < 0:
        pytest.skip("no binding obstacle")
    cert = lemma41_certificate(sc.workspace, y, a, sc.obstacles[k])
    F = sc.workspace.A
    h = a * sc.workspace.b + (1 - a) * F @ y
    res = cert.residuals(F, h, sc.obstacles[k].A, sc.obstacles[k].b)
    assert res["O^T mu - z"] < 1e-6 and res["F^T lambda + z"] < 1e-6
    assert res["||z|| - 1"] < 1e-9 and res["-min(lambda, mu)"] == 0.0
    assert abs(res["value"] - sc.d_min) < 1e-5


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(0.3, 2.7),
    cy=st.floats(0.3, 1.7),
    w=st.floats(0.05, 0.6),
    h=st.floats(0.05, 0.6),
    th=st.floats(0, np.pi),
    yx=st.floats(0.01, 2.99),
    yy=st.floats(0.01, 1.99),
)
def test_property_exact_vs_bisection(cx, cy, w, h, th, yx, yy) -> None:
    from safe_deepc_gym.scenes import Scene

    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2 @ R.T + [cx, cy]
    box = Polytope.from_bounds([cx - w / 2, cy - h / 2], [cx + w / 2, cy + h / 2])
    y = np.array([yx, yy])
    for obs in (Polytope.from_vertices(corners), box):
        if obs.distance_to_point(y) < 0.06:
            continue
        try:
            sc = Scene(
                Polytope.from_bounds([0, 0], [3, 2]),
                (obs,),
                y,
                Polytope.from_center_size([2.95, 1.95], 0.02),
                0.05,
            )
        except ValueError:
            continue
        g = SceneGeometry(sc)
        ae, _ = alpha_exact(g, y)
        ab = alpha_bisection(g, y, eps=1e-3)
        assert -1e-9 <= ae - ab <= 1e-3 + 1e-9
        assert g.ws.homothety(y, ae).distance_to(obs) >= 0.05 - 1e-9


def test_bad_sample_raises() -> None:
    g = SceneGeometry(get_scene("six_obstacles"))
    with pytest.raises(PlanningError, match="d_min"):
        alpha_exact(g, np.array([0.71, 0.5]))  # inside obstacle 0
    with pytest.raises(PlanningError, match="outside the workspace"):
        alpha_exact(g, np.array([-1.0, 0.5]))
