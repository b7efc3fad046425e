"""Matplotlib views of a :class:`SafeSetPlan` (Figs. 3, 5 and 6 of the paper; a 3-D view).

Every function draws on a given axes and returns it; nothing is shown or saved here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry import Polytope
from .plan import SafeSetPlan


def _poly2d(ax: Any, P: Polytope, **kw: Any) -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(P.vertices(), closed=True, **kw))


def draw_scene(ax: Any, plan: SafeSetPlan) -> Any:
    """Workspace, obstacles (black), start (circle) and target (green) in 2-D."""
    sc = plan.scene
    _poly2d(ax, sc.workspace, fill=False, ec="k", lw=1.0)
    for o in sc.obstacles:
        _poly2d(ax, o, fc="0.2", ec="k")
    _poly2d(ax, sc.target, fc="tab:green", ec="tab:green")
    ax.plot(*sc.start, "o", color="tab:red", ms=5)
    lo, hi = sc.workspace.bounds
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    return ax


def plot_samples(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 3(a)/5(b): the distilled path and its samples."""
    draw_scene(ax, plan)
    ax.plot(*plan.waypoints.T, "-", color="tab:blue", lw=1)
    ax.plot(*plan.samples.T, ".", color="tab:red", ms=3)
    ax.set_title(f"samples ({len(plan.samples)})")
    return ax


def plot_search(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 5(a): the sampler's exploration, edges coloured by direction."""
    from matplotlib.collections import LineCollection

    draw_scene(ax, plan)
    E = np.asarray(plan.explored)
    if E.size:
        d = E[:, 1] - E[:, 0]
        ang = (np.arctan2(d[:, 1], d[:, 0]) + np.pi) / (2 * np.pi)
        ax.add_collection(LineCollection(list(E), colors=_cmap()(ang), lw=0.5))
    ax.plot(*plan.waypoints.T, "-", color="k", lw=1.5)
    ax.set_title(f"{plan.info.get('sampler', '')} search")
    return ax


def _cmap() -> Any:
    import matplotlib

    return matplotlib.colormaps["hsv"]


def plot_all_sets(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 3(b)/6(a): every set of Algorithm 2."""
    draw_scene(ax, plan)
    for S in plan.sets_before:
        _poly2d(ax, S, fill=False, ec="tab:blue", lw=0.6)
    ax.set_title(f"Algorithm 2: {plan.n_sets_before_simplification} sets")
    return ax


def plot_chain(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 6(b): the simplified chain, neighbour intersections and reference points."""
    draw_scene(ax, plan)
    colors = _cmap()(np.linspace(0, 0.9, max(1, plan.n_sets)))
    for i, S in enumerate(plan.sets):
        _poly2d(ax, S, fill=False, ec=colors[i], lw=1.0)
    for i in range(plan.n_sets - 1):
        _poly2d(
            ax, plan.sets[i].intersection(plan.sets[i + 1]), fc="lightblue", ec="none", alpha=0.8
        )
    ax.scatter(*plan.references.T, marker="*", c=colors[: len(plan.references)], s=40, zorder=5)
    ax.set_title(f"Algorithm 3: {plan.n_sets} sets")
    return ax


def _box_faces(P: Polytope) -> list[np.ndarray]:
    from scipy.spatial import ConvexHull

    V = P.vertices()
    hull = ConvexHull(V)
    return [V[s] for s in hull.simplices]


def plot_chain_3d(ax: Any, plan: SafeSetPlan, show_all: bool = False) -> Any:
    """3-D view: obstacles, the chain (or all sets), references and the path."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    sc = plan.scene
    for o in sc.obstacles:
        ax.add_collection3d(Poly3DCollection(_box_faces(o), fc="0.3", ec="none", alpha=0.5))
    sets = plan.sets_before if show_all else plan.sets
    colors = _cmap()(np.linspace(0, 0.9, max(1, len(sets))))
    for i, S in enumerate(sets):
        ax.add_collection3d(Poly3DCollection(_box_faces(S), fc=colors[i], ec="none", alpha=0.12))
    ax.plot(*plan.waypoints.T, "k-", lw=1)
    if len(plan.references):
        ax.scatter(*plan.references.T, marker="*", c="tab:red", s=30)
    ax.scatter(*sc.start, c="tab:red", s=20)
    lo, hi = sc.workspace.bounds
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set_title(f"{sc.name}: {len(sets)} sets")
    return ax
