"""Seeded RRT* (Karaman & Frazzoli) for Algorithm 2's input, with exact segment checks.

Nodes keep clearance ``> d_min`` plus a small margin and every tree edge is checked exactly;
after the first connection to the target the tree keeps rewiring for a while, then the cheapest
path is distilled and resampled (:mod:`.path`). Equal seeds give equal paths.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .._errors import PlanningError
from ..scene_geometry import SceneGeometry
from .path import SampledPath, check_start, clear_mask, distill, resample, target_anchor

__all__ = ["rrt_star_path"]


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
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = geom.dim
    start = check_start(geom)
    goal = target_anchor(geom)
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
        ok = clear_mask(geom, nodes[nb], np.repeat(new[None], nb.size, axis=0), margin)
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
        if dg <= eta and clear_mask(geom, new[None], goal[None], margin)[0]:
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
    cand = cand[clear_mask(geom, nodes[cand], np.repeat(goal[None], cand.size, axis=0), margin)]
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
