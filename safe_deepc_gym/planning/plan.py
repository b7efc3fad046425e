"""The offline phase (Sec. 4): :func:`plan_safe_sets` and its result :class:`SafeSetPlan`.

A sampler gives a path (Algorithm 2's input), Algorithm 2 builds the safe sets around its
samples (the paper's homothety (5) with the exact or bisection ``alpha*`` of problem (6), or
boxes / IRIS regions), Algorithm 3 simplifies the chain and picks the reference points
``y_i^r``; the plan can verify itself (conditions (i)-(iv) of Problem 3.2) and round-trips
through JSON.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry import Polytope
from ..geometry.sets import SetLike, as_polytope
from ..scenes import Scene, resolve_scene
from ._errors import PlanningError
from .chain import algorithm2, algorithm3
from .repair import repair_plan
from .samplers import SampledPath, astar_path, rrt_star_path
from .scene_geometry import SceneGeometry, scene_geometry
from .shapes import SetShape, make_builder
from .verify import VERIFY_TOL, VerifyReport, verify_chain

__all__ = ["LazySets", "SafeSetPlan", "VerifyReport", "jsonable", "plan_safe_sets"]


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

        See :func:`~.verify.verify_chain` (the geometry room only: nothing of the planner, no
        alpha and no separating direction, is reused).
        """
        return verify_chain(self.scene, self.sets, self.references, tol)

    def update(self, scene: Scene, start: ArrayLike | None = None) -> SafeSetPlan:
        """The chain repaired for obstacles added to or moved in ``scene`` (:mod:`.repair`).

        Only the sets the changed obstacles bring within ``d_min`` are rebuilt (a local re-search
        where a set cannot be); the result is verified again. ``start``: the robot's position
        (the chain is kept from its set). ``info["repair"]`` of the new plan says what changed.
        """
        return repair_plan(self, scene, plan_safe_sets, start)[0]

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
            "info": jsonable(self.info),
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


def jsonable(x: Any) -> Any:
    """``x`` with numpy arrays and scalars as lists and Python numbers, tuples as lists.

    Dict keys become strings; anything else is returned as it is (``json.dumps`` then names
    what it cannot write). Used for a plan's ``info`` and by the policy archives.
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def _check_scene(sc: Scene) -> None:
    """Raise :class:`PlanningError` for degenerate sets or a target within ``d_min``."""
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


def _given_samples(geom: SceneGeometry, samples: ArrayLike) -> FloatArray:
    """User samples checked against Algorithm 2's input conditions."""
    sc = geom.scene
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
    return S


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
        A* grid options (see :func:`~safe_deepc_gym.planning.samplers.astar.astar_path`).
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
    geom = scene_geometry(sc)
    sc.derived("planning.checked", _check_scene)  # immutable: checked once (when it passes)
    path: SampledPath | None = None
    if samples is not None:
        S = _given_samples(geom, samples)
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
    sets_all, centers_all, alphas_all, n_interp = algorithm2(
        S, sc.target, builder, geom.clearance, geom.d_safe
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
