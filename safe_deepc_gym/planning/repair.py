"""Repair a safe-set chain after obstacles were added or moved (:meth:`SafeSetPlan.update`).

Only the sets that the new or moved obstacles bring within ``d_min`` are rebuilt, each by a
*separating cut*: for a facet ``a^T y <= b`` of the obstacle ``O`` (unit ``a``), the half-space
``H = {y : a^T y >= b + d_min}`` keeps ``d_min`` from ``O`` (every ``y in H`` has
``a^T (y - o) >= d_min`` for all ``o in O``), so ``S ∩ H`` is safe, in the workspace and the old
obstacles' clearance holds for it (a subset of a safe set). Of the obstacle's facets the cut
that keeps the set largest while it still holds the start (set 0) and meets both neighbours is
taken; a box set cut by a box obstacle stays a box. A set without such a cut, or a pair of
neighbours that no longer meet, is replaced by a *local re-search*: the planner
(:func:`~.plan.plan_safe_sets`, same shape and grid) from the Chebyshev centre of the previous
set to the next intact set, spliced in. The repaired chain is checked again by the independent
checker (:func:`~.verify.verify_chain`); if it fails, the whole chain is planned again
(``report.replanned``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..geometry import Polytope, chebyshev_ball
from ..scenes import Scene, SceneError
from ._errors import PlanningError
from .verify import VerifyReport, verify_chain

if TYPE_CHECKING:
    from .plan import SafeSetPlan

#: ``plan_safe_sets`` (passed in by :meth:`SafeSetPlan.update`: the planner sits above this room)
Planner = Callable[..., "SafeSetPlan"]

__all__ = ["RepairReport", "obstacle_beside_path", "repair_plan"]

_EPS = 1e-8  # cuts keep d_min + this, as the builders do
_MIN_RADIUS = 1e-4  # a cut set keeps at least this inner radius (m)


@dataclass(frozen=True)
class RepairReport:
    """What :meth:`SafeSetPlan.update` rebuilt.

    Attributes
    ----------
    changed_obstacles : tuple of int
        Indices (in the new scene) of the obstacles that are new or moved.
    violated : tuple of int
        Sets of the old chain (indices) that they brought within ``d_min``.
    cut : tuple of int
        Old sets rebuilt by a separating cut.
    researched : tuple of (int, int)
        Old set ranges ``[i, j]`` replaced by a local re-search.
    replanned : bool
        The repaired chain failed verification (or the re-search failed): planned again.
    verify : VerifyReport
        The independent check of the returned chain.
    seconds : float
        Time of the repair, verification included.
    """

    changed_obstacles: tuple[int, ...]
    violated: tuple[int, ...]
    cut: tuple[int, ...]
    researched: tuple[tuple[int, int], ...]
    replanned: bool
    verify: VerifyReport
    seconds: float

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary (no timings)."""
        return {"changed_obstacles": list(self.changed_obstacles), "violated": list(self.violated),
                "cut": list(self.cut), "researched": [list(r) for r in self.researched],
                "replanned": self.replanned, "verified": self.verify.ok}


def _repair_scene(plan: SafeSetPlan, scene: Scene, start: ArrayLike | None) -> Scene:
    """The plan's workspace, target and ``d_min`` with ``scene``'s obstacles (and ``start``)."""
    old = plan.scene
    if not isinstance(scene, Scene) or scene.dim != old.dim:
        raise PlanningError(f"update needs a {old.dim}-D Scene, got {scene!r:.80}")
    if scene.workspace != old.workspace or scene.target != old.target:
        raise PlanningError("update repairs added or moved obstacles only; the workspace or the "
                            "target changed: plan again with plan_safe_sets")
    s = old.start if start is None else np.asarray(start, dtype=np.float64).reshape(-1)
    if np.array_equal(s, scene.start) and scene.d_min == old.d_min:
        return scene  # validated already
    try:
        return Scene(old.workspace, scene.obstacles, s, old.target, old.d_min, old.name)
    except SceneError as e:
        raise PlanningError(f"the repaired scene is invalid ({e}); pass start= the robot's "
                            "current position, at least d_min from the new obstacle") from None


def _key(P: Polytope) -> tuple[bytes, bytes]:
    return P.A.tobytes(), P.b.tobytes()


def _distance(S: Polytope, ob: Polytope) -> float:
    return float(S.distance_to(ob))


def _cut(S: Polytope, a: FloatArray, c: float) -> Polytope | None:
    """``S ∩ {y : a^T y >= c}`` (a box stays a box), or None when it has no interior."""
    if S.is_box and np.count_nonzero(np.abs(a) > 1e-12) == 1:
        lo, hi = (v.copy() for v in S.bounds)
        k = int(np.flatnonzero(np.abs(a) > 1e-12)[0])
        if a[k] > 0:
            lo[k] = max(lo[k], c / a[k])
        else:
            hi[k] = min(hi[k], c / a[k])
        return Polytope.from_bounds(lo, hi) if np.min(hi - lo) > 2 * _MIN_RADIUS else None
    A = np.vstack([S.A, -a[None]])
    b = np.concatenate([S.b, [-c]])
    ball = chebyshev_ball(A, b)
    if ball is None or ball[1] <= _MIN_RADIUS:
        return None
    return Polytope(A, b)


def _size(S: Polytope) -> float:
    if S.is_box:
        lo, hi = S.bounds
        return float(np.prod(hi - lo))
    return float(S.chebyshev_center()[1])


def _meets(S: Polytope, T: Polytope) -> bool:
    return _intersection_point(S, T) is not None


def _intersection_point(S: Polytope, T: Polytope) -> FloatArray | None:
    """A deep point of ``S ∩ T`` (box midpoint or Chebyshev centre), None if it is empty."""
    if S.is_box and T.is_box:
        lo = np.maximum(S.bounds[0], T.bounds[0])
        hi = np.minimum(S.bounds[1], T.bounds[1])
        return 0.5 * (lo + hi) if np.all(hi >= lo) else None
    ball = chebyshev_ball(np.vstack([S.A, T.A]), np.concatenate([S.b, T.b]))
    return None if ball is None or ball[1] < 0 else ball[0]


def _best_cut(sets: list[Polytope], i: int, ob: Polytope, d: float,
              start: FloatArray) -> Polytope | None:
    """The largest safe cut of ``sets[i]`` against ``ob`` that keeps the chain's conditions."""
    S, best, best_size = sets[i], None, -np.inf
    for a, b in zip(ob.A, ob.b, strict=True):
        T = _cut(S, np.asarray(a), float(b) + d + _EPS)
        if T is None or (i == 0 and not T.contains(start)):
            continue
        if (i > 0 and not _meets(sets[i - 1], T)) or not _meets(T, sets[i + 1]):
            continue
        size = _size(T)
        if size > best_size:
            best, best_size = T, size
    return best


def _blocks(idx: list[int]) -> list[tuple[int, int]]:
    """Contiguous runs ``[i, j]`` of sorted indices."""
    out: list[tuple[int, int]] = []
    for k in idx:
        if out and k == out[-1][1] + 1:
            out[-1] = (out[-1][0], k)
        else:
            out.append((k, k))
    return out


def _research(plan: SafeSetPlan, planner: Planner, scene: Scene, sets: list[Polytope], i: int,
              j: int) -> list[Polytope]:
    """A local re-search replacing ``sets[i..j]``: a sub-plan to ``sets[j + 1]``."""
    a = scene.start if i == 0 else sets[i - 1].chebyshev_center()[0]
    try:
        sub_scene = Scene(scene.workspace, scene.obstacles, a, sets[j + 1], scene.d_min)
    except SceneError as e:
        raise PlanningError(f"local re-search of sets {i}-{j}: {e}") from None
    info = plan.info
    sub = planner(sub_scene, set_shape=info.get("set_shape", "homothety"),
                         resolution=info.get("resolution"))
    return list(sub.sets[:-1])


def repair_plan(plan: SafeSetPlan, scene: Scene, planner: Planner,
                start: ArrayLike | None = None) -> tuple[SafeSetPlan, RepairReport]:
    """The repaired plan for ``scene`` and what was rebuilt (see the module docstring).

    Parameters
    ----------
    plan : SafeSetPlan
    scene : Scene
        The plan's scene with obstacles added or moved (workspace and target unchanged).
    planner : callable
        :func:`~.plan.plan_safe_sets` (local re-search and the last resort).
    start : array_like, optional
        The robot's current position: the chain is kept from the last set containing it.

    Raises
    ------
    PlanningError
        When the scene changed more than its obstacles, a new obstacle is within ``d_min`` of
        the target, or neither the repair nor planning again gives a verified chain.
    """
    t0 = time.perf_counter()
    sc = _repair_scene(plan, scene, start)
    d = sc.d_min
    sets = list(plan.sets)
    if start is not None:  # keep the chain from the active set of the robot
        k = plan.active_index(sc.start)
        if k < 0:
            raise PlanningError(f"start {sc.start.tolist()} is in no set of the plan")
        sets = sets[k:]
    offset = len(plan.sets) - len(sets)
    known = {_key(o) for o in plan.scene.obstacles}
    changed = tuple(m for m, o in enumerate(sc.obstacles) if _key(o) not in known)
    violated: list[int] = []
    cut: list[int] = []
    failed: list[int] = []
    for m in changed:
        ob = sc.obstacles[m]
        if _distance(sc.target, ob) < d:
            raise PlanningError(f"obstacle {m} is within d_min = {d} m of the target; no chain "
                                "can reach it: move the obstacle or the target")
        for i in range(len(sets) - 1):
            if i in failed or _distance(sets[i], ob) >= d + 0.5 * _EPS:
                continue
            violated.append(i + offset)
            T = _best_cut(sets, i, ob, d, sc.start)
            if T is None:
                failed.append(i)
            else:
                sets[i] = T
                cut.append(i + offset)
    for k in range(len(sets) - 1):  # neighbours that a cut separated
        if not _meets(sets[k], sets[k + 1]) and k + 1 not in failed and k not in failed:
            failed.append(k + 1 if k + 1 < len(sets) - 1 else k)
    blocks = _blocks(sorted(set(failed)))
    replanned = False
    try:
        for i, j in reversed(blocks):  # from the end: indices before a block stay valid
            sets[i : j + 1] = _research(plan, planner, sc, sets, i, j)
        refs = _references(sets, plan, offset)
        report = verify_chain(sc, sets, refs)
    except PlanningError:
        report = None
    if report is None or not report.ok:
        info = plan.info
        new = planner(sc, set_shape=info.get("set_shape", "homothety"),
                             resolution=info.get("resolution"))
        sets, refs, replanned = list(new.sets), new.references, True
        report = verify_chain(sc, sets, refs)
        if not report.ok:
            raise PlanningError(f"the re-planned chain fails verification: {report.failures}")
    rep = RepairReport(changed, tuple(violated), tuple(cut),
                       tuple((i + offset, j + offset) for i, j in blocks), replanned, report,
                       time.perf_counter() - t0)
    centers = np.array([S.chebyshev_center()[0] if not S.is_box else 0.5 * sum(S.bounds)
                        for S in sets[:-1]]).reshape(-1, sc.dim)
    new_plan = dataclasses.replace(
        plan, scene=sc, sets=sets, references=refs, centers=centers,
        alphas=np.full(len(sets) - 1, np.nan), n_sets_before_simplification=len(sets),
        timings={**plan.timings, "repair": rep.seconds},
        info={**plan.info, "repair": rep.summary()})
    return new_plan, rep


def _references(sets: list[Polytope], plan: SafeSetPlan, offset: int) -> FloatArray:
    """``y_i^r``: the plan's for untouched neighbours, else a deep point of their intersection."""
    where = {id(S): k for k, S in enumerate(plan.sets)}
    refs = []
    for k in range(len(sets) - 1):
        a, b = where.get(id(sets[k]), -2), where.get(id(sets[k + 1]), -2)
        if a >= offset and b == a + 1:
            refs.append(plan.references[a])
            continue
        p = _intersection_point(sets[k], sets[k + 1])
        if p is None:
            raise PlanningError(f"sets {k} and {k + 1} of the repaired chain do not meet")
        refs.append(p)
    return np.array(refs).reshape(len(sets) - 1, sets[0].dim)


def obstacle_beside_path(plan: SafeSetPlan, side: float = 0.1, gap: float = 0.05,
                         at: float = 0.5) -> Polytope:
    """A square obstacle of ``side`` m beside the plan's path (the benchmarks' new obstacle).

    Centred ``side / 2 + d_min + gap`` m to the left (else the right) of the sample at the
    fraction ``at`` of the path, in the workspace and ``d_min`` clear of the start and target;
    ``gap = -side / 2 - d_min`` puts it on the path. 2-D plans only.

    Raises
    ------
    PlanningError
        When neither side fits.
    """
    sc, S = plan.scene, plan.samples
    if sc.dim != 2:
        raise PlanningError("obstacle_beside_path places 2-D obstacles")
    k = int(np.clip(round(at * (len(S) - 1)), 1, len(S) - 2))
    t = S[k + 1] - S[k - 1]
    n = np.array([-t[1], t[0]]) / max(float(np.linalg.norm(t)), 1e-12)
    for sign in (1.0, -1.0):
        c = S[k] + sign * n * (side / 2 + sc.d_min + gap)
        ob = Polytope.from_center_size(c, side)
        lo, hi = ob.bounds
        if (sc.workspace.contains(lo) and sc.workspace.contains(hi)
                and ob.distance_to_point(sc.start) >= sc.d_min
                and ob.distance_to(sc.target) >= sc.d_min):
            return ob
    raise PlanningError(f"no room for a {side} m obstacle beside sample {k} of the path")
