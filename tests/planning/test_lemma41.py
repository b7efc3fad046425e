"""Lemma 4.1: the certificate built from the distance QP satisfies system (7)."""

from __future__ import annotations

import pytest

from safe_deepc_gym.geometry.sets import homothety_offsets
from safe_deepc_gym.planning import SceneGeometry, alpha_exact, lemma41_certificate
from safe_deepc_gym.scenes import random_scene


def test_lemma41_certificate_is_feasible(free_points) -> None:
    sc = random_scene(6, dim=3, rotated=True)
    g = SceneGeometry(sc)
    y = free_points(g, 1, 2, draws=20)[0]
    a, k = alpha_exact(g, y)
    if k < 0:
        pytest.skip("no binding obstacle")
    cert = lemma41_certificate(sc.workspace, y, a, sc.obstacles[k])
    F = sc.workspace.A
    h = homothety_offsets(F, sc.workspace.b, y, a)
    res = cert.residuals(F, h, sc.obstacles[k].A, sc.obstacles[k].b)
    assert res["O^T mu - z"] < 1e-6 and res["F^T lambda + z"] < 1e-6
    assert res["||z|| - 1"] < 1e-9 and res["-min(lambda, mu)"] == 0.0
    assert abs(res["value"] - sc.d_min) < 1e-5
