"""Offline path planning by mixed-integer linear programming with big-M avoidance constraints.

The Sec. 6.2 baseline "MIP-based DeePC" plans a safe path offline "as many literature has done,
e.g. [20]" (Maia & Galvao 2009) and tracks it with a standard DeePC. This module is the planning
half: a point-mass path of ``K + 1`` waypoints ``p_0 = y_start, ..., p_K in Ybar_target`` with

* a step bound ``||p_{k+1} - p_k||_1 <= v_max dt`` (the robot's input set ``|v_x| + |v_y| <= 1``
  over one sampling period, linearised with auxiliary variables ``s >= |p_{k+1} - p_k|``);
* waypoints in the workspace ``Y``;
* each waypoint ``p_k`` (k >= 1) outside every obstacle inflated by ``d_min``: for the obstacle
  ``{y : a_j^T y <= b_j}`` (rows normalised to ``||a_j|| = 1``) binaries ``z_{k,o,j}`` select a
  face with ``a_j^T p_k >= b_j + d_min + margin - M_j (1 - z_{k,o,j})`` and
  ``sum_j z_{k,o,j} >= 1`` (big-M, ``M_j`` from the workspace bounding box). Any point satisfying
  one face constraint is at distance ``>= d_min`` from the obstacle;
* objective ``"time"`` (default): ``sum_k ||p_k - y_goal||_1``, the linear surrogate of the
  minimum arrival time used in MILP predictive control; ``"length"``:
  ``sum_k ||p_{k+1} - p_k||_1`` plus ``1e-3`` times the time surrogate to break the 1-norm ties.

As in [20], only the *waypoints* are constrained: the straight segments between them may cut
the corners of the inflated obstacles (Fig. 1 of the paper); that is the weakness the paper's
comparison exposes. Solved by HiGHS through :func:`scipy.optimize.milp`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, milp

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.geometry import as_halfspaces
from safe_deepc_gym.scenes import Scene, resolve_scene

__all__ = ["MIPPath", "MIPPathError", "plan_mip_path"]


class MIPPathError(ValueError):
    """Raised for invalid options or when the MILP has no feasible path."""


@dataclass(frozen=True)
class MIPPath:
    """A MILP path of waypoints, one per sampling period.

    Attributes
    ----------
    points : ndarray, shape (K + 1, n)
        Waypoints ``p_0 = y_start, ..., p_K`` (``p_K`` in the target set).
    solve_time : float
        Wall-clock time of the MILP (set-up and HiGHS), in seconds.
    objective : float
        Optimal objective value.
    n_binaries : int
        Number of binary variables (``K * sum_o faces(o)``).
    status : str
        HiGHS status message.
    arrival : int
        First waypoint index inside the target set.
    info : dict
        Options and sizes.
    """

    points: FloatArray
    solve_time: float
    objective: float
    n_binaries: int
    status: str
    arrival: int
    info: dict[str, Any] = field(default_factory=dict)

    def waypoint_clearance(self, scene: Scene | str) -> FloatArray:
        """Exact clearance of every waypoint to the scene's obstacles."""
        return np.asarray(resolve_scene(scene).clearance(self.points), dtype=np.float64)


def plan_mip_path(
    scene: Scene | str,
    *,
    K: int | None = None,  # noqa: N803
    v_max: float = 1.0,
    dt: float = 0.1,
    objective: Literal["time", "length"] = "time",
    margin: float = 1e-6,
    start: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    time_limit: float = 600.0,
    mip_rel_gap: float = 1e-4,
) -> MIPPath:
    """Plan a waypoint path by MILP with big-M obstacle avoidance (see the module docstring).

    Parameters
    ----------
    scene : Scene or str
        The workspace, obstacles, start, target and ``d_min``.
    K : int, optional
        Number of steps (waypoints after the start). Default: ``ceil(1.6 * ||goal - start||_1 /
        (v_max dt)) + 4``, enough for one detour around the obstacles of the planar scenes.
    v_max : float
        Bound of ``||p_{k+1} - p_k||_1 / dt`` (m/s), the robot's input bound.
    dt : float
        Sampling period (s).
    objective : {"time", "length"}
        What to minimise.
    margin : float
        Extra distance added to ``d_min`` in the face constraints (absorbs solver tolerances).
    start, goal : array_like, optional
        Defaults: the scene's start and the target's center.
    time_limit : float
        HiGHS time limit (s).
    mip_rel_gap : float
        HiGHS relative MIP gap.

    Returns
    -------
    MIPPath

    Raises
    ------
    MIPPathError
        For invalid options, or when HiGHS finds no feasible path (raise ``K``).
    """
    sc = resolve_scene(scene)
    n = sc.dim
    if not (math.isfinite(v_max) and v_max > 0 and math.isfinite(dt) and dt > 0):
        raise MIPPathError(f"v_max and dt must be finite and > 0, got v_max={v_max}, dt={dt}")
    if objective not in ("time", "length"):
        raise MIPPathError(f"objective must be 'time' or 'length', got {objective!r}")
    p0 = np.asarray(sc.start if start is None else start, dtype=np.float64).ravel()
    pg = np.asarray(sc.target.center if goal is None else goal, dtype=np.float64).ravel()
    if p0.shape != (n,) or pg.shape != (n,):
        raise MIPPathError(f"start and goal must have {n} entries, got {p0.shape}, {pg.shape}")
    step = v_max * dt
    if K is None:
        K = int(math.ceil(1.6 * float(np.abs(pg - p0).sum()) / step)) + 4
    K = int(K)
    if K < 1:
        raise MIPPathError(f"K must be >= 1, got {K}")
    t0 = time.perf_counter()

    # variable layout: p (K+1, n) | s (K, n) >= |dp| | e (K, n) >= |p_k - goal| (k=1..K) | z
    n_p = (K + 1) * n
    n_s = K * n
    n_e = K * n
    faces = []
    for io, o in enumerate(sc.obstacles):
        A, b = as_halfspaces(o, f"scene.obstacles[{io}]", MIPPathError)
        nrm = np.linalg.norm(A, axis=1)
        faces.append((A / nrm[:, None], b / nrm))
    n_faces = sum(f[0].shape[0] for f in faces)
    n_z = K * n_faces
    i_p, i_s, i_e, i_z = 0, n_p, n_p + n_s, n_p + n_s + n_e
    n_var = i_z + n_z

    def P(k: int, d: int) -> int:  # noqa: N802
        return i_p + k * n + d

    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    lo: list[float] = []
    hi: list[float] = []
    r = 0

    def add(entries: list[tuple[int, float]], lb: float, ub: float) -> None:
        nonlocal r
        for c, v in entries:
            rows.append(r)
            cols.append(c)
            vals.append(v)
        lo.append(lb)
        hi.append(ub)
        r += 1

    # steps: -s <= p_{k+1} - p_k <= s ; sum_d s_kd <= step
    for k in range(K):
        for d in range(n):
            s_idx = i_s + k * n + d
            add([(P(k + 1, d), 1.0), (P(k, d), -1.0), (s_idx, -1.0)], -np.inf, 0.0)
            add([(P(k + 1, d), -1.0), (P(k, d), 1.0), (s_idx, -1.0)], -np.inf, 0.0)
        add([(i_s + k * n + d, 1.0) for d in range(n)], -np.inf, step)
    # goal distance: -e <= p_k - goal <= e (k = 1..K)
    for k in range(1, K + 1):
        for d in range(n):
            e_idx = i_e + (k - 1) * n + d
            add([(P(k, d), 1.0), (e_idx, -1.0)], -np.inf, pg[d])
            add([(P(k, d), -1.0), (e_idx, -1.0)], -np.inf, -pg[d])
    # workspace and target
    Aw, bw = as_halfspaces(sc.workspace, "scene.workspace", MIPPathError)
    for k in range(1, K + 1):
        for a_row, b_val in zip(Aw, bw, strict=True):
            add([(P(k, d), float(a_row[d])) for d in range(n) if a_row[d] != 0.0], -np.inf,
                float(b_val))
    At, bt = as_halfspaces(sc.target, "scene.target", MIPPathError)
    for a_row, b_val in zip(At, bt, strict=True):
        add([(P(K, d), float(a_row[d])) for d in range(n) if a_row[d] != 0.0], -np.inf,
            float(b_val))
    # big-M avoidance: a^T p >= b + d_min + margin - M (1 - z)  <=>  a^T p - M z >= b + dm - M
    ws_lo, ws_hi = sc.workspace.bounds
    dm = sc.d_min + margin
    zi = i_z
    for k in range(1, K + 1):
        for A, b in faces:
            first = zi
            for a_row, b_val in zip(A, b, strict=True):
                min_ap = float(np.sum(np.minimum(a_row * ws_lo, a_row * ws_hi)))
                M = float(b_val + dm - min_ap) + 1.0
                ent = [(P(k, d), float(a_row[d])) for d in range(n) if a_row[d] != 0.0]
                add(ent + [(zi, -M)], float(b_val + dm - M), np.inf)
                zi += 1
            add([(j, 1.0) for j in range(first, zi)], 1.0, np.inf)

    A_con = sparse.csr_matrix((vals, (rows, cols)), shape=(r, n_var))
    c = np.zeros(n_var)
    if objective == "time":
        c[i_e : i_e + n_e] = 1.0
    else:
        c[i_s : i_s + n_s] = 1.0
        c[i_e : i_e + n_e] = 1e-3
    lb = np.full(n_var, -np.inf)
    ub = np.full(n_var, np.inf)
    lb[i_p : i_p + n] = ub[i_p : i_p + n] = p0
    lb[i_s:i_z] = 0.0
    lb[i_z:] = 0.0
    ub[i_z:] = 1.0
    integrality = np.zeros(n_var)
    integrality[i_z:] = 1
    res = milp(
        c,
        constraints=LinearConstraint(A_con, np.array(lo), np.array(hi)),
        integrality=integrality,
        bounds=Bounds(lb, ub),
        options={"time_limit": float(time_limit), "mip_rel_gap": float(mip_rel_gap),
                 "disp": False},
    )
    elapsed = time.perf_counter() - t0
    if res.x is None:
        raise MIPPathError(
            f"HiGHS found no feasible MIP path with K={K} steps ({res.message}); raise K or "
            "the time_limit"
        )
    pts = np.asarray(res.x[: n_p], dtype=np.float64).reshape(K + 1, n)
    inside = np.flatnonzero(sc.target.contains(pts, tol=1e-7))
    arrival = int(inside[0]) if inside.size else K
    return MIPPath(
        points=pts,
        solve_time=elapsed,
        objective=float(res.fun),
        n_binaries=int(n_z),
        status=str(res.message),
        arrival=arrival,
        info={"K": K, "v_max": v_max, "dt": dt, "objective": objective, "margin": margin,
              "n_constraints": int(r), "n_variables": int(n_var),
              "mip_gap": float(getattr(res, "mip_gap", float("nan")))},
    )
