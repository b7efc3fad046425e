"""Matplotlib rendering of a scene, safe sets and a trajectory (Agg, blitted).

Static artists (workspace, obstacles, the ``d_min`` band around them, target, start, safe sets
and the legend) are drawn once into a cached background; each frame restores the background and
draws only the trajectory line and the robot. 3-D scenes are shown as three projections: top
(x-y), side (x-z) and front (y-z; the view that shows holes in walls), with the legend in the
fourth cell; a 2-D scene has its legend below the map. Every mark has a legend entry (the robot's
footprint with its size).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene

_AXIS_NAMES = ("x (m)", "y (m)", "z (m)")
_DPI = 80
_WIDTH_IN = 8.0


def band_polygon(poly: Polytope, r: float, dims: tuple[int, int]) -> np.ndarray:
    """Outline of the points within ``r`` of the projection of ``poly`` (the ``d_min`` band)."""
    from scipy.spatial import ConvexHull

    v = projected_polygon(poly, dims)
    ang = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    pts = (v[:, None, :] + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)[None]).reshape(-1, 2)
    return pts[ConvexHull(pts).vertices]


def projected_polygon(poly: Polytope, dims: tuple[int, int]) -> np.ndarray:
    """Vertices (ccw, shape (k, 2)) of the projection of ``poly`` onto coordinates ``dims``."""
    i, j = dims
    if poly.is_box:
        lo, hi = poly.bounds
        return np.array([[lo[i], lo[j]], [hi[i], lo[j]], [hi[i], hi[j]], [lo[i], hi[j]]])
    v = np.asarray(poly.vertices())[:, [i, j]]
    if poly.dim == 2:
        return v
    from scipy.spatial import ConvexHull

    return v[ConvexHull(v).vertices]


class SceneRenderer:
    """Persistent figure for one scene.

    Parameters
    ----------
    scene : Scene
        The scene to draw (2-D or 3-D).
    human : bool
        If True, draw into a pyplot window; else into an off-screen Agg canvas.
    footprint_m : (float, float), optional
        Robot footprint (length along x, width along y) drawn as a rectangle in 2-D scenes.
    fps : int
        Frame rate of the human window.
    """

    def __init__(
        self,
        scene: Scene,
        human: bool = False,
        footprint_m: tuple[float, float] | None = None,
        fps: int = 10,
    ) -> None:
        self.scene = scene
        self.human = human
        self.fps = fps
        self.footprint_m = footprint_m if scene.dim == 2 else None
        lo, hi = scene.workspace.bounds
        span = np.maximum(hi - lo, 1e-6)
        if scene.dim == 2:
            self.views: list[tuple[int, int]] = [(0, 1)]
            w_ratio, h_ratio = [span[0]], [span[1]]
            grid = [(0, 0)]
        else:
            self.views = [(0, 1), (0, 2), (1, 2)]
            w_ratio, h_ratio = [span[0], span[1]], [span[1], span[2]]
            grid = [(0, 0), (1, 0), (1, 1)]
        height_in = float(np.clip(_WIDTH_IN * sum(h_ratio) / sum(w_ratio), 2.5, 8.0)) + (
            1.1 if scene.dim == 2 else 0.6)
        if human:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=(_WIDTH_IN, height_in), dpi=_DPI)
            self.canvas: Any = self.fig.canvas
        else:
            self.fig = Figure(figsize=(_WIDTH_IN, height_in), dpi=_DPI)
            self.canvas = FigureCanvasAgg(self.fig)
        gs = self.fig.add_gridspec(
            len(h_ratio), len(w_ratio), width_ratios=w_ratio, height_ratios=h_ratio
        )
        self.axes = [self.fig.add_subplot(gs[r, c]) for r, c in grid]
        self._legend_ax = self.fig.add_subplot(gs[0, 1]) if scene.dim == 3 else None
        if self._legend_ax is not None:
            self._legend_ax.axis("off")
        self._legend: Any = None
        self._safe_artists: list[Any] = []
        self._lines: list[Any] = []
        self._robots: list[Any] = []
        robot: Any
        animated = not human
        for ax, dims in zip(self.axes, self.views, strict=True):
            self._draw_static(ax, dims, lo, hi)
            (line,) = ax.plot([], [], "-", color="tab:green", lw=1.5, animated=animated)
            self._lines.append(line)
            if self.footprint_m is not None:
                length, width = self.footprint_m
                robot = Rectangle(
                    (0.0, 0.0), length, width, fc="tab:green", ec="k", alpha=0.5, animated=animated
                )
                ax.add_patch(robot)
            else:
                (robot,) = ax.plot([], [], "o", color="tab:green", mec="k", ms=6, animated=animated)
            self._robots.append(robot)
        self._make_legend(False)
        bottom = 0.0 if scene.dim == 3 else 0.6 / height_in  # room for the legend below
        self.fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
        self._background: Any = None

    def _title(self, safe_sets: bool) -> str:
        sc = self.scene
        what = "tracking its safe sets" if safe_sets else "among the obstacles"
        return f"{sc.name or 'scene'} (d_min = {sc.d_min:g} m): the robot's path {what}"

    def _make_legend(self, safe_sets: bool) -> None:
        """The legend of every mark (static: part of the cached background)."""
        from matplotlib.lines import Line2D

        sc = self.scene
        handles: list[Any] = [
            Polygon(np.zeros((3, 2)), fill=False, ec="0.4", lw=3, label="workspace"),
            Polygon(np.zeros((3, 2)), fc="0.8", ec="0.55", label="obstacles"),
            Polygon(np.zeros((3, 2)), fill=False, ec="0.35", ls=":",
                    label=f"d_min = {sc.d_min:g} m band"),
            Polygon(np.zeros((3, 2)), fill=False, ec="red", lw=1.5, label="target set"),
            Line2D([], [], marker="o", mfc="none", mec="red", ms=9, ls="none",
                   label="ring around the target"),
            Line2D([], [], marker="o", color="tab:blue", ms=7, ls="none", label="start"),
            Line2D([], [], color="tab:green", lw=1.5, label="trajectory"),
        ]
        if self.footprint_m is not None:
            length, width = self.footprint_m
            handles.append(Rectangle((0, 0), 1, 1, fc="tab:green", ec="k", alpha=0.5,
                                     label=f"robot footprint ({100 * length:.0f} x "
                                     f"{100 * width:.0f} cm)"))
        else:
            handles.append(Line2D([], [], marker="o", color="tab:green", mec="k", ms=6,
                                  ls="none", label="robot"))
        if safe_sets:
            handles.append(Polygon(np.zeros((3, 2)), fc="tab:blue", ec="tab:blue", alpha=0.12,
                                   label="safe sets"))
        self.fig.suptitle(self._title(safe_sets), fontsize=9)
        if self._legend is not None:
            self._legend.remove()
        if self._legend_ax is not None:
            self._legend = self._legend_ax.legend(handles=handles, loc="center", fontsize=8,
                                                  frameon=False)
        else:
            self._legend = self.fig.legend(handles=handles, loc="lower center", ncol=5,
                                           fontsize=7, frameon=False)

    def _draw_static(self, ax: Any, dims: tuple[int, int], lo: np.ndarray, hi: np.ndarray) -> None:
        sc = self.scene
        i, j = dims
        alpha = 0.9 if sc.dim == 2 else 0.45
        ax.add_patch(
            Polygon(projected_polygon(sc.workspace, dims), closed=True, fill=False, ec="0.4", lw=3)
        )
        for o in sc.obstacles:
            ax.add_patch(
                Polygon(projected_polygon(o, dims), closed=True, fc="0.8", ec="0.55", alpha=alpha)
            )
            if sc.d_min > 0:
                ax.add_patch(Polygon(band_polygon(o, sc.d_min, dims), closed=True, fill=False,
                                     ec="0.35", ls=":", lw=0.9))
        ax.add_patch(Polygon(projected_polygon(sc.target, dims), closed=True, fill=False,
                             ec="red", lw=1.5))
        c = np.asarray(sc.target.center)
        ax.plot([c[i]], [c[j]], "o", mfc="none", mec="red", ms=9)
        ax.plot([sc.start[i]], [sc.start[j]], "o", color="tab:blue", ms=7)
        pad = 0.03 * max(hi[i] - lo[i], hi[j] - lo[j])
        ax.set_xlim(lo[i] - pad, hi[i] + pad)
        ax.set_ylim(lo[j] - pad, hi[j] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(_AXIS_NAMES[i])
        ax.set_ylabel(_AXIS_NAMES[j])
        if sc.dim == 3:
            ax.set_title({(0, 1): "top (x-y)", (0, 2): "side (x-z)", (1, 2): "front (y-z)"}[dims],
                         fontsize=8)

    def set_safe_sets(self, safe_sets: Sequence[Polytope]) -> None:
        """Replace the drawn safe sets (static: invalidates the cached background)."""
        for a in self._safe_artists:
            a.remove()
        self._safe_artists = []
        for ax, dims in zip(self.axes, self.views, strict=True):
            for s in safe_sets:
                patch = Polygon(
                    projected_polygon(s, dims), closed=True, fc="tab:blue", ec="tab:blue",
                    alpha=0.12, lw=1.0,
                )  # fmt: skip
                ax.add_patch(patch)
                self._safe_artists.append(patch)
        self._make_legend(bool(safe_sets))
        self._background = None

    def _update_dynamic(self, trajectory: Sequence[Sequence[float]]) -> None:
        traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, self.scene.dim)
        for (i, j), line, robot in zip(self.views, self._lines, self._robots, strict=True):
            line.set_data(traj[:, i], traj[:, j])
            if len(traj) == 0:
                robot.set_visible(False)
                continue
            robot.set_visible(True)
            x, y = traj[-1, i], traj[-1, j]
            if isinstance(robot, Rectangle):
                length, width = robot.get_width(), robot.get_height()
                robot.set_xy((x - 0.5 * length, y - 0.5 * width))
            else:
                robot.set_data([x], [y])

    def draw(self, trajectory: Sequence[Sequence[float]]) -> np.ndarray | None:
        """Draw a frame; return it as an ``(H, W, 3)`` uint8 array (None in human mode)."""
        self._update_dynamic(trajectory)
        if self.human:
            import matplotlib.pyplot as plt

            plt.figure(self.fig.number)
            self.canvas.draw_idle()
            plt.pause(1.0 / self.fps)
            return None
        if self._background is None:
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        else:
            self.canvas.restore_region(self._background)
        for ax, line, robot in zip(self.axes, self._lines, self._robots, strict=True):
            ax.draw_artist(line)
            ax.draw_artist(robot)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Close the figure (pyplot windows in human mode)."""
        if self.human:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
        self._background = None
