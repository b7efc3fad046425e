"""Independent verification of a safe-set chain: conditions (i)-(iv) of Problem 3.2.

(i) the start lies in the first set; (ii) every set lies in the workspace; (iii) every set keeps
at least ``d_min`` (m) from every obstacle; (iv) neighbouring sets intersect. The check uses only
the geometry room - vertex enumeration for (ii), :meth:`Polytope.distance_to` (closed form for
boxes, proxsuite QP otherwise, Clarabel if proxsuite fails) for (iii), the intersection LP or the
box formula for (iv) - and reuses nothing of the planner (no alpha, no separating direction).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._typing import FloatArray
from ..geometry import Polytope
from ..scenes import Scene
from ._errors import PlanningError

__all__ = ["VERIFY_TOL", "VerifyReport", "verify_chain"]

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


def verify_chain(scene: Scene, sets: Sequence[Polytope], references: FloatArray,
                 tol: float = VERIFY_TOL) -> VerifyReport:
    """Check conditions (i)-(iv) of Problem 3.2 for ``sets`` and their reference points.

    Parameters
    ----------
    scene : Scene
        The scene the chain was planned for.
    sets : sequence of Polytope
        ``Y_0, ..., Y_{N_set}``; the last must be ``scene.target``.
    references : (N_set, n) array
        ``y_i^r``, one per set but the last, each in ``sets[i]`` and ``sets[i + 1]``.
    tol : float
        Tolerance (m) for solver round-off.
    """
    sc = scene
    failures: list[str] = []
    sets = list(sets)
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
    for i, y in enumerate(references):
        ok = bool(sets[i].contains(y, tol=tol) and sets[i + 1].contains(y, tol=tol))
        refs_ok.append(ok)
        if not ok:
            failures.append(f"reference {i} {y.tolist()} is not in sets {i} and {i + 1}")
    if references.shape[0] != len(sets) - 1:
        failures.append(f"{references.shape[0]} references for {len(sets)} sets (need one fewer)")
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
