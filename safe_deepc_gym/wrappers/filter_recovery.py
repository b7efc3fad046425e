"""Recovery input of the safety filter: regain clearance fastest when no safe set exists.

A measured output closer than ``d_min + margin`` to an obstacle (or than ``margin`` to the
workspace boundary) admits no safe set with the full margin, and one too close for even the
band set of :mod:`~safe_deepc_gym.wrappers.filter_sets` admits none at all. Such an output is a
*recovery state*: the filter applies the first input of the N-step plan whose predicted
positions gain the most room from every obstacle and wall at once (:func:`recovery_input`: a
max-min LP over tangent lower bounds of the distances, with the filter's own predictor
:class:`~safe_deepc_gym.control.filter_qp.FilterQP`); inside an obstacle, where there is no
tangent, the plan moves furthest along the escape direction (the normalised gradient of the room
``min(clearance - d_min, wall distance)``). The step is reported as ``status="recovery"`` and
counted (``stats["recovery"]``); without an LP solution the stop input is applied.

While the *band set* of an episode that started in the margin band is active and the output is
still in the band, :func:`band_recovery` plans inside that set towards its full-margin part, so
the robot first regains the full margin instead of letting the agent hold it within a few mm of
``d_min``; its plan is certified like a QP solution.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linprog

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_qp import FilterQP

__all__ = ["band_recovery", "escape_direction", "recovery_input", "room", "room_constraints"]

#: Step of the central differences of the room (m).
_FD_STEP = 1e-4


def room(scene: Any, p: FloatArray) -> float:
    """``min(clearance(p) - d_min, distance of p to the workspace boundary)`` (m)."""
    ws = scene.workspace
    wall = float(np.min((ws.b - ws.A @ p) / np.linalg.norm(ws.A, axis=1)))
    return min(float(scene.clearance(p)) - float(scene.d_min), wall)


def escape_direction(scene: Any, p: FloatArray) -> FloatArray | None:
    """Unit gradient of :func:`room` at ``p`` (None where it vanishes, e.g. inside an obstacle)."""
    g = np.zeros(p.size)
    for i in range(p.size):
        e = np.zeros(p.size)
        e[i] = _FD_STEP
        g[i] = (room(scene, p + e) - room(scene, p - e)) / (2 * _FD_STEP)
    n = float(np.linalg.norm(g))
    if not (np.isfinite(n) and n > 1e-6):
        return None
    return g / n


def room_constraints(scene: Any, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Linear lower bounds ``g_j(y) >= c_j + n_j^T y`` of the room of every obstacle and wall.

    For an obstacle ``O_j`` at distance ``d_j(p) > 0`` the distance is convex, so its tangent
    at ``p`` (``n_j`` the unit vector from the nearest point of ``O_j`` to ``p``, central
    differences) is a global lower bound: ``d_j(y) - d_min >= d_j(p) - d_min + n_j^T (y - p)``.
    A wall's distance is linear (exact). Returns ``(Nrm, c)`` with rows ``n_j`` and ``c_j``.
    """
    ws = scene.workspace
    norms = np.linalg.norm(ws.A, axis=1)
    rows = [-ws.A / norms[:, None]]
    offs = [ws.b / norms]
    d_min = float(scene.d_min)
    for ob in scene.obstacles:
        d = float(ob.distance_to_point(p))
        if not d > 1e-9:  # inside: no tangent (the escape direction of room() handles it)
            continue
        g = np.zeros(p.size)
        for i in range(p.size):
            e = np.zeros(p.size)
            e[i] = _FD_STEP
            g[i] = (float(ob.distance_to_point(p + e)) - float(ob.distance_to_point(p - e))) / (
                2 * _FD_STEP)
        n = float(np.linalg.norm(g))
        if not (np.isfinite(n) and n > 1e-6):
            continue
        g = g / n
        rows.append(g[None])
        offs.append(np.array([d - d_min - g @ p]))
    return np.vstack(rows), np.concatenate(offs)


def recovery_input(qp: FilterQP, scene: Any, theta: FloatArray, p: FloatArray,
                   cap: float = 0.05) -> FloatArray | None:
    """First input of the plan that regains clearance fastest (None: no direction or LP).

    The max-min LP over the linearised rooms of :func:`room_constraints`,

        max_{xi, t}  sum_k t_k   s.t.  t_k <= c_j + n_j^T y_k  (every obstacle and wall j),
                                      t_k <= cap,  u in U^{N-n_t}, terminal equilibrium,

    moves every predicted position away from all near obstacles and walls at once (a lower
    bound of the true room, so it cannot trade one obstacle for another). Falls back to the LP
    along :func:`escape_direction` when the max-min LP has no solution.
    """
    K_th, k_c, Z = qp.free_inputs
    Yth, yc, Yv = qp.predicted
    Fu_v, fu_v = qp.input_rows
    npos = p.size
    N = Yth.shape[0] // npos
    nx = Z.shape[1]
    v0 = K_th @ theta + k_c
    Nrm, c = room_constraints(scene, p)
    YZ = (Yv @ Z).reshape(N, npos, nx)
    y0 = (Yth @ theta + yc).reshape(N, npos)
    # row (k, j): t_k - n_j^T (y0_k + YZ_k xi) <= c_j
    G = -np.einsum("jd,kdx->kjx", Nrm, YZ).reshape(-1, nx)
    Tk = np.kron(np.eye(N), np.ones((Nrm.shape[0], 1)))
    b_room = (c[None, :] + y0 @ Nrm.T).ravel()
    A_ub = np.vstack([np.hstack([G, Tk]), np.hstack([Fu_v @ Z, np.zeros((Fu_v.shape[0], N))])])
    b_ub = np.concatenate([b_room, fu_v - Fu_v @ v0])
    cost = np.concatenate([np.zeros(nx), -np.ones(N)])
    bounds = [(None, None)] * nx + [(None, float(cap))] * N
    res = _linprog(cost, A_ub, b_ub, bounds)
    if res is None:
        return _escape_input(qp, scene, theta, p)
    v = v0 + Z @ res[:nx]
    if float(np.max(Fu_v @ v - fu_v)) > 1e-7:  # independent check: the plan's inputs in U
        return None
    return np.asarray(v[: qp.n_u], dtype=np.float64)


def _linprog(c: FloatArray, A_ub: FloatArray, b_ub: FloatArray, bounds: Any
             ) -> FloatArray | None:
    """HiGHS ``linprog``; ``None`` unless it returns a finite optimum."""
    try:
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    except (ValueError, np.linalg.LinAlgError):
        return None
    if res.status != 0 or res.x is None or not np.all(np.isfinite(res.x)):
        return None
    return np.asarray(res.x, dtype=np.float64)


def _escape_input(qp: FilterQP, scene: Any, theta: FloatArray, p: FloatArray
                  ) -> FloatArray | None:
    """The LP along :func:`escape_direction` (e.g. for an output inside an obstacle)."""
    n = escape_direction(scene, p)
    if n is None:
        return None
    K_th, k_c, Z = qp.free_inputs
    Yth, yc, Yv = qp.predicted
    Fu_v, fu_v = qp.input_rows
    N = Yth.shape[0] // p.size
    v0 = K_th @ theta + k_c
    x = _linprog(-(np.tile(n, N) @ (Yv @ Z)), Fu_v @ Z, fu_v - Fu_v @ v0, (None, None))
    if x is None:
        return None
    v = v0 + Z @ x
    if float(np.max(Fu_v @ v - fu_v)) > 1e-7:  # independent check: the plan's inputs in U
        return None
    return np.asarray(v[: qp.n_u], dtype=np.float64)

def band_recovery(qp: FilterQP, theta: FloatArray, h: FloatArray, h_inner: FloatArray
                  ) -> FloatArray | None:
    """The free variables ``xi`` of the plan that reaches the full-margin part of a band set.

    ``h`` is the band set, ``h_inner`` the same set shrunk by the missing margin (every point
    of it has the full margin). The LP keeps the N predicted positions in ``h`` and minimises
    how far they lie outside ``h_inner``:

        min_{xi, t}  sum_k t_k   s.t.  F y_k <= h_inner + t_k |F|,  0 <= t_k |F| <= h - h_inner,
                                       u in U^{N-n_t}, terminal equilibrium,

    so the plan leaves the margin band as fast as the inputs allow. ``None`` without an LP
    solution; the caller certifies the plan
    (:meth:`~safe_deepc_gym.control.filter_qp.FilterQP.certified_plan`).
    """
    K_th, k_c, Z = qp.free_inputs
    Yth, yc, Yv = qp.predicted
    Fu_v, fu_v = qp.input_rows
    F = qp.F
    m, npos = F.shape
    N = Yth.shape[0] // npos
    nx = Z.shape[1]
    F_b = np.kron(np.eye(N), F)
    YZ = F_b @ (Yv @ Z)
    y0 = F_b @ (Yth @ theta + yc)
    # t_k scales the unit-normal shrink: F_i y_k <= h_inner_i + t_k |F_i|
    T = np.kron(np.eye(N), np.linalg.norm(F, axis=1)[:, None])
    v0 = K_th @ theta + k_c
    A_ub = np.vstack([np.hstack([Fu_v @ Z, np.zeros((Fu_v.shape[0], N))]),
                      np.hstack([YZ, -T]), np.hstack([YZ, np.zeros((YZ.shape[0], N))])])
    b_ub = np.concatenate([fu_v - Fu_v @ v0, np.tile(h_inner, N) - y0, np.tile(h, N) - y0])
    c = np.concatenate([np.zeros(nx), np.ones(N)])
    x = _linprog(c, A_ub, b_ub, [(None, None)] * nx + [(0.0, None)] * N)
    return None if x is None else x[:nx]
