"""Matplotlib views of a :class:`SafeSetPlan` (Figs. 3, 5 and 6 of the paper; a 3-D view).

Every function draws on a given axes and returns it; nothing is shown or saved here. Every mark
has a legend entry (workspace, obstacles, the ``d_min`` band around them, start, target set and
its centre, paths, sets, references), the axes are labelled in metres and the titles name the
algorithm. :func:`draw_scene` is also the base of the demo's trajectory figure.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._typing import FloatArray
from ..geometry import Polytope
from .plan import SafeSetPlan

__all__ = ["band_outline", "draw_scene", "figure_legend", "plot_all_sets", "plot_chain",
           "plot_chain_3d", "plot_samples", "plot_search", "projected", "sampler_name",
           "set_shape_name"]

_AXES = ("x (m)", "y (m)", "z (m)")
_SAMPLERS = {"astar": "A*", "rrtstar": "RRT*"}
_SHAPES = {"homothety": "homothetic", "box": "box", "iris": "IRIS"}


def projected(P: Polytope, dims: tuple[int, int] = (0, 1)) -> FloatArray:
    """Vertices of the projection of ``P`` onto the axes ``dims`` (convex hull order)."""
    V = np.asarray(P.vertices())[:, list(dims)]
    if V.shape[0] > 3:
        from scipy.spatial import ConvexHull

        try:
            V = V[ConvexHull(V).vertices]
        except Exception:  # noqa: BLE001 - degenerate projection: the raw vertices
            pass
    return V


def band_outline(P: Polytope, r: float, dims: tuple[int, int] = (0, 1)) -> FloatArray:
    """Outline of the points within ``r`` of ``P`` (projected onto ``dims``), hull order.

    The Minkowski sum of the (convex) projection with a disc of radius ``r``: the boundary of
    the ``d_min`` band the safe sets keep clear of.
    """
    from scipy.spatial import ConvexHull

    V = projected(P, dims)
    ang = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    disc = r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    pts = (V[:, None, :] + disc[None, :, :]).reshape(-1, 2)
    return pts[ConvexHull(pts).vertices]


def sampler_name(plan: SafeSetPlan) -> str:
    """``"A*"`` or ``"RRT*"`` (the sampler recorded in ``plan.info``)."""
    s = str(plan.info.get("sampler", "astar"))
    return _SAMPLERS.get(s, s)


def set_shape_name(plan: SafeSetPlan) -> str:
    """``"homothetic"``, ``"box"`` or ``"IRIS"`` (the set shape recorded in ``plan.info``)."""
    s = str(plan.info.get("set_shape", "homothety"))
    return _SHAPES.get(s, s)


def _poly(ax: Any, V: FloatArray, **kw: Any) -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(V, closed=True, **kw))


def draw_scene(ax: Any, plan: Any, dims: tuple[int, int] = (0, 1), *,
               d_min: float | None = None, band: bool = True) -> Any:
    """Workspace, obstacles, their ``d_min`` band, start and target (outline + centre) in 2-D.

    Parameters
    ----------
    ax : matplotlib axes
    plan : SafeSetPlan or Scene
        The scene (``plan.scene`` of a plan).
    dims : (int, int)
        The axes drawn (a projection for 3-D scenes).
    d_min : float, optional
        Width of the band drawn around the obstacles (default the scene's ``d_min``).
    band : bool
        Draw the band.
    """
    sc = getattr(plan, "scene", plan)
    r = float(sc.d_min if d_min is None else d_min)
    _poly(ax, projected(sc.workspace, dims), fill=False, ec="k", lw=1.0, label="workspace")
    for k, o in enumerate(sc.obstacles):
        _poly(ax, projected(o, dims), fc="0.3", ec="k", zorder=2,
              label="obstacles" if k == 0 else None)
        if band and r > 0:
            _poly(ax, band_outline(o, r, dims), fill=False, ec="0.35", ls=":", lw=0.9, zorder=2,
                  label=f"$d_{{min}}$ = {r:g} m band" if k == 0 else None)
    lo_t, hi_t = sc.target.bounds
    size = " x ".join(f"{100 * (hi_t[d] - lo_t[d]):.1f}" for d in dims)
    _poly(ax, projected(sc.target, dims), fc="none", ec="tab:red", lw=1.5, zorder=6,
          label=f"target set ({size} cm)")
    c = np.asarray(sc.target.center)
    ax.plot(c[dims[0]], c[dims[1]], "o", mfc="none", mec="tab:red", mew=1.2, ms=14, zorder=7,
            label="ring around the target", ls="none")
    ax.plot(sc.start[dims[0]], sc.start[dims[1]], "o", color="tab:green", mec="k", ms=6,
            zorder=7, label="start", ls="none")
    lo, hi = sc.workspace.bounds
    ax.set_xlim(lo[dims[0]], hi[dims[0]])
    ax.set_ylim(lo[dims[1]], hi[dims[1]])
    ax.set_aspect("equal")
    ax.set_xlabel(_AXES[dims[0]])
    ax.set_ylabel(_AXES[dims[1]])
    return ax


def figure_legend(fig: Any, ncol: int = 4, fontsize: float = 7) -> Any:
    """One legend below the axes of ``fig`` for every labelled mark of all its axes.

    The axes' own legends are removed (each mark is listed once); returns the legend.
    """
    handles: dict[str, Any] = {}
    for ax in fig.axes:
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    return fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=ncol,
                      fontsize=fontsize, frameon=False)


def _legend(ax: Any, **kw: Any) -> None:
    ax.legend(fontsize=6, loc=kw.pop("loc", "lower right"), framealpha=0.85, **kw)


def plot_samples(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 3(a)/5(b): the distilled path and its samples."""
    draw_scene(ax, plan)
    ax.plot(*plan.waypoints.T, "-", color="tab:blue", lw=1, label=f"{sampler_name(plan)} path")
    ax.plot(*plan.samples.T, ".", color="tab:orange", ms=3, label="samples (Algorithm 2 input)")
    ax.set_title(f"{sampler_name(plan)} path and its {len(plan.samples)} samples")
    _legend(ax)
    return ax


def plot_search(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 5(a): the sampler's exploration, edges coloured by direction."""
    from matplotlib.collections import LineCollection

    draw_scene(ax, plan)
    E = np.asarray(plan.explored)
    if E.size:
        d = E[:, 1] - E[:, 0]
        ang = (np.arctan2(d[:, 1], d[:, 0]) + np.pi) / (2 * np.pi)
        ax.add_collection(LineCollection(list(E), colors=_cmap()(ang), lw=0.5,
                                         label="explored edges (colour: direction)"))
    ax.plot(*plan.waypoints.T, "-", color="k", lw=1.5, label=f"{sampler_name(plan)} path")
    ax.set_title(f"{sampler_name(plan)} search: {len(E)} explored edges")
    _legend(ax)
    return ax


def _cmap() -> Any:
    import matplotlib

    return matplotlib.colormaps["hsv"]


def plot_all_sets(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 3(b)/6(a): every set of Algorithm 2."""
    draw_scene(ax, plan)
    for k, S in enumerate(plan.sets_before):
        _poly(ax, S.vertices(), fill=False, ec="tab:blue", lw=0.6,
              label=f"{set_shape_name(plan)} safe sets" if k == 0 else None)
    ax.set_title(f"Algorithm 2: {plan.n_sets_before_simplification} "
                 f"{set_shape_name(plan)} safe sets (target included)")
    _legend(ax)
    return ax


def plot_chain(ax: Any, plan: SafeSetPlan) -> Any:
    """Fig. 6(b): the simplified chain, neighbour intersections and reference points."""
    draw_scene(ax, plan)
    colors = _cmap()(np.linspace(0, 0.9, max(1, plan.n_sets)))
    for i, S in enumerate(plan.sets):
        _poly(ax, S.vertices(), fill=False, ec=colors[i], lw=1.0,
              label="safe sets (colour: order)" if i == 0 else None)
    for i in range(plan.n_sets - 1):
        _poly(ax, plan.sets[i].intersection(plan.sets[i + 1]).vertices(), fc="lightblue",
              ec="none", alpha=0.8, label="intersections of neighbours" if i == 0 else None)
    ax.scatter(*plan.references.T, marker="*", c=colors[: len(plan.references)], s=40, zorder=5,
               label="reference points")
    ax.set_title(f"Algorithm 3: {plan.n_sets} {set_shape_name(plan)} safe sets after "
                 "simplification")
    _legend(ax)
    return ax


def _faces(P: Polytope) -> list[np.ndarray]:
    from scipy.spatial import ConvexHull

    V = P.vertices()
    hull = ConvexHull(V)
    return [V[s] for s in hull.simplices]


def plot_chain_3d(ax: Any, plan: SafeSetPlan, show_all: bool = False) -> Any:
    """3-D view: obstacles, the chain (or all sets), references, the path, start and target."""
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    sc = plan.scene
    for o in sc.obstacles:
        ax.add_collection3d(Poly3DCollection(_faces(o), fc="0.3", ec="none", alpha=0.5))
    sets = plan.sets_before if show_all else plan.sets
    colors = _cmap()(np.linspace(0, 0.9, max(1, len(sets))))
    for i, S in enumerate(sets):
        ax.add_collection3d(Poly3DCollection(_faces(S), fc=colors[i], ec="none", alpha=0.12))
    ax.add_collection3d(Poly3DCollection(_faces(sc.target), fc="none", ec="tab:red", lw=1.0))
    handles = [Patch(fc="0.3", alpha=0.5, label="obstacles (walls)"),
               Patch(fc=colors[len(colors) // 2], alpha=0.3,
                     label=f"{set_shape_name(plan)} safe sets (colour: order)")]
    handles += ax.plot(*plan.waypoints.T, "k-", lw=1, label=f"{sampler_name(plan)} path")
    if len(plan.references):
        handles.append(ax.scatter(*plan.references.T, marker="*", c="tab:orange", s=40,
                                  label="reference points"))
    handles.append(ax.scatter(*sc.start, c="tab:green", edgecolors="k", s=30, label="start"))
    handles.append(ax.scatter(*np.asarray(sc.target.center), marker="o", facecolors="none",
                              edgecolors="tab:red", s=90, label="target set (red) / ring"))
    lo, hi = sc.workspace.bounds
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set_xlabel(_AXES[0])
    ax.set_ylabel(_AXES[1])
    ax.set_zlabel(_AXES[2])
    what = (f"Algorithm 2: {plan.n_sets_before_simplification}" if show_all
            else f"Algorithm 3: {plan.n_sets}")
    ax.set_title(f"{sc.name}: {what} {set_shape_name(plan)} safe sets on the "
                 f"{sampler_name(plan)} path", fontsize=9)
    ax.legend(handles=handles, fontsize=6, loc="upper left")
    return ax
