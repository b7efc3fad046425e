"""Write the planning figures (Figs. 3, 5, 6 equivalents and a 3-D view) to docs/figures/.

Usage::

    python scripts/plot_planning.py [--out docs/figures]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from safe_deepc_gym.planning import SET_SHAPES, plan_safe_sets  # noqa: E402
from safe_deepc_gym.planning.plotting import (  # noqa: E402
    figure_legend,
    plot_all_sets,
    plot_chain,
    plot_chain_3d,
    plot_samples,
    plot_search,
    sampler_name,
    set_shape_name,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "figures"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("six_obstacles", "two_obstacles", "mecanum_lab"):
        plan = plan_safe_sets(name)
        lo, hi = plan.scene.workspace.bounds
        fig, axs = plt.subplots(2, 2, figsize=(11, min(8.5, 1.6 + 9 * (hi[1] - lo[1])
                                                       / (hi[0] - lo[0]))))
        plot_search(axs[0, 0], plan)
        plot_samples(axs[0, 1], plan)
        plot_all_sets(axs[1, 0], plan)
        plot_chain(axs[1, 1], plan)
        fig.suptitle(f"{name}: offline planning, {sampler_name(plan)} path -> Algorithm 2 "
                     f"({set_shape_name(plan)} safe sets) -> Algorithm 3")
        figure_legend(fig, ncol=6)
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        fig.savefig(out / f"planning_{name}.png", dpi=110)
        plt.close(fig)
    fig, axs = plt.subplots(1, 3, figsize=(16, 5))
    for ax, shape in zip(axs, SET_SHAPES, strict=True):
        plot_chain(ax, plan_safe_sets("six_obstacles", set_shape=shape))
    fig.suptitle("six_obstacles: the three set shapes of Algorithm 2, chains after Algorithm 3 "
                 "(A* path)")
    figure_legend(fig, ncol=6)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(out / "planning_shapes_six_obstacles.png", dpi=110)
    plt.close(fig)
    plan = plan_safe_sets("quadcopter_walls")
    fig = plt.figure(figsize=(14, 5.5))
    for k, show_all in enumerate((True, False)):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        plot_chain_3d(ax, plan, show_all=show_all)
    fig.suptitle(f"quadcopter_walls (3-D): offline planning, {sampler_name(plan)} path -> "
                 "Algorithm 2 (left) -> Algorithm 3 (right)")
    fig.tight_layout()
    fig.savefig(out / "planning_quadcopter_walls_3d.png", dpi=110)
    plt.close(fig)
    print(f"wrote figures to {out}")


if __name__ == "__main__":
    main()
