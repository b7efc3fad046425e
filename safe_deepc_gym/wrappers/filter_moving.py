"""The safety filter against moving obstacles: swept safe sets and an evading recovery.

An env with moving obstacles (``env.unwrapped.moving_obstacles``,
:mod:`~safe_deepc_gym.envs.moving_obstacles`) predicts their offsets over any number of steps.
At every step ``t`` the filter's sets avoid, besides the static obstacles, every moving
obstacle (in the robot's configuration space) *swept* over its predicted positions at
``t, t+1, ..., t+L`` with the look-ahead ``L = N + lookahead`` (default ``lookahead = N``):

* the swept region is covered by the union of the bounding boxes of ``segment``-step windows
  of the path (for a polytope ``{A x <= b}`` translated by ``c_k``, ``{A x <= b + max_k A c_k}``
  per window); it contains the obstacle at every step of the window, so one time-invariant set
  for all ``N`` predicted positions is safe at every step of the horizon (conservative, and
  the filter QP keeps its structure: only ``h`` changes);
* the terminal equilibrium is the plan's last position, held from ``t+N`` on: the set keeps it
  clear of the obstacles until ``t+L``, so a plan certified at ``t`` stays safe for ``L - N``
  steps after its end, and the fallback chain (the plan shifted by its age, then the stop) stays
  safe while it lasts (noise-free data and the env's exact prediction);
* the active set is dropped when it is no longer clear of the newly swept region
  (:meth:`MovingGuard.update`); a robot inside the swept region (an obstacle will come within
  ``d_min + margin`` of it within ``L`` steps) has no safe set and gets the **evading**
  recovery input (:meth:`MovingGuard.recovery_input`): the max-min LP of
  :func:`~safe_deepc_gym.wrappers.filter_recovery.recovery_input` whose rows for horizon step
  ``k`` are tangent lower bounds of the distance to each obstacle at its predicted position at
  ``t+k`` (and to the obstacle at ``t+N..t+L`` for the held terminal position), linearised
  twice (minorise-maximise: a tangent of the convex distance is a global lower bound, tight at
  the linearisation point) from the current position and from points beside the nearest
  obstacle's path; the plan with the most true room wins.

What is not guaranteed: safety beyond the look-ahead of a robot that has stopped (an obstacle
may drive at it; the recovery then evades, and the env attributes the cost steps,
``info["cost_cause"]``), and a robot cornered by an obstacle that leaves it no room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_qp import FilterQP
from safe_deepc_gym.envs.protocol import planning_scene
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.geometry.normal_form import box_bounds
from safe_deepc_gym.wrappers.filter_recovery import _linprog, room, room_constraints
from safe_deepc_gym.wrappers.safe_sets import BoxSetGrower

__all__ = ["MovingGuard", "ObstacleView", "moving_guard", "swept_obstacles"]

#: Room (m) the evading plan keeps from each wall: ``min(WALL_KEEP, half the current room)``,
#: at least ``WALL_KEEP_MIN`` (above the LP's feasibility tolerance, 1e-7).
WALL_KEEP, WALL_KEEP_MIN = 1e-3, 1e-6


@dataclass(frozen=True, eq=False)
class ObstacleView:
    """The obstacles the filter's sets avoid at one step: the fields of a Scene that sets use.

    Not a :class:`~safe_deepc_gym.scenes.Scene`: the swept obstacles may cover the start or the
    target, which a Scene forbids.
    """

    workspace: Polytope
    obstacles: tuple[Polytope, ...]
    d_min: float
    name: str | None = None

    @property
    def dim(self) -> int:
        """Dimension of the positions."""
        return self.workspace.dim

    def clearance(self, y: Any) -> float:
        """Distance (m) of ``y`` to the nearest obstacle (``inf`` without obstacles)."""
        p = np.asarray(y, dtype=np.float64)
        return min((float(o.distance_to_point(p)) for o in self.obstacles), default=math.inf)


def swept_obstacles(moving: Any, offsets: FloatArray, segment: int) -> list[Polytope]:
    """Polytopes covering each c-space moving obstacle over ``offsets`` (steps, n, dim).

    One polytope per obstacle and window of ``segment`` consecutive offsets (the windows
    overlap by one step): ``{A x <= b + max_k A c_k}`` of its shape ``{A x <= b}``.
    """
    out = []
    n_t = offsets.shape[0]
    starts = list(range(0, max(n_t - 1, 1), max(int(segment), 1)))
    for j, shape in enumerate(moving.cspace_shapes):
        A, b = shape.A, shape.b  # noqa: N806
        for s in starts:
            c = offsets[s: min(s + segment + 1, n_t), j]
            if shape.is_box:  # the same set, without the general polytope's checks
                lo, hi = shape.bounds
                out.append(Polytope.from_bounds(lo + np.min(c, axis=0), hi + np.max(c, axis=0)))
            else:
                out.append(Polytope(A, b + np.max(c @ A.T, axis=0)))
    return out


class _StaticObstacle(Polytope):
    """A static obstacle whose vertices are computed once (the sets are rebuilt every step)."""

    def __init__(self, ob: Polytope) -> None:
        self._set(np.asarray(ob.A, dtype=np.float64), np.asarray(ob.b, dtype=np.float64))
        self._vertices = ob.vertices()

    def vertices(self) -> FloatArray:
        """The obstacle's vertices (a copy)."""
        return self._vertices.copy()


class MovingGuard:
    """Keeps the filter's sets clear of the predicted motion and evades when none is safe.

    Parameters
    ----------
    moving : MovingObstacles
        The env's moving obstacles (``env.unwrapped.moving_obstacles``).
    N : int
        The filter's horizon.
    lookahead : int, optional
        Steps beyond ``N`` the sets look ahead (default ``N``).
    segment : int
        Steps per swept window (module docstring).
    """

    def __init__(self, moving: Any, N: int, lookahead: int | None = None,  # noqa: N803
                 segment: int = 5) -> None:
        self.moving, self.N = moving, int(N)
        self.lookahead = self.N if lookahead is None else int(lookahead)
        self.segment = int(segment)
        if self.lookahead < 0 or self.segment < 1:
            raise ValueError(f"lookahead must be >= 0 and segment >= 1, got {lookahead!r} and "
                             f"{segment!r}")
        self.static: Any = None
        self._obstacles: tuple[Polytope, ...] = ()
        self.pred = np.zeros((0, 0, 0))
        self.dropped = 0  # active sets dropped because the swept region reached them
        self.last_plan: tuple[FloatArray, FloatArray] = (np.zeros((0, 0)), np.zeros((0, 0)))

    @property
    def steps(self) -> int:
        """The look-ahead ``L = N + lookahead`` (steps)."""
        return self.N + self.lookahead

    def update(self, filt: Any) -> None:
        """Give ``filt`` (a SafetyFilter) the obstacles swept from now to ``t + L``."""
        if not self.moving:
            return
        static = planning_scene(filt.env.unwrapped)
        if static is not self.static:
            self._obstacles = tuple(o if o.is_box else _StaticObstacle(o)
                                    for o in static.obstacles)
        self.static = static
        self.pred = self.moving.predict(self.steps)
        swept = swept_obstacles(self.moving, self.pred, self.segment)
        box = isinstance(filt.sets.grower, BoxSetGrower)
        if box:
            swept = [o if o.is_box else Polytope.from_bounds(*o.bounds) for o in swept]
        view = ObstacleView(static.workspace, (*self._obstacles, *swept), float(static.d_min),
                            static.name)
        sets = filt.sets
        h = sets.h
        sets.set_scene(view)
        if not np.array_equal(np.asarray(sets.grower.F), sets.F):
            raise ValueError("the swept obstacles changed the safe sets' normals F")
        filt.scene = view
        if h is not None and not self._clear(sets, h, swept, box):
            sets.reset()
            self.dropped += 1

    def _clear(self, sets: Any, h: FloatArray, swept: list[Polytope], box: bool) -> bool:
        """Whether the set ``{F y <= h}`` keeps ``d_min + margin`` from every swept obstacle."""
        need = float(self.static.d_min) + sets.margin - 1e-9
        if box:
            bb = box_bounds(sets.F, h)
            if bb is not None:
                lo, hi = bb
                for o in swept:
                    olo, ohi = o.bounds
                    gap = np.maximum(np.maximum(olo - hi, lo - ohi), 0.0)
                    if float(np.sqrt(gap @ gap)) < need:
                        return False
                return True
        S = Polytope(sets.F, h)  # noqa: N806
        return all(S.distance_to(o) >= need for o in swept)

    # ------------------------------------------------------------------ recovery
    def _nearest(self, j: int, c: FloatArray, y: FloatArray) -> tuple[FloatArray, float]:
        """Nearest point of c-space obstacle ``j`` at offset ``c`` to ``y``, and the distance."""
        s = self.moving.cspace_shapes[j]
        if s.is_box:
            lo, hi = s.bounds
            q = np.clip(y, lo + c, hi + c)
        else:
            q = np.asarray(s.project(y - c), dtype=np.float64) + c
        return q, float(np.linalg.norm(y - q))

    def _support(self, j: int, c: FloatArray, n: FloatArray) -> float:
        V = self.moving.cspace_shapes[j].vertices()  # noqa: N806
        return float(np.max(V @ n) + n @ c)

    def _moving_rows(self, lin: FloatArray) -> list[tuple[int, FloatArray, float]]:
        """Rows ``t_k <= n^T y_k + off`` (lower bounds of ``dist - d_min``), linearised at lin."""
        rows = []
        d_min = float(self.static.d_min)
        L = self.pred.shape[0] - 1  # noqa: N806
        for k in range(1, self.N + 1):
            y = lin[k - 1]
            times = [k] if k < self.N else list(range(self.N, L + 1))
            for j in range(len(self.moving.cspace_shapes)):
                for m in times:
                    c = self.pred[m, j]
                    q, d = self._nearest(j, c, y)
                    if d > 1e-9:
                        n = (y - q) / d
                        off = -float(n @ q)
                    else:  # inside: the direction away from the obstacle's centre
                        ctr = 0.5 * np.add(*self.moving.cspace_shapes[j].bounds) + c
                        n = y - ctr
                        nn = float(np.linalg.norm(n))
                        n = n / nn if nn > 1e-9 else np.eye(y.size)[0]
                        off = -self._support(j, c, n)
                    rows.append((k - 1, n, off - d_min))
        return rows

    def _true_room(self, Y: FloatArray, cap: float) -> float:  # noqa: N803
        """``sum_k min(cap, room of y_k)`` with the true distances at the predicted times."""
        L = self.pred.shape[0] - 1  # noqa: N806
        d_min, total = float(self.static.d_min), 0.0
        for k in range(1, self.N + 1):
            y = Y[k - 1]
            r = float(self.static.clearance(y)) - d_min if self.static.obstacles else math.inf
            r = min(r, room(self.static, y)) if room(self.static, y) < 0 else r  # outside
            times = [k] if k < self.N else range(self.N, L + 1)
            for m in times:
                d = self.moving.cspace_distances(y, self.pred[m])
                r = min(r, float(np.min(d)) - d_min)
            total += min(cap, r)
        return total

    def recovery_input(self, qp: FilterQP, theta: FloatArray, p: FloatArray,
                       cap: float = 0.1) -> FloatArray | None:
        """First input of the evading plan with the most room (None: no LP solution)."""
        K_th, k_c, Z = qp.free_inputs  # noqa: N806
        Yth, yc, Yv = qp.predicted  # noqa: N806
        Fu_v, fu_v = qp.input_rows  # noqa: N806
        npos, N = p.size, self.N  # noqa: N806
        nx = Z.shape[1]
        v0 = K_th @ theta + k_c
        YZ = (Yv @ Z).reshape(N, npos, nx)  # noqa: N806
        y0 = (Yth @ theta + yc).reshape(N, npos)
        Nrm, c = room_constraints(self.static, p)  # noqa: N806 - walls and static obstacles
        n_w = len(self.static.workspace.b)  # the walls' rows come first: hard constraints
        G_s = -np.einsum("jd,kdx->kjx", Nrm[n_w:], YZ).reshape(-1, nx)  # noqa: N806
        T_s = np.kron(np.eye(N), np.ones((Nrm.shape[0] - n_w, 1)))  # noqa: N806
        b_s = (c[None, n_w:] + y0 @ Nrm[n_w:].T).ravel()
        G_w = np.hstack([-np.einsum("jd,kdx->kjx", Nrm[:n_w], YZ).reshape(-1, nx),  # noqa: N806
                         np.zeros((N * n_w, N))])
        # each wall keeps min(1 mm, half the room p has) beyond the LP's tolerance (>= 1 um)
        keep = np.clip(0.5 * (c[:n_w] + Nrm[:n_w] @ p), WALL_KEEP_MIN, WALL_KEEP)
        b_w = (c[None, :n_w] + y0 @ Nrm[:n_w].T - keep[None, :]).ravel()
        A_u = np.hstack([Fu_v @ Z, np.zeros((Fu_v.shape[0], N))])  # noqa: N806
        b_u = fu_v - Fu_v @ v0
        cost = np.concatenate([np.zeros(nx), -np.ones(N)])
        bounds = [(None, None)] * nx + [(None, float(cap))] * N
        best: tuple[float, FloatArray] | None = None
        for hard in (True, False):  # the walls hard; soft (in t) if that has no solution
            for lin in self._starts(p) if best is None else []:
                for _ in range(2):  # minorise-maximise: re-linearise at the plan's positions
                    rows = self._moving_rows(lin)
                    G = np.array([-(n @ YZ[k]) for k, n, _ in rows]).reshape(-1, nx)  # noqa: N806
                    T = np.zeros((len(rows), N))  # noqa: N806
                    T[np.arange(len(rows)), [k for k, _, _ in rows]] = 1.0
                    b = np.array([off + n @ y0[k] for k, n, off in rows])
                    W = G_w.copy()  # noqa: N806
                    if not hard:
                        W[:, nx:] = np.kron(np.eye(N), np.ones((n_w, 1)))
                    A_ub = np.vstack([np.hstack([G_s, T_s]), np.hstack([G, T]), W,  # noqa: N806
                                      A_u])
                    x = _linprog(cost, A_ub, np.concatenate([b_s, b, b_w, b_u]), bounds)
                    if x is None:
                        break
                    lin = y0 + YZ @ x[:nx]
                    score = self._true_room(lin, cap)
                    if best is None or score > best[0]:
                        best = (score, x[:nx])
        if best is None:
            return None
        v = v0 + Z @ best[1]
        if float(np.max(Fu_v @ v - fu_v)) > 1e-7:  # independent check: the plan's inputs in U
            return None
        self.last_plan = (v.reshape(-1, qp.n_u), y0 + YZ @ best[1])
        return np.asarray(v[: qp.n_u], dtype=np.float64)

    def plan(self, stop: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The last recovery plan: inputs (N, n_u, ending at ``stop``) and positions (N, n_pos).

        The filter keeps it as its fallback: after evading, a step without a safe plan goes on
        with the evasion (its walls are hard constraints), not with an older, stale plan.
        """
        u, y = self.last_plan
        n_t = self.N - u.shape[0]
        return np.vstack([u, np.tile(stop, (n_t, 1))]), y.copy()

    def _starts(self, p: FloatArray) -> list[FloatArray]:
        """Linearisation points: ``p``, and ramps beside the nearest obstacle's path."""
        N = self.N  # noqa: N806
        starts = [np.tile(p, (N, 1))]
        d = self.moving.cspace_distances(p, self.pred[min(N, self.pred.shape[0] - 1)])
        j = int(np.argmin(d))
        v = self.moving.velocities[j]
        sp = float(np.linalg.norm(v[:2]))
        if sp > 1e-9 and p.size >= 2:
            perp = np.zeros(p.size)
            perp[:2] = (-v[1] / sp, v[0] / sp)
            ramp = np.linspace(1.0 / N, 1.0, N)[:, None]
            step = 2.0 * sp * self.moving.dt * N  # the robot is at least twice as fast
            starts += [p + s * step * ramp * perp for s in (1.0, -1.0)]
        return starts


def moving_guard(base: Any, N: int) -> MovingGuard | None:  # noqa: N803
    """A :class:`MovingGuard` of the env ``base`` with moving obstacles (None without)."""
    moving = getattr(base, "moving_obstacles", None)
    return MovingGuard(moving, N) if moving else None
