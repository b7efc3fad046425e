"""Grid shortest paths for Algorithm 2's input: A* / Dijkstra on the free cells of a grid.

A cell is free when its center is in the workspace with clearance ``> d_min + L/2``, ``L`` the
longest grid move: then every move between free cells keeps ``> d_min`` (clearance is
1-Lipschitz). The path from the start through the grid to the target's center is distilled to
line-of-sight waypoints and resampled (:mod:`.path`). When the target is unreachable the grid is
refined (halved) before a :class:`~safe_deepc_gym.planning.PlanningError` names the resolution.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..._typing import FloatArray
from ...geometry.normal_form import readonly
from .._errors import PlanningError
from ..scene_geometry import SceneGeometry
from .path import SampledPath, check_start, clear_mask, distill, resample, target_anchor

__all__ = ["astar_path", "default_resolution"]


def _offsets(dim: int, connectivity: int) -> NDArray[np.int64]:
    """Grid moves ``(k, dim)`` of the given connectivity (4/8 in 2-D, 6/26 in 3-D)."""
    allowed = {2: (4, 8), 3: (6, 26)}
    if dim not in allowed or connectivity not in allowed[dim]:
        raise PlanningError(
            f"connectivity {connectivity} is not available in {dim}-D; "
            f"choose one of {allowed.get(dim, (4, 8, 6, 26))}"
        )
    offs = np.array([o for o in itertools.product((-1, 0, 1), repeat=dim) if any(o)])
    if connectivity in (4, 6):
        offs = offs[np.abs(offs).sum(axis=1) == 1]
    return offs


def default_resolution(geom: SceneGeometry) -> float:
    """Grid resolution for a scene: about 4000 cells in 2-D and 12000 in 3-D."""
    ext = geom.ws_hi - geom.ws_lo
    target = 4000.0 if geom.dim == 2 else 12000.0
    return float((np.prod(ext) / target) ** (1.0 / geom.dim))


def _connect(
    geom: SceneGeometry,
    points: list[FloatArray],
    centers: FloatArray,
    margins: list[float],
    whats: list[str],
    resolution: float,
) -> list[int]:
    """Index of the nearest free cell center visible from each point (one batch per window)."""
    if centers.shape[0] == 0:
        raise PlanningError(
            f"no free grid cell at resolution {resolution:.4g} m: every cell is within "
            f"d_min = {geom.d_min} m (+ half a cell) of an obstacle or outside the workspace; "
            "the scene has no free space at this resolution - use a finer resolution"
        )
    orders = [np.argsort(np.linalg.norm(centers - pt, axis=1)) for pt in points]
    found: list[int | None] = [None] * len(points)
    open_ = list(range(len(points)))  # points still searching (windows left, none visible yet)
    for lo in (0, 64, 512):
        cands = {k: orders[k][lo : lo * 8 + 64] for k in open_}
        open_ = [k for k in open_ if cands[k].size]
        if not open_:
            break
        P0 = np.concatenate([np.repeat(points[k][None], cands[k].size, axis=0) for k in open_])
        P1 = np.concatenate([centers[cands[k]] for k in open_])
        mg = np.concatenate([np.full(cands[k].size, margins[k]) for k in open_])
        ok = clear_mask(geom, P0, P1, mg)
        at = 0
        for k in list(open_):
            hit = np.flatnonzero(ok[at : at + cands[k].size])
            at += cands[k].size
            if hit.size:
                found[k] = int(cands[k][hit[0]])
                open_.remove(k)
        if not open_:
            break
    for k, f in enumerate(found):
        if f is None:
            raise PlanningError(
                f"the {whats[k]} {points[k].tolist()} sees no free grid cell at resolution "
                f"{resolution:.4g} m without passing within d_min of an obstacle; use a finer "
                "resolution"
            )
    return [int(f) for f in found if f is not None]


def _csr_graph(free: NDArray[np.bool_], shape: tuple[int, ...],
               offsets: NDArray[np.int64], step: FloatArray) -> Any:
    """The sparse graph of the moves between free cells (scipy CSR matrix, edge weights).

    The graph is assembled directly in canonical CSR form (rows = free cells in flat order,
    columns ascending within a row, as the moves are sorted by their flat offset), so no COO
    conversion or index sort runs.
    """
    from scipy.sparse import csr_matrix

    N = free.size
    strides = np.array([int(np.prod(shape[i + 1 :])) for i in range(len(shape))])
    off_flat = offsets @ strides
    order = np.argsort(off_flat, kind="stable")
    free_g = free.reshape(shape)
    ok = np.zeros((N, order.size), dtype=bool)
    okg = ok.reshape(shape + (order.size,))
    for col, oi in enumerate(order):
        off = offsets[oi]
        # sources u with u + off inside the grid and both cells free
        sl_a = tuple(slice(max(0, -o), dim - max(0, o)) for o, dim in zip(off, shape, strict=True))
        sl_b = tuple(slice(max(0, o), dim - max(0, -o)) for o, dim in zip(off, shape, strict=True))
        okg[sl_a + (col,)] = free_g[sl_a] & free_g[sl_b]
    w = np.array([float(np.linalg.norm(offsets[oi] * step)) for oi in order])
    K = order.size
    indptr = np.zeros(N + 1, dtype=np.int32)
    np.cumsum(np.count_nonzero(ok, axis=1), out=indptr[1:])
    # every edge's target cell and weight, gathered in row-major (cell, move) order at once
    cols = (np.arange(N, dtype=np.int32)[:, None] + off_flat[order].astype(np.int32))[ok]
    return csr_matrix((np.broadcast_to(w, (N, K))[ok], cols, indptr), shape=(N, N))


def _dijkstra_csgraph(G: Any, s: int) -> tuple[FloatArray, NDArray[np.int64]]:
    """Dijkstra (scipy, compiled) from flat cell ``s`` on the graph of :func:`_csr_graph`."""
    from scipy.sparse.csgraph import dijkstra

    dist, pred = dijkstra(G, directed=True, indices=s, return_predecessors=True)
    return dist, np.where(pred < 0, -1, pred)


def _astar_heapq(free: NDArray[np.bool_], shape: tuple[int, ...], offsets: NDArray[np.int64],
                 step: FloatArray, s: int, g: int) -> tuple[FloatArray, NDArray[np.int64]]:
    """Pure-Python A* from flat cell ``s`` to ``g`` with the Euclidean heuristic."""
    N = free.size
    coords_all = np.array(np.unravel_index(np.arange(N), shape)).T
    goal_c = coords_all[g] * step
    dist = np.full(N, np.inf)
    pred = np.full(N, -1, dtype=np.int64)
    closed = np.zeros(N, dtype=bool)
    strides = np.array([int(np.prod(shape[i + 1 :])) for i in range(len(shape))])
    off_flat = offsets @ strides
    off_w = np.linalg.norm(offsets * step, axis=1)
    shp = np.array(shape)
    dist[s] = 0.0
    heap = [(float(np.linalg.norm(coords_all[s] * step - goal_c)), 0.0, s)]
    off_list = list(zip(off_flat.tolist(), off_w.tolist(), offsets.tolist(), strict=True))
    shape_l = shp.tolist()
    while heap:
        _, gc, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        if u == g:
            break
        cu = coords_all[u].tolist()
        for of, w, o in off_list:
            ok = True
            for ax in range(len(cu)):
                c = cu[ax] + o[ax]
                if c < 0 or c >= shape_l[ax]:
                    ok = False
                    break
            if not ok:
                continue
            v = u + of
            if not free[v] or closed[v]:
                continue
            nd = gc + w
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                hv = math.dist(
                    [c * st for c, st in zip(coords_all[v].tolist(), step.tolist(), strict=True)],
                    goal_c.tolist(),
                )
                heapq.heappush(heap, (nd + hv, nd, v))
    return np.where(closed, dist, np.inf), pred


def _grid_search(grid: _Grid, offsets: NDArray[np.int64], s: int, g: int, backend: str
                 ) -> tuple[list[int], NDArray[np.int64], FloatArray]:
    """Shortest path on the free grid from flat cell ``s`` to ``g``.

    Returns the path (flat cell indices), the predecessor array and the settled distances
    (``inf`` where not reached), both indexed by flat cell index.
    """
    if backend == "csgraph":
        if grid.graph is None:
            grid.graph = _csr_graph(grid.free, grid.shape, offsets, grid.step)
        dist, pred = _dijkstra_csgraph(grid.graph, s)
    elif backend == "heapq":
        dist, pred = _astar_heapq(grid.free, grid.shape, offsets, grid.step, s, g)
    else:
        raise PlanningError(f"backend must be 'csgraph' or 'heapq', got {backend!r}")
    if not np.isfinite(dist[g]):
        return [], pred, dist
    path = [g]
    while path[-1] != s:
        path.append(int(pred[path[-1]]))
    return path[::-1], pred, dist


def astar_path(
    geom: SceneGeometry,
    *,
    resolution: float | None = None,
    connectivity: int | None = None,
    spacing: float | None = None,
    backend: Literal["csgraph", "heapq"] = "csgraph",
    refine: int = 2,
) -> SampledPath:
    """Grid shortest path (A* / Dijkstra) with obstacles inflated by ``d_min``, then distilled.

    Parameters
    ----------
    geom : SceneGeometry
    resolution : float, optional
        Cell size (m); default :func:`default_resolution`. When the target is unreachable the grid
        is refined (halved) up to ``refine`` times before :class:`PlanningError` is raised.
    connectivity : int, optional
        4 or 8 in 2-D, 6 or 26 in 3-D (default 8 / 26).
    spacing : float, optional
        Spacing of the resampled samples (default: a quarter of the smallest cell side).
    backend : {"csgraph", "heapq"}
        ``csgraph``: scipy's compiled Dijkstra on the sparse free-grid graph (the default);
        ``heapq``: a pure-Python A* with the Euclidean heuristic. Both give shortest grid paths.
    refine : int
        How often the grid may be halved when the target is unreachable.

    Notes
    -----
    A cell is free when its center is in the workspace and has clearance
    ``> d_min + L/2`` with ``L`` the longest move: then every grid move keeps ``> d_min``
    (clearance is 1-Lipschitz). Clearance is exact for box obstacles and a lower bound otherwise.
    """
    n = geom.dim
    conn = connectivity if connectivity is not None else (8 if n == 2 else 26)
    offsets = _offsets(n, conn)
    res0 = default_resolution(geom) if resolution is None else float(resolution)
    if not (np.isfinite(res0) and res0 > 0):
        raise PlanningError(f"resolution must be a positive length, got {resolution}")
    start = check_start(geom)
    goal = target_anchor(geom)
    c0 = float(geom.clearance(start)[0])
    res = res0
    last_err: PlanningError | None = None
    for _ in range(refine + 1):
        try:
            return _astar_once(geom, start, goal, c0, res, conn, offsets, spacing, backend)
        except _Unreachable as e:
            last_err = e
            res *= 0.5
            if np.prod(np.ceil((geom.ws_hi - geom.ws_lo) / res)) > 4e6:
                break
    raise PlanningError(str(last_err)) from None


class _Grid:
    """The free cells of one grid of a scene (built once per scene, resolution and moves).

    The arrays are read-only: every plan of the scene at this resolution shares them (a
    :class:`~safe_deepc_gym.scenes.Scene` is immutable, so are its free cells).
    """

    __slots__ = ("shape", "step", "centers", "move", "free_idx", "free_centers", "free",
                 "graph")

    def __init__(self, geom: SceneGeometry, res: float, offsets: NDArray[np.int64]) -> None:
        lo, hi = geom.ws_lo, geom.ws_hi
        shape = tuple(np.maximum(np.ceil((hi - lo) / res - 1e-9).astype(int), 1).tolist())
        step = (hi - lo) / np.array(shape)
        axes = [lo[i] + (np.arange(shape[i]) + 0.5) * step[i] for i in range(geom.dim)]
        centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, geom.dim)
        move = float(np.max(np.linalg.norm(offsets * step, axis=1)))
        inside = geom.ws.contains(centers) if not geom.ws_box else np.ones(centers.shape[0], bool)
        clear = geom.grid_clearance_lower_bound(axes) > geom.d_safe + 0.5 * move
        free_idx = np.flatnonzero(inside & clear)
        free = np.zeros(int(np.prod(shape)), dtype=bool)
        free[free_idx] = True
        for x in (step, centers, free_idx, free):
            x.setflags(write=False)
        self.shape: tuple[int, ...] = shape
        self.move = move
        self.step: FloatArray = step
        self.centers: FloatArray = centers
        self.free_idx: NDArray[np.int64] = free_idx
        self.free_centers: FloatArray = readonly(centers[free_idx])
        self.free: NDArray[np.bool_] = free
        self.graph: Any = None  # the CSR graph of the moves, built on the first search


#: Grids kept per scene (the refinements of one plan and a few user resolutions).
_GRIDS_PER_SCENE = 6


def _grid(geom: SceneGeometry, res: float, conn: int, offsets: NDArray[np.int64]) -> _Grid:
    """The :class:`_Grid` of ``geom`` at resolution ``res`` with ``conn`` moves (cached)."""
    key = ("astar", res, conn)
    grid = geom.grids.get(key)
    if grid is None:
        grid = _Grid(geom, res, offsets)
        if len(geom.grids) >= _GRIDS_PER_SCENE:
            geom.grids.pop(list(geom.grids)[0], None)  # the oldest (a snapshot of the keys)
        geom.grids[key] = grid
    return grid  # type: ignore[no-any-return]


class _Unreachable(PlanningError):
    """No grid path at one resolution (the caller refines the grid)."""


def _astar_once(
    geom: SceneGeometry,
    start: FloatArray,
    goal: FloatArray,
    c0: float,
    res: float,
    conn: int,
    offsets: NDArray[np.int64],
    spacing: float | None,
    backend: str,
) -> SampledPath:
    """One grid search at resolution ``res`` (raises :class:`_Unreachable` without a path)."""
    t0 = time.perf_counter()
    grid = _grid(geom, res, conn, offsets)
    shape, step, centers, move, free_idx = (grid.shape, grid.step, grid.centers, grid.move,
                                            grid.free_idx)
    fc = grid.free_centers
    margin = max(0.5 * move, 0.2 * geom.d_min)
    start_margin = min(margin, 0.5 * (c0 - geom.d_safe))
    gc = float(geom.clearance(goal)[0])
    goal_margin = min(margin, 0.5 * (gc - geom.d_safe))
    si, gi = _connect(geom, [start, goal], fc, [start_margin, goal_margin],
                      ["start", "target center"], res)
    t1 = time.perf_counter()
    path, pred, dist = _grid_search(grid, offsets, int(free_idx[si]), int(free_idx[gi]), backend)
    t2 = time.perf_counter()
    if not path:
        raise _Unreachable(
            f"target unreachable: no grid path from start {start.tolist()} to the target at "
            f"resolution {res:.4g} m ({conn}-connected, cells need clearance > d_min + "
            f"{0.5 * move:.3g} m); the obstacles inflated by d_min = {geom.d_min} m separate them"
        )
    raw = np.vstack([start[None], centers[path], goal[None]])
    # candidates for line of sight: the turning points of the grid path (a straight run of moves
    # is one visible segment)
    cells = np.array(path)
    if cells.size > 2:
        mv = np.diff(centers[cells], axis=0)
        turn = np.flatnonzero(np.any(np.abs(np.diff(mv, axis=0)) > 1e-12, axis=1)) + 1
        keep = np.concatenate([[0], turn, [cells.size - 1]])
        corners = np.vstack([start[None], centers[cells[keep]], goal[None]])
    else:
        corners = raw
    # the grid path itself is visible step by step; distill it
    wp = distill(geom, corners, margin=margin, start_margin=start_margin)
    samples = resample(wp, spacing if spacing is not None else 0.25 * float(step.min()))
    t3 = time.perf_counter()
    settled = np.flatnonzero(np.isfinite(dist) & (dist <= dist[free_idx[gi]]) & (pred >= 0))
    explored = np.stack([centers[pred[settled]], centers[settled]], axis=1)
    return SampledPath(
        samples=samples,
        waypoints=wp,
        raw=raw,
        explored=explored,
        resolution=res,
        info={
            "sampler": "astar",
            "backend": backend,
            "connectivity": conn,
            "grid_shape": list(shape),
            "free_cells": int(free_idx.size),
            "t_grid": t1 - t0,
            "t_search": t2 - t1,
            "t_distill": t3 - t2,
        },
    )
