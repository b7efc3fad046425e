"""The free space of a scene on a grid: where a robot may be, and where it has the most room.

A point is *free* when it lies in the workspace with clearance above ``d_min``. On a grid of
cells (cell centres tested) the free cells show whether start and target are connected
(face-connected components) and which grid point is farthest from every obstacle and from the
workspace boundary (:func:`roomiest_point`, where data are collected).
"""

from __future__ import annotations

import numpy as np

from .._typing import BoolArray, FloatArray
from .scene import Scene

__all__ = ["connected", "free_grid", "roomiest_point"]


def free_grid(scene: Scene, resolution: float) -> tuple[BoolArray, FloatArray, FloatArray]:
    """Free cells of a grid of cell size about ``resolution`` (m) over the workspace box.

    Returns
    -------
    free : ndarray of bool
        One entry per cell (``indexing="ij"``).
    lo : ndarray
        Lower corner of the grid (m).
    step : ndarray
        Cell sizes per axis (m).
    """
    lo, hi = scene.workspace.bounds
    shape = np.maximum(np.ceil((hi - lo) / resolution).astype(int), 1)
    axes = [
        lo[i] + (np.arange(shape[i]) + 0.5) * (hi[i] - lo[i]) / shape[i] for i in range(len(lo))
    ]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    free = scene.workspace.contains(pts) & (scene.clearance_lower_bound(pts) > scene.d_min)
    return free.reshape(tuple(shape)), lo, (hi - lo) / shape


def connected(scene: Scene, resolution: float) -> bool:
    """Grid check (face-connected cells with clearance > d_min) that start and target connect."""
    from scipy.ndimage import label

    free, lo, step = free_grid(scene, resolution)
    shape = np.array(free.shape)

    def cell(p: FloatArray) -> tuple[int, ...]:
        return tuple(np.clip(((p - lo) / step).astype(int), 0, shape - 1).tolist())

    s, goal = cell(scene.start), cell(scene.target.center)
    if not free[goal]:
        return False
    free = free.copy()
    free[s] = True
    labels, _ = label(free)
    return bool(labels[s] == labels[goal] != 0)


def roomiest_point(scene: Scene, n_grid: int = 60) -> FloatArray:
    """The grid point farthest from every obstacle and from the workspace boundary.

    Data are collected there, so that an excited robot has the most room around it.
    """
    lo, hi = scene.workspace.bounds
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(scene.dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
    wall = np.min(np.minimum(pts - lo, hi - pts), axis=1)
    room = np.minimum(scene.clearance(pts) - scene.d_min, wall)
    return np.asarray(pts[int(np.argmax(room))], dtype=np.float64)
