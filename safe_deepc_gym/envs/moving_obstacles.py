"""Obstacles that move during an episode (the ground envs' ``moving_obstacles=`` option).

Each moving obstacle is a polytope ``O_j`` translated by an offset ``c_j(t)``: the obstacle at
step ``t`` is ``O_j + c_j(t)``. The offsets move at constant velocity ``v_j`` and reflect at the
walls and at the static obstacles (the motion of a person or a cart that does not react to the
robot), one sampling period ``dt`` at a time:

* a wall: the axis-aligned bounding box of ``O_j + c_j`` keeps the *gap* ``g`` from the walls
  of the workspace's bounding box; a step that would come closer is mirrored at ``g`` and the
  velocity component flips;
* a static obstacle or another moving one: a step whose bounding box would come within ``g`` of
  its bounding box is not taken (the obstacle stays) and the velocity components along which
  it would come closer flip (the obstacles move in turn, so the rule is deterministic).

The gap ``g = d_min + 2 r + 0.02`` m (``r`` the footprint's circumscribed radius, 0 for a
point) leaves a robot pinned against a wall or an obstacle room to stay clear of the moving one:
an obstacle never drives into a pocket or a passage too narrow for the robot to let it pass.

The motion is deterministic after the reset, so :meth:`MovingObstacles.predict` (the same rule
applied ahead of time) is the true future of the obstacles: the prediction a robot may use.
``info["clearance"]``, ``"cost"`` and ``"collision"`` count the obstacles at their true current
positions, for the robot's footprint (the obstacle grown by the body, ``O ⊕ (-F)``, or the
disc's radius subtracted; :mod:`~safe_deepc_gym.envs.footprint`).

Spec (``moving_obstacles=``):

* an integer ``n >= 0``: ``n`` square boxes drawn at every reset from the env's seeded
  ``np_random``: side 10 % of the workspace's smaller extent, speed uniform in
  ``[0.5, 1] * max_speed`` in a uniform direction, placed in free space at least
  ``d_min + 0.5`` m from the robot's start; ``max_speed`` = half the robot's top speed (the
  largest ``|u|_2`` of the input set ``U``, 0.5 m/s for ``|v_x| + |v_y| <= 1``);
* a dict ``{"count": n, "max_speed": m/s, "size": m}`` (any key may be left out);
* a list of dicts ``{"obstacle": Polytope, "velocity": [v_x, v_y]}``: these obstacles, starting
  where they are, with these velocities (m/s), at every reset.

Each step with a cost also gets a cause, ``info["cost_cause"]`` (:meth:`MovingObstacles.cause`):
``"robot"`` when the robot's own move made it too close (the obstacles held where they were
before the step, the robot's new position is closer than ``d_min`` and closer than its old
one), else ``"obstacle"`` (an obstacle drove at a robot that held still or moved away).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.envs.footprint import Footprint
from safe_deepc_gym.geometry import Polytope

__all__ = ["MovingObstacles", "box_distance", "robot_speed"]

_HELP = ("pass moving_obstacles=<int >= 0>, a dict {'count': int, 'max_speed': m/s, 'size': m}, "
         "or a list of dicts {'obstacle': Polytope, 'velocity': [v_x, v_y]}")
#: Distance (m) beyond d_min that drawn obstacles keep from the robot's start.
START_GAP = 0.5
#: Room (m) beyond ``d_min`` + the body's width that obstacles keep from walls and obstacles.
GAP_EXTRA = 0.02
_DRAWS = 10_000


def robot_speed(input_set: Polytope) -> float:
    """The robot's top speed: the largest ``|u|_2`` over the input set (its vertices), m/s."""
    return float(np.max(np.linalg.norm(input_set.vertices(), axis=1)))


def box_distance(p: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Distances of ``p`` (n,) to the boxes ``[lo_j, hi_j]`` (rows of (m, n) arrays)."""
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.sqrt(np.einsum("ij,ij->i", gap, gap))  # type: ignore[no-any-return]


def _check_number(name: str, v: Any, lo: float, spec: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) or not (
            math.isfinite(float(v)) and float(v) > lo):
        raise ValueError(f"moving_obstacles: {name}={v!r} in {spec!r} must be a finite number "
                         f"> {lo}; {_HELP}")
    return float(v)


class MovingObstacles:
    """The moving obstacles of one env: their spec, state, motion, prediction and clearance.

    Parameters
    ----------
    spec : None, int, dict or list of dicts
        See the module docstring; ``None`` or ``0``: no moving obstacles (``bool(self)`` False).
    dim : int
        The env's position dimension (2: the ground robots).
    dt : float
        The sampling period (s).
    input_set : Polytope
        The robot's input set ``U`` of velocities: drawn obstacles move at most half of its
        top speed (:func:`robot_speed`).
    footprint : Footprint
        The robot's body: the clearance is the body's.

    Raises
    ------
    ValueError
        For a bad spec, naming the value and the accepted forms.
    """

    def __init__(self, spec: Any, dim: int, dt: float, input_set: Polytope,
                 footprint: Footprint) -> None:
        self.dim, self.dt, self.footprint = int(dim), float(dt), footprint
        self.count, self.size = 0, None  # type: tuple[int, float | None]
        self.max_speed = 0.5 * robot_speed(input_set) if spec is not None else 0.0
        self._fixed: list[tuple[Polytope, FloatArray]] = []
        if spec is None:
            pass
        elif isinstance(spec, bool):
            raise ValueError(f"moving_obstacles={spec!r} is not a count; {_HELP}")
        elif isinstance(spec, int | np.integer):
            if spec < 0:
                raise ValueError(f"moving_obstacles={spec!r} must be >= 0; {_HELP}")
            self.count = int(spec)
        elif isinstance(spec, Mapping):
            self._read_dict(spec)
        elif isinstance(spec, Sequence) and not isinstance(spec, str):
            self._fixed = [self._read_item(it) for it in spec]
            self.count = len(self._fixed)
        else:
            raise ValueError(f"moving_obstacles={spec!r} is not understood; {_HELP}")
        self.shapes: list[Polytope] = []
        self.offsets = np.zeros((0, self.dim))
        self.velocities = np.zeros((0, self.dim))
        self._cache: tuple[list[FloatArray], list[FloatArray]] = ([], [])

    def _read_dict(self, spec: Mapping[str, Any]) -> None:
        unknown = sorted(set(spec) - {"count", "max_speed", "size"})
        if unknown:
            raise ValueError(f"moving_obstacles: unknown key(s) {unknown} in {dict(spec)!r}; "
                             f"{_HELP}")
        n = spec.get("count", 2)
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ValueError(f"moving_obstacles: count={n!r} must be an integer >= 0; {_HELP}")
        self.count = int(n)
        if "max_speed" in spec:
            self.max_speed = _check_number("max_speed", spec["max_speed"], 0.0, dict(spec))
        if "size" in spec:
            self.size = _check_number("size", spec["size"], 0.0, dict(spec))

    def _read_item(self, it: Any) -> tuple[Polytope, FloatArray]:
        ob = it.get("obstacle") if isinstance(it, Mapping) else None
        v = it.get("velocity") if isinstance(it, Mapping) else None
        try:
            vel = np.asarray(v, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            vel = np.full(0, np.nan)
        if (not isinstance(ob, Polytope) or ob.dim != self.dim or vel.shape != (self.dim,)
                or not np.all(np.isfinite(vel))):
            raise ValueError(f"moving_obstacles: invalid entry {it!r}; {_HELP} (a "
                             f"{self.dim}-D Polytope and {self.dim} finite velocities)")
        return ob, vel

    def __bool__(self) -> bool:
        return self.count > 0

    # ------------------------------------------------------------------ episode
    def reset(self, scene: Any, start: FloatArray, rng: np.random.Generator) -> None:
        """New obstacles (drawn from ``rng``, or the fixed ones) for an episode from ``start``."""
        if not self:
            return
        self._scene = scene
        wlo, whi = scene.workspace.bounds
        self._wlo, self._whi = np.asarray(wlo, dtype=float), np.asarray(whi, dtype=float)
        st = [o.bounds for o in scene.obstacles]
        self._slo = np.array([b[0] for b in st], dtype=float).reshape(-1, self.dim)
        self._shi = np.array([b[1] for b in st], dtype=float).reshape(-1, self.dim)
        #: the room (m) the obstacles keep from walls, static obstacles and each other
        self.gap = float(scene.d_min) + 2.0 * self.footprint.radius + GAP_EXTRA
        if self._fixed:
            shapes = [ob for ob, _ in self._fixed]
            offsets = np.zeros((self.count, self.dim))
            vel = np.array([v for _, v in self._fixed])
            self._set_boxes(shapes)
            for k in range(self.count):
                if self._blocked(k, offsets[k], offsets, k) or not self._in_walls(k, offsets[k]):
                    raise ValueError(
                        f"moving_obstacles: obstacle {k} {shapes[k]} is closer than the gap "
                        f"{self.gap:.3g} m (d_min + the body + {GAP_EXTRA} m) to a wall, a "
                        f"static obstacle or another moving one of scene {scene.name!r}; "
                        "move it away")
        else:
            shapes, offsets, vel = self._draw(scene, np.asarray(start, dtype=float), rng)
        self.shapes = shapes
        fp = self.footprint
        #: the obstacles in the robot's configuration space (grown by a polygon body)
        self.cspace_shapes = [fp.inflate(s) if fp.vertices is not None else s for s in shapes]
        self._clo = np.array([s.bounds[0] for s in self.cspace_shapes], dtype=float)
        self._chi = np.array([s.bounds[1] for s in self.cspace_shapes], dtype=float)
        self._cbox = all(s.is_box for s in self.cspace_shapes)
        self._radius = fp.radius if fp.kind == "disc" else 0.0
        self.offsets, self.velocities = offsets, vel
        self._prev = offsets.copy()
        self._cache = ([], [])

    def _set_boxes(self, shapes: list[Polytope]) -> None:
        self._lo = np.array([s.bounds[0] for s in shapes], dtype=float).reshape(-1, self.dim)
        self._hi = np.array([s.bounds[1] for s in shapes], dtype=float).reshape(-1, self.dim)

    def _draw(self, scene: Any, start: FloatArray, rng: np.random.Generator
              ) -> tuple[list[Polytope], FloatArray, FloatArray]:
        ext = self._whi - self._wlo
        side = self.size if self.size is not None else 0.1 * float(np.min(ext))
        half = np.full(self.dim, 0.5 * side)
        shapes = [Polytope.from_bounds(-half, half) for _ in range(self.count)]
        self._set_boxes(shapes)
        lo, hi, g = -half, half, self.gap
        offsets, vel = np.zeros((self.count, self.dim)), np.zeros((self.count, self.dim))
        keep = float(scene.d_min) + START_GAP + self.footprint.radius
        for j in range(self.count):
            for _ in range(_DRAWS if side + 2 * g < float(np.min(ext)) else 0):
                c = rng.uniform(self._wlo + g - lo, self._whi - g - hi)
                if (float(box_distance(start, (lo + c)[None], (hi + c)[None])[0]) >= keep
                        and not self._blocked(j, c, offsets, j)):
                    break
            else:
                raise ValueError(f"moving_obstacles: no free place for a {side:.3g} m obstacle "
                                 f"{keep:.3g} m from the start and {g:.3g} m from the walls and "
                                 f"obstacles in scene {scene.name!r}; pass fewer or smaller "
                                 "ones (moving_obstacles={'count': ..., 'size': ...})")
            ang = rng.uniform(0.0, 2.0 * math.pi)
            speed = self.max_speed * rng.uniform(0.5, 1.0)
            d = np.zeros(self.dim)
            d[:2] = (math.cos(ang), math.sin(ang))
            offsets[j], vel[j] = c, speed * d
        return shapes, offsets, vel

    def _in_walls(self, j: int, c: FloatArray) -> bool:
        lo, hi = self._lo[j] + c, self._hi[j] + c
        return bool(np.all(lo >= self._wlo + self.gap - 1e-12)
                    and np.all(hi <= self._whi - self.gap + 1e-12))

    def _blocked(self, j: int, c: FloatArray, others: FloatArray, n_others: int | None = None
                 ) -> bool:
        """Whether obstacle ``j`` at ``c`` is within the gap of a static or another moving box.

        ``others`` are the moving obstacles' offsets (the first ``n_others`` placed so far).
        """
        g = self.gap
        lo, hi = self._lo[j] + c, self._hi[j] + c
        if len(self._slo) and np.any(np.all((lo < self._shi + g) & (hi > self._slo - g), axis=1)):
            return True
        for i in range(len(others) if n_others is None else n_others):
            if i != j and bool(np.all((lo < self._hi[i] + others[i] + g)
                                      & (hi > self._lo[i] + others[i] - g))):
                return True
        return False

    def _advance(self, c: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """One step of every obstacle, in turn (the reflection rule of the module docstring)."""
        c, v = c.copy(), v.copy()
        g = self.gap
        for j in range(len(c)):
            new, vj = c[j] + v[j] * self.dt, v[j].copy()
            lo_w, hi_w = self._wlo + g - self._lo[j], self._whi - g - self._hi[j]  # offsets
            below, above = new < lo_w, new > hi_w
            new = np.where(below, 2 * lo_w - new, np.where(above, 2 * hi_w - new, new))
            vj = np.where(below | above, -vj, vj)
            new = np.clip(new, lo_w, hi_w)
            if self._blocked(j, new, c):
                # stay, and flip the components along which the step comes too close
                for k in range(self.dim):
                    trial = c[j].copy()
                    trial[k] = new[k]
                    if self._blocked(j, trial, c):
                        vj[k] = -vj[k]
                if np.array_equal(vj, v[j]):
                    vj = -vj
                new = c[j]
            c[j], v[j] = new, vj
        return c, v

    def step(self) -> None:
        """Move the obstacles by one sampling period."""
        if self:
            self._prev = self.offsets
            self.offsets, self.velocities = self._advance(self.offsets, self.velocities)

    def predict(self, steps: int) -> FloatArray:
        """Offsets at ``t, t+1, ..., t+steps``, shape ``(steps + 1, n, dim)`` (exact: see above).

        The motion is deterministic, so the prediction of the step before, shifted by one,
        is reused when it starts where the obstacles are now (one new step per env step).
        """
        steps = int(steps)
        cs, vs = self._cache
        if not (len(cs) > 1 and np.array_equal(cs[1], self.offsets)
                and np.array_equal(vs[1], self.velocities)):
            cs, vs = [self.offsets], [self.velocities]
        else:
            cs, vs = cs[1:], vs[1:]
        cs, vs = cs[: steps + 1], vs[: steps + 1]
        while len(cs) < steps + 1:
            c, v = self._advance(cs[-1], vs[-1])
            cs.append(c)
            vs.append(v)
        self._cache = (cs, vs)
        return np.array(cs)

    def polytopes(self, offsets: FloatArray | None = None) -> list[Polytope]:
        """The obstacles at ``offsets`` (default: now), as polytopes in the scene's frame."""
        c = self.offsets if offsets is None else offsets
        return [s.translate(cj) for s, cj in zip(self.shapes, c, strict=True)]

    @property
    def centers(self) -> FloatArray:
        """The obstacles' bounding-box centres now (m)."""
        return 0.5 * (self._lo + self._hi) + self.offsets if self else self.offsets

    # ------------------------------------------------------------------ clearance
    def cspace_distances(self, p: FloatArray, offsets: FloatArray | None = None) -> FloatArray:
        """Distances of the centre ``p`` to the configuration-space obstacles at ``offsets``."""
        c = self.offsets if offsets is None else offsets
        if self._cbox:
            return box_distance(p, self._clo + c, self._chi + c)
        return np.array([float(s.distance_to_point(p - cj))
                         for s, cj in zip(self.cspace_shapes, c, strict=True)])

    def clearance(self, p: Sequence[float], offsets: FloatArray | None = None) -> float:
        """The footprint's distance (m) to the nearest moving obstacle (``inf`` without any)."""
        if not self:
            return math.inf
        d = float(np.min(self.cspace_distances(np.asarray(p, dtype=float), offsets)))
        return max(d - self._radius, 0.0) if self._radius else d

    def amend(self, info: dict[str, Any], p: list[float], prev_p: list[float],
              static_clearance: Any, d_min: float, in_ws: bool) -> None:
        """Count the moving obstacles in ``info`` (clearance, cost, collision, cause, poses)."""
        c = min(float(info["clearance"]), self.clearance(p))
        info["clearance"] = c
        info["cost"] = 0.0 if (in_ws and c >= d_min) else 1.0
        info["collision"] = (not in_ws) or c <= 0.0
        info["cost_cause"] = (None if not info["cost"] else self.cause(
            p, prev_p, static_clearance, d_min, in_ws))
        info["moving_obstacles"] = {"centers": self.centers.copy(),
                                    "velocities": self.velocities.copy()}

    def cause(self, p: list[float], prev_p: list[float], static_clearance: Any, d_min: float,
              in_ws: bool) -> str:
        """``"robot"`` or ``"obstacle"`` for a cost step (module docstring)."""
        if not in_ws:
            return "robot"
        held = min(float(static_clearance(p)), self.clearance(p, self._prev))
        before = min(float(static_clearance(prev_p)), self.clearance(prev_p, self._prev))
        return "robot" if held < d_min and held < before - 1e-12 else "obstacle"
