"""Recovery input of the safety filter: regain clearance fastest when no safe set exists.

A measured output closer than ``d_min + margin`` to an obstacle (or than ``margin`` to the
workspace boundary) admits no safe set with the full margin, and one too close for even the
band set of :mod:`~safe_deepc_gym.wrappers.filter_sets` admits none at all. Such an output is a
*recovery state*: the filter applies the first input of the N-step plan that moves the
data-driven prediction furthest along the escape direction ``n`` (the normalised gradient of
the room ``min(clearance - d_min, wall distance)`` at ``p``, central differences), i.e. the LP

    max_v  sum_{k=1..N} n^T y_k(theta, v)   s.t.  v in U^{N-n_t}, terminal equilibrium,

with the filter's own predictor (:class:`~safe_deepc_gym.control.filter_qp.FilterQP`). The
step is reported as ``status="recovery"`` and counted (``stats["recovery"]``); without a
direction (zero gradient) or an LP solution the stop input is applied.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linprog

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_qp import FilterQP

__all__ = ["escape_direction", "recovery_input", "room"]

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


def recovery_input(qp: FilterQP, scene: Any, theta: FloatArray, p: FloatArray
                   ) -> FloatArray | None:
    """First input of the plan that regains clearance fastest (None: no direction or LP)."""
    n = escape_direction(scene, p)
    if n is None:
        return None
    K_th, k_c, Z = qp.free_inputs
    Yth, yc, Yv = qp.predicted
    Fu_v, fu_v = qp.input_rows
    N = Yth.shape[0] // p.size
    c = -(np.tile(n, N) @ (Yv @ Z))
    v0 = K_th @ theta + k_c
    try:
        res = linprog(c, A_ub=Fu_v @ Z, b_ub=fu_v - Fu_v @ v0, bounds=(None, None),
                      method="highs")
    except (ValueError, np.linalg.LinAlgError):
        return None
    if res.status != 0 or res.x is None or not np.all(np.isfinite(res.x)):
        return None
    v = v0 + Z @ res.x
    if float(np.max(Fu_v @ v - fu_v)) > 1e-7:  # independent check: the plan's inputs in U
        return None
    return np.asarray(v[: qp.n_u], dtype=np.float64)
