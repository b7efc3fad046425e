"""The demo's figures: the equivalents of Figs. 14-15 of the paper, and the plotting basics.

:func:`write_figures` draws a :class:`~safe_deepc_gym.experiments.demo.DemoResult`:

* ``trajectory.png`` (Fig. 14): workspace, obstacles and the env's ``d_min`` band around them,
  the chain of safe sets, the target set (outline, with a ring around it), the reference points
  the tracker used, the start and the measured trajectory (m); a 3-D scene gets a 3-D view and
  a y-z section at every wall (its blocks, the hole and where the flight passes) instead of a
  projection in which the path seems to cross the walls;
* ``inputs.png`` (Fig. 15): for a planar robot the velocity inputs ``v_x, v_y`` (m/s) and
  ``|v_x| + |v_y|`` against the bound 1 of ``U``; for the quadcopter flown on its rotor thrusts
  the four thrusts (N) against the bounds of ``U`` (dashed black);
* ``trajectory.gif`` from the env's ``rgb_array`` frames, when recorded.

Every mark has a legend entry, every axis a unit, every title names the env, the scene and the
method.

:func:`mpl`, :func:`proj` and :func:`save_figure` are shared with the reproduction's figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray

__all__ = ["draw_sets", "input_box_bounds", "mpl", "proj", "save_figure", "wall_slabs",
           "write_figures"]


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


def save_figure(fig: Any, path: Path, dpi: int) -> Path:
    """``tight_layout``, write ``path`` (creating its directory) and close ``fig``."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    mpl().close(fig)
    return path


def input_box_bounds(poly: Any) -> tuple[FloatArray, FloatArray] | None:
    """Bounding box ``(lower, upper)`` of a polytope (``None`` if its vertices fail)."""
    try:
        V = np.asarray(poly.vertices(), dtype=np.float64)
    except Exception:  # noqa: BLE001 - figures only: no bounds drawn
        return None
    return V.min(axis=0), V.max(axis=0)


def write_figures(
    result: Any, out: Path, output_indices: Any, frames: list[Any] | None = None
) -> list[str]:
    """Write the equivalents of Figs. 14-15 (and a GIF when frames are given).

    Parameters
    ----------
    result : DemoResult
        The demo run to draw.
    out : Path
        Directory of the files (created).
    output_indices : sequence of int
        Indices of the position in ``result.outputs``.
    frames : list, optional
        ``rgb_array`` frames for ``trajectory.gif``.

    Returns
    -------
    list of str
        The files written.
    """
    out.mkdir(parents=True, exist_ok=True)
    written = [str(_trajectory(result, out / "trajectory.png", output_indices))]
    if result.inputs.shape[0] and result.inputs.shape[1] in (2, 4):
        written.append(str(_inputs(result, out / "inputs.png")))
    if frames:
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames[::2] if f is not None]
        if imgs:
            p = out / "trajectory.gif"
            imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=50, loop=0)
            written.append(str(p))
    return written


def _trajectory(result: Any, path: Path, output_indices: Any) -> Path:
    """Fig. 14: the trajectory over the safe sets (3-D scenes: a 3-D view and wall sections)."""
    from ..planning.plotting import draw_scene, figure_legend, set_shape_name

    plt = mpl()
    pos = result.outputs[:, list(output_indices)]
    plan = result.plan
    scene = plan.scene
    refs = np.asarray(plan.references if result.references is None else result.references)
    n_sets = len(plan.sets)
    outcome = (f"{'reached' if result.reached else 'NOT reached'} in {result.steps} steps, "
               f"min clearance {result.min_clearance:.3f} m (d_min {result.d_min:g} m)")
    title = (f"{result.env_id} on {scene.name}: DeePC (Algorithm 4) over {n_sets} "
             f"{set_shape_name(plan)} safe sets\n{outcome}")
    if scene.dim == 3:
        return _trajectory_3d(result, path, pos, refs, title)
    fig, ax = plt.subplots(figsize=(9, 5.2))
    draw_scene(ax, scene, d_min=result.d_min)
    draw_sets(ax, plan.sets[:-1], (0, 1), f"safe sets ({n_sets - 1} + the target)")
    if refs.size:
        ax.plot(refs[:, 0], refs[:, 1], "*", color="tab:orange", ms=7, ls="none", zorder=4,
                label="reference points")
    ax.plot(pos[:, 0], pos[:, 1], "-", color="tab:blue", marker=".", ms=3, lw=1, zorder=5,
            label="measured trajectory")
    ax.set_title(title, fontsize=9)
    figure_legend(fig, ncol=5)
    fig.tight_layout(rect=(0, 0.085, 1, 1))
    return _save(fig, path)


def draw_sets(ax: Any, sets: Any, dims: tuple[int, int], label: str) -> None:
    """Outlines of the projections of ``sets`` (blue), ``label`` on the first one."""
    from matplotlib.patches import Polygon

    for k, s in enumerate(sets):
        ax.add_patch(Polygon(proj(s, dims), closed=True, fill=False, ec="tab:blue", lw=0.8,
                             alpha=0.7, zorder=3, label=label if k == 0 else None))


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    mpl().close(fig)
    return path


def _trajectory_3d(result: Any, path: Path, pos: FloatArray, refs: FloatArray,
                   title: str) -> Path:
    """A 3-D view of the flight and a y-z section at every wall (its blocks, hole and band)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..planning.plotting import band_outline, figure_legend

    plt = mpl()
    scene = result.plan.scene
    walls = wall_slabs(scene)
    fig = plt.figure(figsize=(12, 9.5))
    gs = fig.add_gridspec(2, max(len(walls), 1), height_ratios=[2.0, 1])
    ax = fig.add_subplot(gs[0, :], projection="3d")
    for k, s in enumerate(result.plan.sets[:-1]):
        ax.add_collection3d(Poly3DCollection(_faces(s), fc="tab:blue", ec="none", alpha=0.07,
                                             label=f"safe sets ({len(result.plan.sets) - 1} + "
                                             "the target)" if k == 0 else None))
    for k, o in enumerate(scene.obstacles):
        ax.add_collection3d(Poly3DCollection(_faces(o), fc="0.45", ec="none", alpha=0.35,
                                             label="obstacles (wall blocks)" if k == 0 else None))
    ax.add_collection3d(Poly3DCollection(_faces(scene.target), fc="none", ec="tab:red",
                                         label="target set"))
    ax.plot(*pos.T, "-", color="tab:blue", lw=1.2, label="measured trajectory")
    if refs.size:
        ax.plot(*refs.T, "*", color="tab:orange", ms=7, ls="none", label="reference points")
    ax.plot(*scene.start, "o", color="tab:green", mec="k", ls="none", label="start")
    ax.plot(*np.asarray(scene.target.center), "o", mfc="none", mec="tab:red", ms=12,
            ls="none", label="ring around the target")
    lo, hi = scene.workspace.bounds
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo, zoom=1.35)
    ax.set_yticks(np.linspace(lo[1], hi[1], 3))
    ax.set_zticks(np.linspace(lo[2], hi[2], 3))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=22, azim=-62)
    ax.set_title("3-D view (walls translucent grey)", fontsize=8)
    from matplotlib.patches import Polygon

    for w, (x0, x1, obs) in enumerate(walls):
        sec = fig.add_subplot(gs[1, w])
        for k, o in enumerate(obs):
            sec.add_patch(Polygon(proj(o, (1, 2)), closed=True, color="0.45", zorder=1,
                                  label="obstacles (wall blocks)" if k == 0 else None))
            sec.add_patch(Polygon(band_outline(o, result.d_min, (1, 2)), closed=True,
                                  fill=False, ec="0.35", ls=":", lw=0.9, zorder=2,
                                  label=f"$d_{{min}}$ = {result.d_min:g} m band"
                                  if k == 0 else None))
        inside = (pos[:, 0] >= x0) & (pos[:, 0] <= x1)
        near = (pos[:, 0] >= x0 - 0.3) & (pos[:, 0] <= x1 + 0.3)
        sec.plot(pos[near, 1], pos[near, 2], ".", color="tab:blue", ms=2, ls="none", zorder=4,
                 label="trajectory within 0.3 m of a wall")
        if inside.any():
            sec.plot(pos[inside, 1], pos[inside, 2], "*", color="k", ms=4, ls="none", zorder=5,
                     label="trajectory inside a wall slab")
        sec.set_xlim(lo[1], hi[1])
        sec.set_ylim(lo[2], hi[2])
        sec.set_aspect("equal")
        sec.set_xlabel("y (m)")
        sec.set_ylabel("z (m)")
        sec.set_title(f"wall {w + 1}: y-z section at x in [{x0:g}, {x1:g}] m (hole: white)",
                      fontsize=8)
    fig.suptitle(title, fontsize=9)
    figure_legend(fig, ncol=5)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return _save(fig, path)


def wall_slabs(scene: Any) -> list[tuple[float, float, list[Any]]]:
    """The obstacles of a 3-D scene grouped by their x-slab: ``(x0, x1, obstacles)`` per wall.

    The walls come in the order of ``x0``; the slab bounds are rounded to 1e-6 m, so blocks of
    one wall whose x-extents differ by less fall into the same group.
    """
    groups: dict[tuple[float, float], list[Any]] = {}
    for o in scene.obstacles:
        lo, hi = o.bounds
        groups.setdefault((round(float(lo[0]), 6), round(float(hi[0]), 6)), []).append(o)
    return [(a, b, obs) for (a, b), obs in sorted(groups.items())]


def _faces(P: Any) -> list[FloatArray]:
    from scipy.spatial import ConvexHull

    V = np.asarray(P.vertices())
    return [V[s] for s in ConvexHull(V).simplices]


def _inputs(result: Any, path: Path) -> Path:
    """Fig. 15: planar velocity inputs and ``|v_x| + |v_y|``, or the four rotor thrusts."""
    plt = mpl()
    u = result.inputs
    t = np.arange(u.shape[0])
    if u.shape[1] == 2:
        fig, axs = plt.subplots(3, 1, figsize=(7, 6.4), sharex=True)
        axs[0].step(t, u[:, 0], where="post", color="tab:blue", label="$v_x$")
        axs[0].set_ylabel("$v_x$ (m/s)")
        axs[1].step(t, u[:, 1], where="post", color="tab:purple", label="$v_y$")
        axs[1].set_ylabel("$v_y$ (m/s)")
        axs[2].step(t, np.abs(u).sum(axis=1), where="post", color="k",
                    label="$|v_x|+|v_y|$")
        axs[2].axhline(1.0, color="tab:red", ls="--", label="bound of U: $|v_x|+|v_y| = 1$")
        axs[2].set_ylabel("$|v_x|+|v_y|$ (m/s)")
        axs[2].set_xlabel("time step")
        axs[2].set_ylim(-0.05, 1.4)  # room for the legend above the bound
        for a in axs:
            a.legend(fontsize=7, loc="upper right", ncol=2)
        axs[0].set_title(f"{result.env_id}: DeePC (Algorithm 4) velocity inputs and the input "
                         "set U", fontsize=9)
        return save_figure(fig, path, 120)
    # DeePC on the rotor thrusts (quadcopter, quad_mode="thrust"): thrusts (N, whatever the
    # action units: the plant inputs) and U in N
    plant = np.asarray(getattr(result, "plant_inputs", u))
    u = plant if plant.ndim == 2 and plant.shape == (u.shape[0], 4) else u
    fig, ax = plt.subplots(figsize=(7.5, 4))
    colors = ("tab:blue", "tab:orange", "tab:purple", "tab:brown")
    for i in range(4):
        ax.step(t, u[:, i], where="post", lw=0.8, color=colors[i], label=f"$T_{i + 1}$")
    if result.plant_input_bounds is not None:
        lo_u, hi_u = result.plant_input_bounds
        lo_b, hi_b = float(np.min(lo_u)), float(np.max(hi_u))
        ax.axhline(lo_b, color="k", ls="--", lw=1,
                   label=f"bounds of U ({lo_b:.4g} and {hi_b:.4g} N)")
        ax.axhline(hi_b, color="k", ls="--", lw=1)
    ax.set_xlabel("time step")
    ax.set_ylabel("rotor thrust (N)")
    ax.set_title(f"{result.env_id}: DeePC (Algorithm 4) rotor thrusts and the input set U",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    return save_figure(fig, path, 120)
