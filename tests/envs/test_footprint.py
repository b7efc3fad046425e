"""The robot footprint: closed-form clearances, the configuration-space scene, the protocol."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.envs import env_interface, planning_scene
from safe_deepc_gym.envs.footprint import Footprint, as_footprint, footprint_scene
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, get_scene

COS30, SIN30 = math.cos(math.pi / 6), math.sin(math.pi / 6)


def _scene(d_min: float = 0.05) -> Scene:
    """A 4 m x 4 m room with one 1 m box at [2, 3]^2 and a wall obstacle at x >= 3.5."""
    return Scene(Polytope.from_bounds([0, 0], [4, 4]),
                 (Polytope.from_bounds([2, 2], [3, 3]), Polytope.from_bounds([3.5, 0], [4, 1.5])),
                 np.array([1.0, 1.0]), Polytope.from_center_size([1.0, 3.5], 0.1), d_min)


def _rotated_rect(length: float, width: float) -> np.ndarray:
    c = np.array([[-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2],
                  [-length / 2, width / 2]])
    R = np.array([[COS30, -SIN30], [SIN30, COS30]])  # noqa: N806
    return c @ R.T


def _info_at(env: gym.Env, p: list[float]) -> dict:  # type: ignore[type-arg]
    return env.reset(seed=0, options={"start": np.array(p)})[1]


def _info_after_step(env: gym.Env, p: list[float], dx: float) -> dict:  # type: ignore[type-arg]
    """Start 0.1 m from ``p`` along x and drive there in one step (y+ = y + 0.1 u)."""
    env.reset(seed=0, options={"start": np.array([p[0] - 0.1 * dx, p[1]])})
    return env.step(np.array([dx, 0.0]))[4]


def test_disc_near_box_closed_form() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(0.25), footprint=0.3)
    assert _info_at(env, [1.5, 2.5])["clearance"] == pytest.approx(0.2, abs=1e-12)  # facet
    assert _info_at(env, [1.5, 2.5])["cost"] == 1.0  # 0.2 < d_min = 0.25
    d = math.hypot(0.5, 0.5) - 0.3  # the box's corner
    info = _info_at(env, [1.5, 1.5])
    assert info["clearance"] == pytest.approx(d, abs=1e-12)
    assert info["cost"] == 0.0 and not info["collision"]
    info = _info_after_step(env, [1.8, 2.5], 1.0)  # the disc overlaps the box
    assert info["clearance"] == 0.0 and info["collision"] and info["cost"] == 1.0
    with pytest.raises(ValueError, match="inside obstacle 0"):  # a start in collision
        _info_at(env, [1.8, 2.5])
    assert _info_after_step(env, [0.29, 1.0], -1.0)["collision"]  # the disc leaves the room
    info = _info_after_step(env, [0.31, 1.0], -1.0)  # 1 cm from the wall x = 0: too close
    assert info["clearance"] == pytest.approx(0.01, abs=1e-12)
    assert info["cost"] == 1.0 and not info["collision"]
    info = _info_after_step(env, [0.56, 1.0], -1.0)  # 0.26 m >= d_min from the wall
    assert info["clearance"] == pytest.approx(0.26, abs=1e-12) and info["cost"] == 0.0


def test_rotated_rectangle_near_walls_closed_form() -> None:
    fp = Footprint.polygon(_rotated_rect(0.4, 0.2))
    half_x = 0.2 * COS30 + 0.1 * SIN30  # the rotated rectangle's reach along x
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(0.05), footprint=fp)
    # the wall obstacle x >= 3.5 (y <= 1.5): a corner of the body is nearest
    info = _info_at(env, [3.0, 0.75])
    assert info["clearance"] == pytest.approx(3.5 - 3.0 - half_x, abs=1e-9)
    # the workspace wall x = 0: inside iff the corner is, d_min clear iff the corner is d_min in
    info = _info_after_step(env, [half_x + 1e-3, 1.0], -1.0)
    assert info["clearance"] == pytest.approx(1e-3, abs=1e-9)
    assert info["cost"] == 1.0 and not info["collision"]
    info = _info_after_step(env, [half_x + 0.06, 1.0], -1.0)
    assert info["clearance"] == pytest.approx(0.06, abs=1e-9) and info["cost"] == 0.0
    info = _info_after_step(env, [half_x - 1e-3, 1.0], -1.0)
    assert info["cost"] == 1.0 and info["collision"]
    with pytest.raises(ValueError, match="outside the workspace"):
        _info_at(env, [half_x - 1e-3, 1.0])
    assert fp.radius == pytest.approx(math.hypot(0.2, 0.1))


def test_box_body_is_exact_and_stays_a_box() -> None:
    fp = Footprint.box([0.5, 0.4])
    grown = fp.inflate(Polytope.from_bounds([2, 2], [3, 3]))
    assert grown.is_box
    np.testing.assert_allclose(grown.bounds[0], [1.75, 1.8])
    np.testing.assert_allclose(grown.bounds[1], [3.25, 3.2])
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(), footprint=fp)
    # the body's corner (1.75, 1.7) to the box's corner (2, 2)
    assert _info_at(env, [1.5, 1.5])["clearance"] == pytest.approx(math.hypot(0.25, 0.3))


def _segment_distance(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:  # noqa: N803
    t = np.clip((P - a) @ (b - a) / float((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * (b - a)), axis=1)


def test_polygon_distance_matches_a_sampled_boundary() -> None:
    """dist(y + F, O) = dist(y, O (+) -F) against a dense sampling of the body's boundary."""
    V = _rotated_rect(0.5, 0.3)  # noqa: N806
    fp = Footprint.polygon(V)
    T = np.array([[2, 2], [3, 2.2], [2.6, 3.1]])  # noqa: N806 - a rotated triangle
    grown = fp.inflate(Polytope.from_vertices(T))
    t = np.linspace(0, 1, 2000)[:, None]
    rim = np.vstack([V[i] + t * (V[(i + 1) % 4] - V[i]) for i in range(4)])
    for y in np.random.default_rng(0).uniform([0.5, 0.5], [1.6, 1.6], size=(5, 2)):
        brute = min(float(np.min(_segment_distance(rim + y, T[i], T[(i + 1) % 3])))
                    for i in range(3))
        assert grown.distance_to_point(y) == pytest.approx(brute, abs=1e-3)


def test_point_footprint_is_the_paper() -> None:
    env = gym.make("SafeDeePC-Mecanum-v0")
    base = env.unwrapped
    assert base.footprint.kind == "point" and planning_scene(env) is base.scene
    ref = gym.make("SafeDeePC-Mecanum-v0", footprint="point")
    assert _info_at(env, [0.3, 0.3]).keys() == _info_at(ref, [0.3, 0.3]).keys()


def test_mecanum_body_needs_a_fitting_start() -> None:
    with pytest.raises(ValueError, match=r"does not fit scene 'mecanum_lab'.*start \[0.1, 0.1\]"):
        gym.make("SafeDeePC-Mecanum-v0", footprint="body")
    sc = dataclasses.replace(get_scene("mecanum_lab").with_start((0.3, 0.25)), d_min=0.02)
    env = gym.make("SafeDeePC-Mecanum-v0", footprint="body", scene=sc)
    ps = planning_scene(env)
    # Y ⊖ F moved in by d_min = 0.02 m: the body keeps d_min from the walls too
    np.testing.assert_allclose(ps.workspace.bounds[0], [0.27, 0.22])
    np.testing.assert_allclose(ps.workspace.bounds[1], [3.33, 1.28])
    assert all(o.is_box for o in ps.obstacles) and ps.d_min == 0.02
    assert _info_at(env, [0.3, 0.25])["clearance"] == pytest.approx(0.05)  # body to block 1


def test_disc_plans_with_d_min_plus_radius() -> None:
    sc = _scene(0.05)
    ps = footprint_scene(sc, Footprint.disc(0.2))
    assert ps.d_min == pytest.approx(0.25) and ps.obstacles == sc.obstacles
    np.testing.assert_allclose(ps.workspace.bounds[0], [0.25, 0.25])  # r + d_min
    assert Footprint.polygon(_rotated_rect(0.4, 0.2)).bounding_disc().kind == "disc"


def test_random_starts_keep_the_footprint_clear() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(0.1), footprint=0.3)
    for s in range(20):
        info = env.reset(seed=s, options={"random_start": True})[1]
        assert info["clearance"] >= 0.1 and info["cost"] == 0.0


@pytest.mark.parametrize("spec, match", [
    ("body", "has no body"), ("wheel", "unknown footprint"), (-0.1, "radius >= 0"),
    ([[0, 0], [1, 0]], "not a full-dimensional"), ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                   "3-D but the env's positions are 2-D"),
])
def test_bad_footprints_are_named(spec: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("SafeDeePC-Workspace2D-v0", footprint=spec)


def test_protocol_reads_the_footprint() -> None:
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(), footprint=0.2)
    iface = env_interface(env)
    assert iface.footprint.kind == "disc" and iface.planning_scene.d_min == pytest.approx(0.25)
    assert env_interface(env, footprint="point").planning_scene is iface.scene
    assert as_footprint(None, dim=2).kind == "point"


def test_user_env_with_only_a_footprint_attribute() -> None:
    class Bare:
        scene = _scene(0.05)
        footprint = 0.1

    assert planning_scene(Bare()).d_min == pytest.approx(0.15)


def test_box_body_wall_clearance_closed_form() -> None:
    """Near the corner (0, 0): the body's clearance is its smaller gap to the two walls."""
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(0.05),
                   footprint=Footprint.box([0.5, 0.4]))
    info = _info_at(env, [0.35, 0.23])  # body [0.1, 0.6] x [0.03, 0.43]
    assert info["clearance"] == pytest.approx(0.03, abs=1e-12) and info["cost"] == 1.0
    info = _info_at(env, [0.4, 0.5])  # gaps 0.15 (x) and 0.3 (y); the box obstacle is farther
    assert info["clearance"] == pytest.approx(0.15, abs=1e-12) and info["cost"] == 0.0


def test_point_walls_are_the_edge_only() -> None:
    """The paper's point robot: a start 1 cm from the wall has the obstacles' clearance."""
    env = gym.make("SafeDeePC-Workspace2D-v0", scene=_scene(0.05))
    info = _info_at(env, [0.01, 1.0])
    assert info["clearance"] == pytest.approx(math.hypot(1.99, 1.0)) and info["cost"] == 0.0


def test_planning_target_is_clipped_to_the_shrunk_workspace() -> None:
    """A target within d_min of the wall: the planning scene's target is the part inside."""
    sc = Scene(Polytope.from_bounds([0, 0], [4, 4]), (), np.array([1.0, 1.0]),
               Polytope.from_bounds([3.55, 1.0], [3.75, 1.2]), 0.05)
    ps = footprint_scene(sc, Footprint.box([0.5, 0.4]))  # Y ⊖ F ⊖ d_min: x <= 3.70
    np.testing.assert_allclose(ps.target.bounds[0], [3.55, 1.0])
    np.testing.assert_allclose(ps.target.bounds[1], [3.70, 1.2])
    with pytest.raises(ValueError, match="does not fit"):  # no part of the target is left
        outside = Polytope.from_bounds([3.72, 1.0], [3.75, 1.2])
        footprint_scene(dataclasses.replace(sc, target=outside), Footprint.box([0.5, 0.4]))
