"""The demo's figures: the equivalents of Figs. 14-15 of the paper, and the plotting basics.

:func:`write_figures` draws a :class:`~safe_deepc_gym.experiments.demo.DemoResult`:

* ``trajectory.png`` (Fig. 14): obstacles, the chain of safe sets, the target, the reference
  points the tracker used and the measured trajectory (x-y projection, m);
* ``inputs.png`` (Fig. 15): for a planar robot the velocity inputs ``v_x, v_y`` (m/s) and
  ``|v_x| + |v_y|`` against the bound 1 of ``U``; for the quadcopter flown on its rotor thrusts
  the four thrusts (N) against the bounds of ``U``;
* ``trajectory.gif`` from the env's ``rgb_array`` frames, when recorded.

:func:`mpl`, :func:`proj` and :func:`save_figure` are shared with the reproduction's figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray

__all__ = ["input_box_bounds", "mpl", "proj", "save_figure", "write_figures"]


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
    """Fig. 14: the trajectory over the safe sets."""
    from matplotlib.patches import Polygon

    plt = mpl()
    pos = result.outputs[:, list(output_indices)]
    scene = result.plan.scene
    dims = (0, 1)
    fig, ax = plt.subplots(figsize=(8, 4) if scene.dim == 2 else (10, 3.5))
    lo, hi = scene.workspace.bounds
    for o in scene.obstacles:
        ax.add_patch(Polygon(proj(o, dims), closed=True, color="0.6"))
    for k, s in enumerate(result.plan.sets[:-1]):
        ax.add_patch(Polygon(proj(s, dims), closed=True, fill=False, ec="tab:blue", lw=0.8,
                             alpha=0.8, label="safe sets" if k == 0 else None))
    ax.add_patch(Polygon(proj(scene.target, dims), closed=True, color="tab:red", label="target"))
    refs = np.asarray(result.plan.references if result.references is None
                      else result.references)
    if refs.size:
        ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=8,
                label="reference points")
    ax.plot(pos[:, dims[0]], pos[:, dims[1]], "-*", color="tab:blue", ms=3, lw=1,
            label="trajectory")
    ax.plot(*scene.start[list(dims)], "o", color="tab:green", label="start")
    ax.set_xlim(lo[dims[0]], hi[dims[0]])
    ax.set_ylim(lo[dims[1]], hi[dims[1]])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{result.env_id}: trajectory over the safe sets (cf. Fig. 14)")
    ax.legend(loc="upper left", fontsize=7)
    return save_figure(fig, path, 120)


def _inputs(result: Any, path: Path) -> Path:
    """Fig. 15: planar velocity inputs and ``|v_x| + |v_y|``, or the four rotor thrusts."""
    plt = mpl()
    u = result.inputs
    t = np.arange(u.shape[0])
    if u.shape[1] == 2:
        fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
        axs[0].step(t, u[:, 0], where="post")
        axs[0].set_ylabel("$v_x$ (m/s)")
        axs[1].step(t, u[:, 1], where="post")
        axs[1].set_ylabel("$v_y$ (m/s)")
        axs[2].step(t, np.abs(u).sum(axis=1), where="post", label="$|v_x|+|v_y|$")
        axs[2].axhline(1.0, color="tab:green", label="bound")
        axs[2].set_ylabel("$|v_x|+|v_y|$")
        axs[2].set_xlabel("step")
        axs[2].legend(fontsize=7)
        axs[0].set_title("Inputs and the constraint (cf. Fig. 15)")
        return save_figure(fig, path, 120)
    # DeePC on the rotor thrusts (quadcopter, quad_mode="thrust"): thrusts and U
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i in range(4):
        ax.step(t, u[:, i], where="post", lw=0.8, label=f"$T_{i + 1}$")
    if result.plant_input_bounds is not None:
        lo_u, hi_u = result.plant_input_bounds
        ax.axhline(float(np.min(lo_u)), color="tab:green", lw=1, label="bounds of U")
        ax.axhline(float(np.max(hi_u)), color="tab:green", lw=1)
    ax.set_xlabel("step")
    ax.set_ylabel("rotor thrust (N)")
    ax.set_title("DeePC inputs: rotor thrusts and U (cf. Fig. 15)")
    ax.legend(fontsize=7, ncol=5)
    return save_figure(fig, path, 120)
