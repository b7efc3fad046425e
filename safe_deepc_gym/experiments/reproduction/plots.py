"""The reproduction's figures: the equivalents of the paper's Figs. 6-7 and 9-12.

* Fig. 11 (:func:`plot_fig11`): the Table 1 trajectories over the two-obstacle scene, (a) the
  MILP path and MIP-based DeePC, (b) the homothetic safe sets with Algorithm 4, subspace DeePC
  and MPC; Fig. 12 (:func:`plot_fig12`): every method's clearance per step against ``d_min``;
* Figs. 6 / 9 (:func:`plot_sets_before_after`): a scene's homothetic sets after Algorithm 2 and
  after Algorithm 3 (plus the tracked sets when the run follows another shape);
* Figs. 7 / 10 (:func:`plot_tracking`): Algorithm 4's trajectory over the tracked sets; 3-D scenes
  are drawn as x-y and x-z views plus a y-z section at every wall.

Positions in m; 3-D scenes are projected onto axis pairs (:func:`scene_views`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..figures import mpl, proj, save_figure, wall_slabs
from .scenes import SceneRun
from .table1 import METHODS, Table1Result, plan_path

__all__ = [
    "draw_scene",
    "draw_sets",
    "mpl",
    "plot_fig11",
    "plot_fig12",
    "plot_sets_before_after",
    "plot_tracking",
    "proj",
    "scene_views",
]


def draw_scene(ax: Any, scene: Any, dims: tuple[int, int] = (0, 1), *,
               obstacle_alpha: float = 1.0, inflated: bool = True) -> None:
    """Obstacles (grey), their ``d_min`` band, the target (red outline, ring), axis limits.

    Every mark is labelled once for the legend.
    """
    from matplotlib.patches import Polygon

    from ...planning.plotting import band_outline

    for k, o in enumerate(scene.obstacles):
        ax.add_patch(Polygon(proj(o, dims), closed=True, color="0.65", alpha=obstacle_alpha,
                             zorder=1, label="obstacles" if k == 0 else None))
        if inflated and scene.d_min > 0:
            ax.add_patch(Polygon(band_outline(o, scene.d_min, dims), closed=True, fill=False,
                                 ec="0.45", ls=":", lw=0.8, zorder=1,
                                 label=f"$d_{{min}}$ = {scene.d_min:g} m band"
                                 if k == 0 else None))
    ax.add_patch(Polygon(proj(scene.target, dims), closed=True, fill=False, ec="tab:red", lw=1.5,
                         zorder=3, label="target set"))
    c = np.asarray(scene.target.center)
    ax.plot(c[dims[0]], c[dims[1]], "o", mfc="none", mec="tab:red", ms=12, ls="none", zorder=3,
            label="ring around the target")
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


def plot_fig11(result: Table1Result, path: Path) -> Path:
    """Fig. 11: (a) MIP path and MIP-DeePC; (b) Algorithm 4, subspace DeePC and MPC."""
    from matplotlib.patches import Polygon

    plt = mpl()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4))
    sc = result.scene
    colors = {"Algorithm 4": "tab:blue", "Subspace identification DeePC": "tab:green",
              "MPC": "c", "MIP-based DeePC": "k"}
    ax = axs[0]
    draw_scene(ax, sc)
    if "MIP-based DeePC" in result.runs:
        r = result.runs["MIP-based DeePC"]
        ax.plot(result.mip_path[:, 0], result.mip_path[:, 1], "r:.", ms=4, lw=1.2,
                label="MIP path (offline)")
        ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color="k", ms=3, lw=1,
                label="MIP-based DeePC")
    ax.set_title("(a) MIP-based DeePC")
    ax.legend(loc="lower right", fontsize=7)
    ax = axs[1]
    draw_scene(ax, sc)
    for k, s in enumerate(list(result.plan.sets)[:-1]):
        ax.add_patch(Polygon(proj(s, (0, 1)), closed=True, fill=False, ec="tab:blue",
                             lw=0.6, alpha=0.5, label="safe sets" if k == 0 else None))
    pp = plan_path(result.plan, sc)
    ax.plot(pp[:, 0], pp[:, 1], "r:*", ms=6, lw=1.2, label="planned path (references)")
    for m in ("Algorithm 4", "Subspace identification DeePC", "MPC"):
        if m in result.runs:
            r = result.runs[m]
            thick = m == "Algorithm 4"  # drawn wide underneath: the subspace run may coincide
            ax.plot(r.outputs[:, 0], r.outputs[:, 1], "-*", color=colors[m],
                    ms=7 if thick else 3, lw=4 if thick else 1, alpha=0.45 if thick else 1.0,
                    label=m + (" (wide line)" if thick else ""))
    ax.set_title("(b) Algorithm 4, subspace identification DeePC and MPC")
    ax.legend(loc="lower right", fontsize=7)
    for a in axs:
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
    return save_figure(fig, path, 120)


def plot_fig12(result: Table1Result, path: Path) -> Path:
    """Fig. 12: minimum distance to the obstacles per step, against ``d_min``."""
    plt = mpl()
    fig, ax = plt.subplots(figsize=(8, 4))
    styles = {"MIP-based DeePC": "k", "Algorithm 4": "tab:blue",
              "Subspace identification DeePC": "tab:green", "MPC": "c"}
    for m in METHODS:
        if m in result.runs:
            r = result.runs[m]
            thick = m == "Algorithm 4"  # drawn wide underneath: the subspace run may coincide
            ax.plot(np.arange(r.clearance.size), r.clearance, ":.", color=styles[m],
                    ms=8 if thick else 4, lw=4 if thick else 1.5, alpha=0.45 if thick else 1.0,
                    label=f"{m} (min {r.min_clearance:.3f} m)" + (", wide" if thick else ""))
    ax.axhline(result.scene.d_min, color="r", ls="--", label=f"d_min = {result.scene.d_min} m")
    ax.set_xlabel("time step")
    ax.set_ylabel("distance to the nearest obstacle (m)")
    ax.set_title("Minimum distance to the obstacles per step (cf. Fig. 12)")
    ax.legend(fontsize=7)
    return save_figure(fig, path, 120)


def _panel_sets(ax: Any, scene: Any, sets: Any, dims: tuple[int, int], refs: Any,
                title: str) -> None:
    draw_scene(ax, scene, dims, obstacle_alpha=0.6)
    draw_sets(ax, sets, dims, "tab:blue", "safe sets (target: red)")
    if refs is not None:
        r = np.asarray(refs).reshape(-1, scene.dim)
        ax.plot(r[:, dims[0]], r[:, dims[1]], "*", color="tab:orange", ms=6,
                label="reference points", zorder=4)
    ax.set_xlabel("xyz"[dims[0]] + " (m)")
    ax.set_ylabel("xyz"[dims[1]] + " (m)")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=6, loc="upper left")


def plot_sets_before_after(srun: SceneRun, path: Path, fig_no: str) -> Path:
    """Figs. 6 / 9: the homothetic sets of Algorithm 2 (a) and of Algorithm 3 (b).

    A scene tracked on another shape also gets (c), the tracked sets.
    """
    plt = mpl()
    hom = srun.homothety
    scene = srun.plan.scene
    views = scene_views(scene)
    panels: list[tuple[str, Any, Any]] = []
    if hom is not None:
        raw = [s for s in hom.plan.sets_before if s is not scene.target]
        panels.append((f"(a) Algorithm 2, homothetic sets: {hom.sets_before}", raw, None))
        panels.append((f"(b) Algorithm 3, homothetic sets: {hom.sets_after}",
                       list(hom.plan.sets)[:-1], hom.plan.references))
    if hom is None or hom.plan is not srun.plan:
        panels.append((f"({'abc'[len(panels)]}) tracked by the demo: {srun.set_shape} sets, "
                       f"{srun.sets_before} -> {srun.sets_after}", list(srun.plan.sets)[:-1],
                       srun.plan.references))
    fig, axs = plt.subplots(len(views), len(panels), squeeze=False,
                            figsize=(5.6 * len(panels), (4.0 if scene.dim == 2 else 2.3)
                                     * len(views)))
    for c, (title, sets, refs) in enumerate(panels):
        for r, dims in enumerate(views):
            view = "" if scene.dim == 2 else f" ({'xyz'[dims[0]]}-{'xyz'[dims[1]]} view)"
            _panel_sets(axs[r][c], scene, sets, dims, refs, title + view)
    fig.suptitle(f"{srun.scene_name}: safe sets before and after simplification (cf. Fig. "
                 f"{fig_no}); counts include the target set", fontsize=10)
    return save_figure(fig, path, 110)


def plot_tracking(srun: SceneRun, path: Path, fig_no: str) -> Path:
    """Figs. 7 / 10: the closed-loop trajectory of Algorithm 4 over the tracked safe sets.

    3-D scenes get x-y and x-z views plus a y-z cross-section at every wall showing the wall's
    blocks, its hole and where the trajectory passes it.
    """
    from matplotlib.patches import Polygon

    plt = mpl()
    scene = srun.plan.scene
    views = scene_views(scene)
    color = "tab:blue" if scene.dim == 2 else "tab:green"
    pos = srun.positions
    refs = srun.references if srun.references is not None else srun.plan.references
    refs = np.asarray(refs).reshape(-1, scene.dim)
    walls = wall_slabs(scene) if scene.dim == 3 else []
    if scene.dim == 2:
        fig, axs = plt.subplots(1, 1, squeeze=False, figsize=(9, 4.4))
        main = [axs[0][0]]
    else:
        fig = plt.figure(figsize=(11, 8.2))
        gs = fig.add_gridspec(3, max(len(walls), 1), height_ratios=[1, 1, 1.25])
        main = [fig.add_subplot(gs[0, :]), fig.add_subplot(gs[1, :])]
    for ax, dims in zip(main, views, strict=True):
        draw_scene(ax, scene, dims, obstacle_alpha=0.45 if scene.dim == 3 else 1.0)
        draw_sets(ax, list(srun.plan.sets)[:-1], dims, "tab:blue",
                  f"{srun.set_shape} safe sets", 0.6, 0.5)
        ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=8,
                label="reference points", zorder=4)
        ax.plot(pos[::5 if scene.dim == 3 else 1, dims[0]],
                pos[::5 if scene.dim == 3 else 1, dims[1]], "-*", color=color, ms=2.5,
                lw=1, label="trajectory (Algorithm 4)" + (", every 5th step" if scene.dim == 3
                                                          else ""), zorder=5)
        ax.plot(*scene.start[list(dims)], "o", color="k", ms=4, label="start", zorder=6)
        ax.set_xlabel("xyz"[dims[0]] + " (m)")
        ax.set_ylabel("xyz"[dims[1]] + " (m)")
        ax.legend(fontsize=6, loc="upper left", ncol=2)
        if scene.dim == 3:
            ax.set_title(f"{'xyz'[dims[0]]}-{'xyz'[dims[1]]} view (walls drawn translucent: "
                         "the holes are in the y-z sections below)", fontsize=8)
    for w, (x0, x1, obs) in enumerate(walls):
        ax = fig.add_subplot(gs[2, w])
        lo, hi = scene.workspace.bounds
        for k, o in enumerate(obs):
            ax.add_patch(Polygon(proj(o, (1, 2)), closed=True, color="0.65", zorder=1,
                                 label="the wall's blocks (obstacles)" if k == 0 else None))
        inside = (pos[:, 0] >= x0) & (pos[:, 0] <= x1)
        near = (pos[:, 0] >= x0 - 0.3) & (pos[:, 0] <= x1 + 0.3)
        ax.plot(pos[near, 1], pos[near, 2], ".", color=color, ms=2, alpha=0.5,
                label="trajectory within 0.3 m of the wall", zorder=4)
        if inside.any():
            ax.plot(pos[inside, 1], pos[inside, 2], "*", color="k", ms=4,
                    label="trajectory inside the wall slab", zorder=5)
            cl = float(scene.clearance(pos[inside]).min())
            ax.set_title(f"wall {w + 1} (x in [{x0:g}, {x1:g}] m), y-z section: hole = white; "
                         f"min clearance in the slab {cl:.3f} m", fontsize=8)
        else:
            ax.set_title(f"wall {w + 1} (x in [{x0:g}, {x1:g}] m): not reached", fontsize=8)
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[2], hi[2])
        ax.set_aspect("equal")
        ax.set_xlabel("y (m)")
        ax.set_ylabel("z (m)")
        ax.legend(fontsize=6, loc="upper right")
    main[0].figure.suptitle(
        f"{srun.scene_name}: tracking under Algorithm 4"
        + ("" if srun.pipeline is None else f" ({srun.pipeline})")
        + f" (cf. Fig. {fig_no}); "
        f"{'reached' if srun.reached else 'NOT reached'} in {srun.steps} steps, min clearance "
        f"{srun.min_clearance:.3f} m (d_min {srun.d_min} m)", fontsize=10)
    return save_figure(fig, path, 110)
