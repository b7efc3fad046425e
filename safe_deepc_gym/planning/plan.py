"""The public entry point :func:`plan_safe_sets` and its result :class:`SafeSetPlan`."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Polytope
from ..geometry.sets import SetLike, as_polytope
from ..scenes import Scene, resolve_scene
from ._errors import PlanningError
from .chain import algorithm2, algorithm3
from .safe_set import SceneGeometry
from .samplers import SampledPath, astar_path, rrt_star_path
from .shapes import SetShape, make_builder

FloatArray = NDArray[np.float64]

#: Tolerance (m) of :meth:`SafeSetPlan.verify` for solver round-off (sets are built with a 1e-8 m
#: margin above ``d_min``, so a correct plan passes with room to spare).
VERIFY_TOL = 1e-9


@dataclass(frozen=True)
class VerifyReport:
    """Result of :meth:`SafeSetPlan.verify` (conditions (i)-(iv) of Problem 3.2).

    Attributes
    ----------
    ok : bool
        All conditions hold.
    start_contained : bool
        (i) ``y_start`` in the first set.
    in_workspace : list of bool
        (ii) every vertex of each set is in the workspace.
    clearances : list of float
        (iii) ``min_j dist(set_i, O_j)`` per set (exact QP / closed form of the geometry module).
    min_clearance : float
        Minimum of ``clearances``.
    intersection_radii : list of float
        (iv) inner radius of ``set_i ∩ set_{i+1}`` (LP; ``>= 0`` iff non-empty).
    references_ok : list of bool
        ``y_i^r`` lies in ``set_i`` and ``set_{i+1}``.
    target_last : bool
        The last set is the scene's target.
    failures : list of str
        Human-readable failures (empty when ``ok``).
    """

    ok: bool
    start_contained: bool
    in_workspace: list[bool]
    clearances: list[float]
    min_clearance: float
    intersection_radii: list[float]
    references_ok: list[bool]
    target_last: bool
    failures: list[str] = field(default_factory=list)


@dataclass(frozen=True, eq=False)
class SafeSetPlan:
    """A chain of safe sets for a scene (the output of Algorithms 2 and 3).

    Attributes
    ----------
    scene : Scene
    sets : list of Polytope
        ``Y_0, ..., Y_{N_set}``; the last is ``scene.target``.
    references : (N_set, n) array
        ``y_i^r in sets[i] ∩ sets[i+1]`` (one per set but the last).
    samples : (N+1, n) array
        The sampler's path (Algorithm 2's input).
    alphas : (N_set,) array
        Scales of the kept sets but the target (NaN for ``set_shape != "homothety"``).
    centers : (N_set, n) array
        ``y_i^s`` of the kept sets but the target.
    n_sets_before_simplification : int
        Number of sets from Algorithm 2 (target included).
    timings : dict
        Seconds: ``path``, ``sets``, ``simplification``, ``total``.
    sets_before : list of Polytope
        All sets of Algorithm 2 (for Fig. 6a).
    waypoints : (w, n) array
        The distilled path.
    explored : (e, 2, n) array
        Explored edges of the sampler (Fig. 5a).
    info : dict
        Options used (sampler, method, set_shape, resolution, ...).
    """

    scene: Scene
    sets: list[Polytope]
    references: FloatArray
    samples: FloatArray
    alphas: FloatArray
    centers: FloatArray
    n_sets_before_simplification: int
    timings: dict[str, float]
    sets_before: Sequence[Polytope] = field(default_factory=list)
    waypoints: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    explored: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_sets(self) -> int:
        """Number of sets, the target included."""
        return len(self.sets)

    def active_index(self, y: ArrayLike) -> int:
        """Index of the active set for ``y``: ``max{j : y in sets[j]}`` (Sec. 5); -1 if none."""
        p = np.asarray(y, dtype=float)
        for j in range(len(self.sets) - 1, -1, -1):
            if self.sets[j].contains(p):
                return j
        return -1

    # ------------------------------------------------------------------ verification
    def verify(self, tol: float = VERIFY_TOL) -> VerifyReport:
        """Check conditions (i)-(iv) of Problem 3.2 independently of the construction.

        Uses only the geometry module: vertex enumeration (containment in the workspace),
        :meth:`Polytope.distance_to` (closed form for boxes, proxsuite QP otherwise) for the
        clearances, and the intersection LP / box formula for neighbours. Nothing of the planner
        (no alpha, no separating direction) is reused.
        """
        sc = self.scene
        failures: list[str] = []
        sets = self.sets
        start_ok = bool(sets[0].contains(sc.start, tol=tol))
        if not start_ok:
            failures.append(f"(i) start {sc.start.tolist()} is not in set 0")
        in_ws = []
        for i, S in enumerate(sets):
            ok = bool(np.all(sc.workspace.contains(S.vertices(), tol=1e-9)))
            in_ws.append(ok)
            if not ok:
                failures.append(f"(ii) set {i} leaves the workspace")
        clear = []
        for i, S in enumerate(sets):
            c = min((_set_distance(S, o) for o in sc.obstacles), default=float("inf"))
            clear.append(float(c))
            if c < sc.d_min - tol:
                failures.append(f"(iii) set {i} is {c:.9g} m from an obstacle (< d_min {sc.d_min})")
        radii = []
        for i in range(len(sets) - 1):
            A, B = sets[i], sets[i + 1]
            if A.is_box and B.is_box:
                r = float(
                    np.min(
                        np.minimum(A.bounds[1], B.bounds[1]) - np.maximum(A.bounds[0], B.bounds[0])
                    )
                    / 2
                )
            else:
                r = A._intersection_radius(B)
            radii.append(r)
            if r < -tol:
                failures.append(f"(iv) sets {i} and {i + 1} do not intersect (radius {r:.3g})")
        refs_ok = []
        for i, y in enumerate(self.references):
            ok = bool(sets[i].contains(y, tol=tol) and sets[i + 1].contains(y, tol=tol))
            refs_ok.append(ok)
            if not ok:
                failures.append(f"reference {i} {y.tolist()} is not in sets {i} and {i + 1}")
        if self.references.shape[0] != len(sets) - 1:
            failures.append(
                f"{self.references.shape[0]} references for {len(sets)} sets (need one fewer)"
            )
        target_last = sets[-1] == sc.target
        if not target_last:
            failures.append("the last set is not the scene's target")
        return VerifyReport(
            ok=not failures,
            start_contained=start_ok,
            in_workspace=in_ws,
            clearances=clear,
            min_clearance=float(min(clear)) if clear else float("inf"),
            intersection_radii=radii,
            references_ok=refs_ok,
            target_last=target_last,
            failures=failures,
        )

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe representation (no pickle)."""
        return {
            "format": "safe_deepc_gym.SafeSetPlan/1",
            "scene": self.scene.to_dict(),
            "sets": [S.to_dict() for S in self.sets],
            "references": self.references.tolist(),
            "samples": self.samples.tolist(),
            "alphas": [None if not np.isfinite(a) else float(a) for a in self.alphas],
            "centers": self.centers.tolist(),
            "n_sets_before_simplification": self.n_sets_before_simplification,
            "timings": dict(self.timings),
            "sets_before": [S.to_dict() for S in self.sets_before],
            "waypoints": self.waypoints.tolist(),
            "info": _jsonable(self.info),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SafeSetPlan:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(d, dict) or d.get("format") != "safe_deepc_gym.SafeSetPlan/1":
            raise PlanningError(
                "not a SafeSetPlan dict (missing format 'safe_deepc_gym.SafeSetPlan/1')"
            )
        scene = Scene.from_dict(d["scene"])
        n = scene.dim
        sets = [Polytope.from_dict(s) for s in d["sets"]]
        # keep the target identical to the scene's (exact equality is part of verify)
        if sets and sets[-1] == scene.target:
            sets[-1] = scene.target
        return cls(
            scene=scene,
            sets=sets,
            references=np.asarray(d["references"], dtype=float).reshape(-1, n),
            samples=np.asarray(d["samples"], dtype=float).reshape(-1, n),
            alphas=np.array([np.nan if a is None else a for a in d["alphas"]], dtype=float),
            centers=np.asarray(d["centers"], dtype=float).reshape(-1, n),
            n_sets_before_simplification=int(d["n_sets_before_simplification"]),
            timings={k: float(v) for k, v in d["timings"].items()},
            sets_before=[Polytope.from_dict(s) for s in d.get("sets_before", [])],
            waypoints=np.asarray(d.get("waypoints", []), dtype=float).reshape(-1, n),
            info=dict(d.get("info", {})),
        )

    def save(self, path: str | Path) -> None:
        """Write the plan as JSON."""
        Path(path).write_text(json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | Path) -> SafeSetPlan:
        """Read a plan written by :meth:`save`."""
        try:
            d = json.loads(Path(path).read_text())
        except json.JSONDecodeError as e:
            raise PlanningError(f"{path} is not a JSON plan: {e}") from e
        return cls.from_dict(d)


def _set_distance(S: Polytope, ob: Polytope) -> float:
    """:meth:`Polytope.distance_to`, with a Clarabel QP (via qpsolvers) if proxsuite fails."""
    try:
        return float(S.distance_to(ob))
    except ValueError:
        import qpsolvers

        n = S.dim
        D = np.hstack([np.eye(n), -np.eye(n)])
        G = np.zeros((S.n_constraints + ob.n_constraints, 2 * n))
        G[: S.n_constraints, :n] = S.A
        G[S.n_constraints :, n:] = ob.A
        h = np.concatenate([S.b, ob.b])
        z = qpsolvers.solve_qp(
            D.T @ D + 1e-12 * np.eye(2 * n), np.zeros(2 * n), G, h, solver="clarabel"
        )
        if z is None:
            raise PlanningError(
                "verify: the distance QP failed with proxsuite and clarabel"
            ) from None
        # clarabel's points may violate the constraints by ~1e-9: project them back
        y, x = S.project(z[:n]), ob.project(z[n:])
        return float(np.linalg.norm(y - x))


class LazySets(Sequence[Polytope]):
    """A list of sets that become :class:`Polytope` objects only when accessed."""

    def __init__(self, items: Sequence[SetLike]) -> None:
        self._items = list(items)

    def __len__(self) -> int:
        return len(self._items)

    @overload
    def __getitem__(self, i: int) -> Polytope: ...

    @overload
    def __getitem__(self, i: slice) -> list[Polytope]: ...

    def __getitem__(self, i: int | slice) -> Polytope | list[Polytope]:
        if isinstance(i, slice):
            return [as_polytope(s) for s in self._items[i]]
        return as_polytope(self._items[i])


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def plan_safe_sets(
    scene: Scene | str,
    *,
    sampler: Literal["astar", "rrtstar"] = "astar",
    method: Literal["exact", "bisection"] = "exact",
    set_shape: SetShape = "homothety",
    resolution: float | None = None,
    connectivity: int | None = None,
    spacing: float | None = None,
    seed: int | None = 0,
    eps: float = 1e-3,
    simplify: bool = True,
    samples: ArrayLike | None = None,
    backend: Literal["csgraph", "heapq"] = "csgraph",
    rrt_max_iter: int = 4000,
) -> SafeSetPlan:
    """Plan a chain of safe sets from the scene's start to its target (Sec. 4).

    Parameters
    ----------
    scene : Scene or str
        A :class:`Scene` or a named scene (``get_scene``).
    sampler : {"astar", "rrtstar"}
        Path sampler giving Algorithm 2's input (ignored when ``samples`` is given).
    method : {"exact", "bisection"}
        ``alpha*`` without bisection (default) or by Algorithm 1 with tolerance ``eps``.
    set_shape : {"homothety", "box", "iris"}
        The paper's homothetic copies of the workspace, face-by-face inflated boxes, or IRIS-style
        polytopes.
    resolution, connectivity, backend
        A* grid options (see :func:`~safe_deepc_gym.planning.samplers.astar_path`).
    spacing : float, optional
        Sample spacing after distillation.
    seed : int or None
        RRT* seed.
    eps : float
        Bisection tolerance of Algorithm 1.
    simplify : bool
        Run Algorithm 3 (else every set of Algorithm 2 is kept; references are then the centers).
    samples : array_like, optional
        Use these samples instead of a sampler (they must meet Algorithm 2's input conditions).
    rrt_max_iter : int
        RRT* iteration budget.

    Returns
    -------
    SafeSetPlan

    Raises
    ------
    PlanningError
        (a ``ValueError``) for an unreachable target (with the grid resolution), a start within
        ``d_min`` of an obstacle, a scene without free space, degenerate polytopes or bad options.
    """
    t0 = time.perf_counter()
    sc = resolve_scene(scene)
    if sc.dim not in (2, 3):
        raise PlanningError(f"planning supports 2-D and 3-D scenes, got {sc.dim}-D")
    geom = SceneGeometry(sc)
    for i, o in enumerate(sc.obstacles):
        if o.chebyshev_center()[1] <= 1e-12:
            raise PlanningError(f"obstacle {i} is degenerate (no interior); give it a volume")
    if sc.workspace.chebyshev_center()[1] <= 1e-12:
        raise PlanningError("the workspace is degenerate (no interior)")
    for i, o in enumerate(sc.obstacles):
        dt = sc.target.distance_to(o)
        if dt < sc.d_min:
            raise PlanningError(
                f"the target set is {dt:.4g} m from obstacle {i}, below d_min = {sc.d_min} m: "
                "condition (iii) cannot hold for it; move the target or lower d_min"
            )
    path: SampledPath | None = None
    if samples is not None:
        S = np.atleast_2d(np.asarray(samples, dtype=float))
        if S.shape[1] != sc.dim or S.shape[0] < 2:
            raise PlanningError(f"samples must be (N+1, {sc.dim}) with N >= 1, got {S.shape}")
        if not np.allclose(S[0], sc.start):
            raise PlanningError(
                f"the first sample {S[0].tolist()} must be the start {sc.start.tolist()}"
            )
        if not sc.target.contains(S[-1]):
            raise PlanningError(f"the last sample {S[-1].tolist()} must lie in the target")
        c = geom.clearance(S)
        if not np.all(c > geom.d_safe):
            i = int(np.argmin(c))
            raise PlanningError(
                f"sample {i} {S[i].tolist()} has clearance {c[i]:.4g} m <= d_min = {sc.d_min} m"
            )
        waypoints, explored, res = S, np.zeros((0, 2, sc.dim)), None
        path_info: dict[str, Any] = {"sampler": "given"}
    elif sampler == "astar":
        path = astar_path(
            geom, resolution=resolution, connectivity=connectivity, spacing=spacing, backend=backend
        )
    elif sampler == "rrtstar":
        path = rrt_star_path(geom, seed=seed, spacing=spacing, max_iter=rrt_max_iter)
    else:
        raise PlanningError(f"sampler must be 'astar' or 'rrtstar', got {sampler!r}")
    if path is not None:
        S, waypoints, explored, res = path.samples, path.waypoints, path.explored, path.resolution
        path_info = path.info
    t1 = time.perf_counter()
    builder = make_builder(geom, set_shape, method, eps)
    builder.prepare(S[:-1])
    clearance = getattr(builder, "clearance", geom.clearance)
    sets_all, centers_all, alphas_all, n_interp = algorithm2(
        S, sc.target, builder, clearance, geom.d_safe
    )
    t2 = time.perf_counter()
    if simplify:
        kept, refs = algorithm3(sets_all)
    else:
        kept = list(range(len(sets_all)))
        # the center of set i lies in sets i and i + 1 (Algorithm 2)
        refs = np.array(centers_all).reshape(-1, sc.dim)
    sets = [as_polytope(sets_all[i]) for i in kept]
    sets[-1] = sc.target
    t3 = time.perf_counter()
    body = [i for i in kept if i < len(centers_all)]
    timings = {
        "path": t1 - t0,
        "sets": t2 - t1,
        "simplification": t3 - t2,
        "total": t3 - t0,
    }
    info = {
        "sampler": path_info.get("sampler", sampler),
        "method": method,
        "set_shape": set_shape,
        "resolution": res,
        "n_interpolated": n_interp,
        "n_samples": int(S.shape[0]),
        "centers_before": centers_all,
        "alphas_before": alphas_all,
        "path": {k: v for k, v in path_info.items() if k != "sampler"},
    }
    return SafeSetPlan(
        scene=sc,
        sets=sets,
        references=refs,
        samples=S,
        alphas=alphas_all[body] if len(body) else np.zeros(0),
        centers=centers_all[body] if len(body) else np.zeros((0, sc.dim)),
        n_sets_before_simplification=len(sets_all),
        timings=timings,
        sets_before=LazySets(sets_all),
        waypoints=waypoints,
        explored=explored,
        info=info,
    )
