"""Path samplers that produce Algorithm 2's input: A* on a grid and a seeded RRT*.

Both return a :class:`SampledPath` whose ``samples`` meet Algorithm 2's input conditions: the start
first, the last sample inside the target, every other sample at clearance ``> d_min`` and every
straight segment between consecutive samples at clearance ``> d_min`` (checked exactly).

The raw path (grid cells or tree nodes) is *distilled* (Fig. 5b): pruned to line-of-sight
waypoints, then resampled at a fixed spacing.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ._errors import PlanningError
from .safe_set import SceneGeometry

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SampledPath:
    """A sampler's output.

    Attributes
    ----------
    samples : (N, n) array
        Algorithm 2's input ``y_0^s = y_start, ..., y_N^s in target``.
    waypoints : (w, n) array
        The distilled line-of-sight polyline (start ... target anchor).
    raw : (r, n) array
        The grid cell centers / tree nodes of the raw path.
    explored : (e, 2, n) array
        Explored edges (A*: predecessor -> cell of the settled cells; RRT*: tree edges), for plots.
    resolution : float or None
        Grid resolution used (A* only).
    info : dict
        Backend, connectivity, counts and timings.
    """

    samples: FloatArray
    waypoints: FloatArray
    raw: FloatArray
    explored: FloatArray
    resolution: float | None = None
    info: dict[str, Any] = field(default_factory=dict)


def _offsets(dim: int, connectivity: int) -> NDArray[np.int64]:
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


def _target_anchor(geom: SceneGeometry) -> FloatArray:
    scene = geom.scene
    c, r = scene.target.chebyshev_center()
    if r <= 1e-12:
        raise PlanningError(
            f"the target set {scene.target} is degenerate (inner radius {r:.3g}); give it a volume"
        )
    c = np.asarray(c, dtype=float)
    if not geom.clearance(c)[0] > geom.d_safe:
        raise PlanningError(
            f"the target center {c.tolist()} is within d_min = {geom.d_min} m of an obstacle; "
            "the target set itself must keep d_min (condition (iii))"
        )
    return c


def _check_start(geom: SceneGeometry) -> FloatArray:
    s = np.asarray(geom.scene.start, dtype=float)
    c = float(geom.clearance(s)[0])
    if not c > geom.d_safe:
        raise PlanningError(
            f"start {s.tolist()} is {c:.6g} m from the nearest obstacle, within d_min = "
            f"{geom.d_min} m: no safe set contains it; move the start or lower d_min"
        )
    return s


def _clear_mask(
    geom: SceneGeometry, P0: FloatArray, P1: FloatArray, margin: float
) -> NDArray[np.bool_]:
    if P0.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return geom.segment_clearance(P0, P1) > geom.d_safe + margin


def distill(
    geom: SceneGeometry,
    raw: FloatArray,
    margin: float,
    start_margin: float,
    chunk: int = 48,
) -> FloatArray:
    """Prune a polyline to line-of-sight waypoints (greedy: the furthest visible point).

    Visibility means an exact segment clearance ``> d_min + margin`` (``start_margin`` for the
    segments leaving the first point). Candidates are scanned in chunks until a chunk holds no
    visible point; consecutive raw points must be visible to each other.
    """
    out = [raw[0]]
    i = 0
    last = raw.shape[0] - 1
    while i < last:
        mg = start_margin if i == 0 else margin
        best = i + 1
        j0 = i + 1
        while j0 <= last:
            js = np.arange(j0, min(last, j0 + chunk - 1) + 1)
            ok = _clear_mask(geom, np.repeat(raw[i][None], js.size, axis=0), raw[js], mg)
            if not np.any(ok):
                break
            best = int(js[np.flatnonzero(ok)[-1]])
            j0 = js[-1] + 1
        out.append(raw[best])
        i = best
    return np.array(out)


def resample(waypoints: FloatArray, spacing: float) -> FloatArray:
    """Points along a polyline at most ``spacing`` apart (all waypoints kept)."""
    if not spacing > 0:
        raise PlanningError(f"sample spacing must be > 0, got {spacing}")
    pts = [waypoints[:1]]
    for a, b in itertools.pairwise(waypoints):
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        t = np.arange(1, k + 1)[:, None] / k
        pts.append(a + t * (b - a))
    return np.concatenate(pts, axis=0)


def _connect(
    geom: SceneGeometry,
    point: FloatArray,
    centers: FloatArray,
    margin: float,
    what: str,
    resolution: float,
) -> int:
    """Index of the nearest free cell center visible from ``point``."""
    if centers.shape[0] == 0:
        raise PlanningError(
            f"no free grid cell at resolution {resolution:.4g} m: every cell is within "
            f"d_min = {geom.d_min} m (+ half a cell) of an obstacle or outside the workspace; "
            "the scene has no free space at this resolution - use a finer resolution"
        )
    d = np.linalg.norm(centers - point, axis=1)
    order = np.argsort(d)
    for lo in (0, 64, 512):
        cand = order[lo : lo * 8 + 64]
        if cand.size == 0:
            break
        ok = _clear_mask(geom, np.repeat(point[None], cand.size, axis=0), centers[cand], margin)
        if np.any(ok):
            return int(cand[np.flatnonzero(ok)[0]])
    raise PlanningError(
        f"the {what} {point.tolist()} sees no free grid cell at resolution {resolution:.4g} m "
        "without passing within d_min of an obstacle; use a finer resolution"
    )


def _grid_search(
    free_idx: NDArray[np.int64],
    shape: tuple[int, ...],
    offsets: NDArray[np.int64],
    step: FloatArray,
    s: int,
    g: int,
    backend: str,
) -> tuple[list[int], NDArray[np.int64], FloatArray]:
    """Shortest path on the free grid from flat cell ``s`` to ``g``.

    Returns the path (flat cell indices), the predecessor array and the settled distances
    (``inf`` where not reached), both indexed by flat cell index.
    """
    N = int(np.prod(shape))
    free = np.zeros(N, dtype=bool)
    free[free_idx] = True
    free_g = free.reshape(shape)
    if backend == "csgraph":
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra

        flat = np.arange(N).reshape(shape)
        src, dst, wts = [], [], []
        for off in offsets:
            if tuple(off) < (0,) * len(off):
                continue  # each undirected edge once
            sl_a = tuple(
                slice(max(0, -o), dim - max(0, o)) for o, dim in zip(off, shape, strict=True)
            )
            sl_b = tuple(
                slice(max(0, o), dim - max(0, -o)) for o, dim in zip(off, shape, strict=True)
            )
            both = free_g[sl_a] & free_g[sl_b]
            a = flat[sl_a][both]
            b = flat[sl_b][both]
            w = float(np.linalg.norm(off * step))
            src += [a, b]
            dst += [b, a]
            wts.append(np.full(2 * a.size, w))
        src_a = np.concatenate(src) if src else np.zeros(0, dtype=np.int64)
        dst_a = np.concatenate(dst) if dst else np.zeros(0, dtype=np.int64)
        w_a = np.concatenate(wts) if wts else np.zeros(0)
        G = csr_matrix((w_a, (src_a, dst_a)), shape=(N, N))
        dist, pred = dijkstra(G, directed=True, indices=s, return_predecessors=True)
        pred = np.where(pred < 0, -1, pred)
    elif backend == "heapq":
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
                        [
                            c * st
                            for c, st in zip(coords_all[v].tolist(), step.tolist(), strict=True)
                        ],
                        goal_c.tolist(),
                    )
                    heapq.heappush(heap, (nd + hv, nd, v))
        dist = np.where(closed, dist, np.inf)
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
        Spacing of the resampled samples (default: the resolution).
    backend : {"csgraph", "heapq"}
        ``csgraph``: scipy's compiled Dijkstra on the sparse free-grid graph (faster here);
        ``heapq``: a pure-Python A* with the Euclidean heuristic. Both give shortest grid paths.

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
    start = _check_start(geom)
    goal = _target_anchor(geom)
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


class _Unreachable(PlanningError):
    pass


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
    import time

    t0 = time.perf_counter()
    lo, hi = geom.ws_lo, geom.ws_hi
    shape = tuple(np.maximum(np.ceil((hi - lo) / res - 1e-9).astype(int), 1).tolist())
    step = (hi - lo) / np.array(shape)
    axes = [lo[i] + (np.arange(shape[i]) + 0.5) * step[i] for i in range(geom.dim)]
    centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, geom.dim)
    move = float(np.max(np.linalg.norm(offsets * step, axis=1)))
    inside = geom.ws.contains(centers) if not geom.ws_box else np.ones(centers.shape[0], bool)
    clear = geom.clearance_lower_bound(centers) > geom.d_safe + 0.5 * move
    free_idx = np.flatnonzero(inside & clear)
    fc = centers[free_idx]
    margin = max(0.5 * move, 0.2 * geom.d_min)
    start_margin = min(margin, 0.5 * (c0 - geom.d_safe))
    gc = float(geom.clearance(goal)[0])
    goal_margin = min(margin, 0.5 * (gc - geom.d_safe))
    si = _connect(geom, start, fc, start_margin, "start", res)
    gi = _connect(geom, goal, fc, goal_margin, "target center", res)
    t1 = time.perf_counter()
    path, pred, dist = _grid_search(
        free_idx, shape, offsets, step, int(free_idx[si]), int(free_idx[gi]), backend
    )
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


def rrt_star_path(
    geom: SceneGeometry,
    *,
    seed: int | None = 0,
    max_iter: int = 4000,
    step: float | None = None,
    goal_bias: float = 0.05,
    extra_iter: int = 500,
    spacing: float | None = None,
) -> SampledPath:
    """Seeded RRT* (Karaman & Frazzoli) with exact segment checks, then distilled.

    Parameters
    ----------
    seed : int or None
        Seed of the sampler (equal seeds give equal paths).
    max_iter : int
        Iteration budget; :class:`PlanningError` when the target was not reached.
    step : float, optional
        Steering step (default 5 % of the largest workspace extent).
    goal_bias : float
        Probability of sampling the target center.
    extra_iter : int
        Iterations spent improving (rewiring) after the first solution.
    spacing : float, optional
        Resampling spacing (default ``step / 4``).
    """
    import time

    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = geom.dim
    start = _check_start(geom)
    goal = _target_anchor(geom)
    eta = float(step) if step is not None else 0.05 * geom.extent
    if not eta > 0:
        raise PlanningError(f"step must be > 0, got {step}")
    lo, hi = geom.ws_lo, geom.ws_hi
    nodes = np.empty((max_iter + 2, n))
    parent = np.full(max_iter + 2, -1, dtype=np.int64)
    cost = np.zeros(max_iter + 2)
    nodes[0] = start
    N = 1
    vol = float(np.prod(hi - lo))
    gamma = 2.0 * (1 + 1 / n) ** (1 / n) * vol ** (1 / n)
    c0 = float(geom.clearance(start)[0])
    margin = min(0.02 * eta, 0.5 * (c0 - geom.d_safe))
    best_goal = (-1, np.inf)
    first_it = None
    for it in range(max_iter):
        if first_it is not None and it - first_it > extra_iter:
            break
        x = goal if rng.random() < goal_bias else lo + rng.random(n) * (hi - lo)
        d = np.linalg.norm(nodes[:N] - x, axis=1)
        near_i = int(np.argmin(d))
        if d[near_i] < 1e-12:
            continue
        new = nodes[near_i] + (x - nodes[near_i]) * min(1.0, eta / d[near_i])
        if not geom.ws.contains(new) or not geom.clearance(new)[0] > geom.d_safe + margin:
            continue
        r = min(eta * 1.5, gamma * (math.log(N + 1) / (N + 1)) ** (1 / n))
        dn = np.linalg.norm(nodes[:N] - new, axis=1)
        nb = np.flatnonzero(dn <= max(r, d[near_i] * 1.0001))
        ok = _clear_mask(geom, nodes[nb], np.repeat(new[None], nb.size, axis=0), margin)
        nb = nb[ok]
        if nb.size == 0:
            continue
        tot = cost[nb] + dn[nb]
        j = int(np.argmin(tot))
        nodes[N] = new
        parent[N] = nb[j]
        cost[N] = tot[j]
        me = N
        N += 1
        # rewire
        better = cost[me] + dn[nb] < cost[nb] - 1e-12
        for v in nb[better]:
            if v == parent[me]:
                continue
            delta = cost[me] + dn[v] - cost[v]
            parent[v] = me
            # propagate the cost change to the subtree of v
            sub = [int(v)]
            while sub:
                u = sub.pop()
                cost[u] += delta
                sub.extend(np.flatnonzero(parent[:N] == u).tolist())
        dg = float(np.linalg.norm(new - goal))
        if dg <= eta and _clear_mask(geom, new[None], goal[None], margin)[0]:
            if cost[me] + dg < best_goal[1]:
                best_goal = (me, cost[me] + dg)
                if first_it is None:
                    first_it = it
    if best_goal[0] < 0:
        raise PlanningError(
            f"target unreachable: RRT* (seed {seed}) found no path in {max_iter} iterations "
            f"with step {eta:.3g} m; raise max_iter, or check that the target is reachable"
        )
    # recompute the best goal connection with final costs
    cand = np.flatnonzero(np.linalg.norm(nodes[:N] - goal, axis=1) <= eta)
    cand = cand[_clear_mask(geom, nodes[cand], np.repeat(goal[None], cand.size, axis=0), margin)]
    b = int(cand[np.argmin(cost[cand] + np.linalg.norm(nodes[cand] - goal, axis=1))])
    chain = [b]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    raw = np.vstack([nodes[chain[::-1]], goal[None]])
    t1 = time.perf_counter()
    wp = distill(geom, raw, margin=margin, start_margin=margin)
    samples = resample(wp, spacing if spacing is not None else eta / 4)
    explored = np.stack([nodes[parent[1:N]], nodes[1:N]], axis=1)
    return SampledPath(
        samples=samples,
        waypoints=wp,
        raw=raw,
        explored=explored,
        resolution=None,
        info={
            "sampler": "rrtstar",
            "seed": seed,
            "nodes": int(N),
            "iterations": int(it + 1),
            "t_tree": t1 - t0,
            "t_distill": time.perf_counter() - t1,
        },
    )
