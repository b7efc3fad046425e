"""The robot's footprint: a point, a disc (ball) or a convex polygon (polyhedron) in the body frame.

The paper treats the robot as a point ``y`` that keeps ``d_min`` from the obstacles. A body
``F`` (the set of body-frame points, placed at ``y`` with a fixed heading) keeps ``d_min`` when

    ``dist(y + F, O) = dist(y, O ⊕ (-F)) >= d_min``   and   ``y + F ⊂ Y  <=>  y in Y ⊖ F``,

so the footprint's safety is the point's safety in the *configuration-space scene*
(:func:`footprint_scene`): every obstacle grown by the Minkowski sum ``O ⊕ (-F)`` and the
workspace shrunk by the Pontryagin difference ``Y ⊖ F``. Both are exact for a convex polygon at
a fixed heading (the mecanum robot holds its heading; a box body and box obstacles stay boxes);
a disc of radius ``r`` is exact as ``d_min + r`` on the unchanged obstacles (``O ⊕ disc`` is not a
polytope) with the workspace's facets moved in by ``r``. A body that *rotates* is covered,
conservatively, by its circumscribed disc (:meth:`Footprint.bounding_disc`): the disc contains
the body at every heading, so its clearance is a lower bound of the body's, loose by at most
``r_circ - r_in`` (circumscribed minus inscribed radius).

A body keeps ``d_min`` from the workspace's walls too (the paper's point robot treats the
walls as the workspace's edge only): its clearance is ``min(dist(y + F, O), wall clearance)``
with the wall clearance ``min_i (b_i - max_{f in F} a_i^T (y + f))`` for unit facet rows
``a_i^T y <= b_i`` of ``Y`` (exact for a convex body in a convex polytope), so the planning
scene's workspace is ``Y ⊖ F`` moved in by a further ``d_min``, and its target is clipped to it.

The planner, the policy and the shield read the configuration-space scene through the env
protocol (:func:`~safe_deepc_gym.envs.protocol.planning_scene`) and need nothing else; the env's
``info["clearance"]`` / ``info["cost"]`` are of the footprint (:class:`FootprintCache`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.envs.scene_cache import SceneCache
from safe_deepc_gym.geometry import GeometryError, Polytope
from safe_deepc_gym.scenes import Scene, SceneError, clip_target

__all__ = ["Footprint", "FootprintCache", "as_footprint", "footprint_cache", "footprint_scene"]

FootprintKind = Literal["point", "disc", "polygon"]
_SPEC_HELP = ("pass footprint='point', a radius in m (a disc), 'body' (the robot's own body), a "
              "(k, n) array of body-frame vertices of a convex polygon/polyhedron, or a Footprint")


@dataclass(frozen=True, eq=False)
class Footprint:
    """A robot footprint in the body frame (build with the class methods or :func:`as_footprint`).

    Attributes
    ----------
    kind : {"point", "disc", "polygon"}
    radius : float
        The disc's radius (m); for a polygon its circumscribed radius about the body origin.
    vertices : (k, n) array or None
        The polygon's (polyhedron's) hull vertices in the body frame (m); None otherwise.
    """

    kind: FootprintKind
    radius: float = 0.0
    vertices: FloatArray | None = None

    @classmethod
    def point(cls) -> Footprint:
        """The paper's point robot."""
        return cls("point")

    @classmethod
    def disc(cls, radius: float) -> Footprint:
        """A disc (a ball in 3-D) of ``radius`` m about the body origin."""
        r = float(radius)
        if not (math.isfinite(r) and r >= 0.0):
            raise ValueError(f"a disc footprint needs a finite radius >= 0 m, got {radius!r}")
        return cls("point") if r == 0.0 else cls("disc", r)

    @classmethod
    def polygon(cls, vertices: Any) -> Footprint:
        """The convex hull of body-frame ``vertices`` (``(k, n)``, m; ``k >= n + 1``)."""
        try:
            V = np.array(vertices, dtype=np.float64)  # noqa: N806
        except (TypeError, ValueError):
            V = np.full((0, 0), np.nan)  # noqa: N806
        if V.ndim != 2 or V.shape[1] not in (2, 3) or not np.all(np.isfinite(V)):
            raise ValueError(f"polygon footprint vertices must be a finite (k, 2) or (k, 3) array,"
                             f" got {vertices!r}; {_SPEC_HELP}")
        try:
            hull = Polytope.from_vertices(V).vertices()
        except GeometryError as e:
            raise ValueError(
                f"polygon footprint {V.tolist()} is not a full-dimensional convex body ({e}); "
                "give at least n + 1 affinely independent vertices") from e
        hull.setflags(write=False)
        return cls("polygon", float(np.max(np.linalg.norm(hull, axis=1))), hull)

    @classmethod
    def box(cls, size: Any) -> Footprint:
        """The axis-aligned box of side lengths ``size`` (m) centred on the body origin."""
        s = np.asarray(size, dtype=np.float64).reshape(-1)
        if s.size not in (2, 3) or not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ValueError(f"a box footprint needs 2 or 3 side lengths > 0 m, got {size!r}")
        return cls.polygon(Polytope.from_bounds(-s / 2, s / 2).vertices())

    @property
    def dim(self) -> int | None:
        """The body's dimension (None for a point or disc: any)."""
        return None if self.vertices is None else int(self.vertices.shape[1])

    def bounding_disc(self) -> Footprint:
        """The circumscribed disc: a conservative footprint of the body at *any* heading."""
        return self if self.kind != "polygon" else Footprint.disc(self.radius)

    def inflate(self, obstacle: Polytope) -> Polytope:
        """``O ⊕ (-F)``: the centres whose body touches ``obstacle`` (exact; polygons only)."""
        if self.vertices is None:
            raise ValueError(f"inflate is for polygon footprints; a {self.kind} keeps the "
                             "obstacle and adds its radius to d_min")
        V = self.vertices  # noqa: N806
        fp = Polytope.from_vertices(V) if V.shape[0] == 2 ** V.shape[1] else None
        if obstacle.is_box and fp is not None and fp.is_box:
            (lo, hi), (flo, fhi) = obstacle.bounds, fp.bounds
            return Polytope.from_bounds(lo - fhi, hi - flo)
        pts = (obstacle.vertices()[:, None, :] - V[None, :, :]).reshape(-1, V.shape[1])
        return Polytope.from_vertices(pts)

    def shrink(self, workspace: Polytope, margin: float = 0.0) -> Polytope:
        """``Y ⊖ F`` moved in by ``margin``: the centres whose body keeps ``margin`` from the walls.

        Exact for a polytope ``Y`` (unit facet rows; ``margin=0``: the body lies in ``Y``).
        """
        A, b = workspace.A, workspace.b  # noqa: N806 - unit rows
        if self.kind == "point" and margin == 0.0:
            return workspace
        reach = (np.full(len(b), self.radius) if self.vertices is None
                 else np.max(A @ self.vertices.T, axis=1))
        try:
            return Polytope(A, b - reach - margin)
        except GeometryError as e:
            raise ValueError(f"the {self.kind} footprint (radius {self.radius:.3g} m) does not fit"
                             f" in the workspace {margin:.3g} m from its walls ({e}); use a "
                             "smaller footprint or d_min") from e

    def describe(self) -> str:
        """A short label, e.g. ``"disc r=0.2 m"``."""
        if self.kind == "polygon":
            n = 0 if self.vertices is None else len(self.vertices)
            return f"polygon of {n} vertices (r_circ={self.radius:.3g} m)"
        return "point" if self.kind == "point" else f"disc r={self.radius:.3g} m"


def as_footprint(spec: Any, *, dim: int, body: Footprint | None = None) -> Footprint:
    """The footprint named by ``spec`` (see ``_SPEC_HELP``) for a ``dim``-D env.

    Parameters
    ----------
    spec : None, "point", "body", float, (k, dim) array or Footprint
    dim : int
        The env's position dimension.
    body : Footprint, optional
        The robot's own body (``spec="body"``).

    Raises
    ------
    ValueError
        For a spec of the wrong kind or dimension, or "body" on a robot without one.
    """
    if spec is None or (isinstance(spec, str) and spec == "point"):
        fp = Footprint.point()
    elif isinstance(spec, str) and spec == "body":
        if body is None:
            raise ValueError(f"footprint='body': this robot has no body; {_SPEC_HELP}")
        fp = body
    elif isinstance(spec, Footprint):
        fp = spec
    elif isinstance(spec, int | float | np.floating | np.integer) and not isinstance(spec, bool):
        fp = Footprint.disc(float(spec))
    elif isinstance(spec, str):
        raise ValueError(f"unknown footprint {spec!r}; {_SPEC_HELP}")
    else:
        fp = Footprint.polygon(spec)
    if fp.dim is not None and fp.dim != dim:
        raise ValueError(f"the footprint is {fp.dim}-D but the env's positions are {dim}-D; "
                         f"{_SPEC_HELP}")
    return fp


def _clip_target(scene: Scene, workspace: Polytope) -> Polytope:
    """``scene.target`` cut to ``workspace`` (:func:`~safe_deepc_gym.scenes.clip_target`)."""
    if not workspace.contains(scene.start):
        raise SceneError(f"start {scene.start.tolist()} is outside the workspace {workspace}")
    target = clip_target(scene.target, workspace)
    if target is None:
        raise SceneError(f"target {scene.target} is not inside the workspace {workspace}")
    return target


def _cspace_scene(scene: Scene, fp: Footprint, d_min: float, wall: float = 0.0) -> Scene:
    """``scene`` with the footprint's grown obstacles, ``d_min`` and shrunk workspace.

    The workspace is shrunk by the footprint and ``wall`` m more; the target is clipped to it.
    """
    obstacles = (scene.obstacles if fp.vertices is None
                 else tuple(fp.inflate(o) for o in scene.obstacles))
    try:
        workspace = fp.shrink(scene.workspace, wall)
        target = _clip_target(scene, workspace)
        return Scene(workspace, obstacles, scene.start, target, d_min, scene.name)
    except (SceneError, GeometryError) as e:
        raise ValueError(
            f"the robot's {fp.describe()} footprint does not fit scene {scene.name!r}: in the "
            f"configuration space (obstacles grown by the body, workspace shrunk by it and by "
            f"d_min from the walls) {e}; "
            "move the start or the target (scene.with_start(...)), lower d_min "
            "(dataclasses.replace(scene, d_min=...)) or use a smaller footprint") from None


def footprint_scene(scene: Scene, fp: Footprint) -> Scene:
    """The configuration-space scene in which the centre's safety is the footprint's.

    ``scene`` itself for a point; for a disc of radius ``r`` the workspace shrunk by
    ``r + d_min`` and ``d_min + r``; for a polygon the obstacles ``O ⊕ (-F)``, the workspace
    ``Y ⊖ F`` moved in by ``d_min`` and ``d_min`` (all exact at a fixed heading; module
    docstring). The target is clipped to the shrunk workspace.

    Raises
    ------
    ValueError
        When the footprint does not fit the scene (start or target, with the fix).
    """
    if fp.kind == "point":
        return scene
    return _cspace_scene(scene, fp, scene.d_min + (fp.radius if fp.kind == "disc" else 0.0),
                         wall=scene.d_min)


class FootprintCache(SceneCache):
    """The env-step queries of :class:`SceneCache` for a footprint (see :func:`footprint_cache`).

    Parameters
    ----------
    cspace : Scene
        The configuration-space scene with the *physical* ``d_min`` and the workspace ``Y ⊖ F``
        (the centres whose body lies in ``Y``).
    offset : float
        Subtracted from the centre's clearance (the disc's radius; 0 for a polygon).
    """

    def __init__(self, cspace: Scene, offset: float) -> None:
        super().__init__(cspace)
        self.offset = float(offset)
        ws = cspace.workspace
        self._ws_rows = (ws.A.tolist(), ws.b.tolist())

    def obstacle_clearance(self, p: list[float]) -> float:
        """Distance (m) of the footprint at ``p`` to the nearest obstacle (0 when they touch)."""
        c = SceneCache.clearance(self, p)  # the centre's, in the grown obstacles
        return max(c - self.offset, 0.0) if self.offset else c

    def wall_clearance(self, p: list[float]) -> float:
        """Distance (m) of the footprint at ``p`` to the workspace's walls (0 on or beyond one).

        ``min_i (b_i - a_i^T p)`` over the unit rows of ``Y ⊖ F``: the body's distance to the
        complement of the convex workspace.
        """
        A, b = self._ws_rows  # noqa: N806
        best = math.inf
        for row, bi in zip(A, b, strict=True):
            s = bi - sum(a * x for a, x in zip(row, p, strict=True))
            if s < best:
                best = s
        return max(best, 0.0)

    def clearance(self, p: list[float]) -> float:
        """Distance (m) of the footprint at ``p`` to the nearest obstacle or wall."""
        return min(self.obstacle_clearance(p), self.wall_clearance(p))


def footprint_cache(scene: Scene, fp: Footprint) -> SceneCache:
    """The env's step queries (workspace, clearance, starts) of the footprint in ``scene``.

    A point gets the plain :class:`SceneCache` (the paper's walls are the workspace's edge, not
    obstacles); otherwise the clearance is the footprint's distance to the obstacles and the
    walls, "in the workspace" means the whole footprint is, and random starts keep the
    footprint ``d_min`` from both.
    """
    if fp.kind == "point":
        return SceneCache(scene)
    cache_scene = _cspace_scene(scene, fp, scene.d_min)
    return FootprintCache(cache_scene, fp.radius if fp.kind == "disc" else 0.0)
