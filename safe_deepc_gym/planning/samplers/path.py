"""What a sampler hands to Algorithm 2, and the path utilities both samplers share.

A :class:`SampledPath`'s ``samples`` meet Algorithm 2's input conditions: the start first, the
last sample inside the target, every other sample at clearance ``> d_min`` and every straight
segment between consecutive samples at clearance ``> d_min`` (checked exactly, in metres).

The raw path (grid cells or tree nodes) is *distilled* (Fig. 5b): pruned to line-of-sight
waypoints (:func:`distill`), then resampled at a fixed spacing (:func:`resample`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._typing import BoolArray, FloatArray
from .._errors import PlanningError
from ..scene_geometry import SceneGeometry

__all__ = ["SampledPath", "check_start", "clear_mask", "distill", "resample", "target_anchor"]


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


def target_anchor(geom: SceneGeometry) -> FloatArray:
    """Chebyshev center of the target: where the paths end (condition (iii) checked)."""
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


def check_start(geom: SceneGeometry) -> FloatArray:
    """The scene's start, checked to have clearance ``> d_min`` (else no safe set holds it)."""
    s = np.asarray(geom.scene.start, dtype=float)
    c = float(geom.clearance(s)[0])
    if not c > geom.d_safe:
        raise PlanningError(
            f"start {s.tolist()} is {c:.6g} m from the nearest obstacle, within d_min = "
            f"{geom.d_min} m: no safe set contains it; move the start or lower d_min"
        )
    return s


def clear_mask(geom: SceneGeometry, P0: FloatArray, P1: FloatArray,
               margin: float | FloatArray) -> BoolArray:
    """Whether each segment ``[P0_k, P1_k]`` keeps more than ``d_safe + margin`` (exact).

    ``margin`` is a scalar or one value per segment (:meth:`SceneGeometry.segments_clear`).
    """
    thr = np.broadcast_to(geom.d_safe + np.asarray(margin, dtype=float), (P0.shape[0],))
    return geom.segments_clear(P0, P1, thr)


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
    visible point; consecutive raw points must be visible to each other. The first chunk of
    every point is tested in one batch up front (the greedy scan visits few points, but one
    call per visited point cost more than the batch); further chunks are tested when reached.
    """
    out = [raw[0]]
    i = 0
    last = raw.shape[0] - 1
    # first chunks: j in i + 1 .. min(last, i + chunk) for every i
    ii, jj = np.triu_indices(raw.shape[0], 1)
    band = jj - ii <= chunk
    ii, jj = ii[band], jj[band]
    first = clear_mask(geom, raw[ii], raw[jj], np.where(ii == 0, start_margin, margin))
    starts = np.searchsorted(ii, np.arange(raw.shape[0] + 1))
    while i < last:
        mg = start_margin if i == 0 else margin
        best = i + 1
        j0 = i + 1
        while j0 <= last:
            js = np.arange(j0, min(last, j0 + chunk - 1) + 1)
            if j0 == i + 1:
                ok = first[starts[i] : starts[i + 1]]
            else:
                ok = clear_mask(geom, np.repeat(raw[i][None], js.size, axis=0), raw[js], mg)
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
    D = waypoints[1:] - waypoints[:-1]
    ks = np.array([max(1, math.ceil(float(np.linalg.norm(d)) / spacing)) for d in D],
                  dtype=np.int64).reshape(-1)
    seg = np.repeat(np.arange(ks.size), ks)  # the segment of every new point
    j = np.arange(seg.size) - np.repeat(np.cumsum(ks) - ks, ks) + 1  # 1..k within it
    t = (j / ks[seg])[:, None]
    return np.concatenate([waypoints[:1], waypoints[:-1][seg] + t * D[seg]], axis=0)
