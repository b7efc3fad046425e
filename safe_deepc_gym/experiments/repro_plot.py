"""Plotting helpers shared by the reproduction runners (``reproduction``, ``repro_scenes``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["draw_scene", "draw_sets", "mpl", "proj", "scene_views"]


def mpl() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def proj(poly: Any, dims: tuple[int, int]) -> FloatArray:
    """Vertices of the projection of ``poly`` onto the axes ``dims`` (convex hull order)."""
    V = np.asarray(poly.vertices())[:, list(dims)]
    if V.shape[0] > 2:
        from scipy.spatial import ConvexHull

        try:
            V = V[ConvexHull(V).vertices]
        except Exception:  # noqa: BLE001 - degenerate projection: draw the raw vertices
            pass
    return V


def draw_scene(ax: Any, scene: Any, dims: tuple[int, int] = (0, 1), *,
               obstacle_alpha: float = 1.0, inflated: bool = True) -> None:
    """Obstacles (grey), their ``d_min`` outline (2-D boxes), the target (red), axis limits."""
    from matplotlib.patches import FancyBboxPatch, Polygon

    for o in scene.obstacles:
        ax.add_patch(Polygon(proj(o, dims), closed=True, color="0.65", alpha=obstacle_alpha,
                             zorder=1))
        if scene.dim == 2 and inflated and o.is_box:
            lo, hi = o.bounds
            r = scene.d_min
            ax.add_patch(FancyBboxPatch(lo, hi[0] - lo[0], hi[1] - lo[1],
                                        boxstyle=f"round,pad={r}", fill=False, ec="0.45",
                                        ls=":", lw=0.8, zorder=1))
    ax.add_patch(Polygon(proj(scene.target, dims), closed=True, color="tab:red", zorder=3))
    lo, hi = scene.workspace.bounds
    ax.set_xlim(lo[dims[0]], hi[dims[0]])
    ax.set_ylim(lo[dims[1]], hi[dims[1]])
    ax.set_aspect("equal")


def draw_sets(ax: Any, sets: Any, dims: tuple[int, int], color: str, label: str,
              lw: float = 0.7, alpha: float = 0.6) -> None:
    """Outlines of the projections of ``sets``; ``label`` on the first one only."""
    from matplotlib.patches import Polygon

    for k, s in enumerate(sets):
        ax.add_patch(Polygon(proj(s, dims), closed=True, fill=False, ec=color, lw=lw,
                             alpha=alpha, label=label if k == 0 else None, zorder=2))


def scene_views(scene: Any) -> list[tuple[int, int]]:
    """The views drawn: x-y for a planar scene, x-y and x-z for a 3-D one."""
    return [(0, 1)] if scene.dim == 2 else [(0, 1), (0, 2)]
