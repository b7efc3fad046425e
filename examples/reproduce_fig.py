"""Reproduce the paper's Fig. 6: the safe sets of Algorithm 2 and those Algorithm 3 keeps.

An A* path through the six-obstacle workspace (Example 4.6) is covered by homothetic copies of
the workspace, each keeping ``d_min`` from every obstacle (Algorithm 2, with the exact scale of
Lemma 4.1 instead of Algorithm 1's bisection); Algorithm 3 then drops the sets its neighbours
make redundant and places the reference points in the intersections. ``plan.verify()`` checks
the conditions of Problem 3.2. The whole paper (Table 1, Figs. 6-12) is
``python scripts/reproduce_paper.py``.

Run::

    python examples/reproduce_fig.py [--scene six_obstacles] [--out fig6.png]

Writes the two-panel figure and prints a JSON summary (set counts, planning time, verification).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from safe_deepc_gym.geometry import Polytope  # noqa: E402
from safe_deepc_gym.planning import plan_safe_sets  # noqa: E402
from safe_deepc_gym.scenes import SCENE_NAMES, get_scene  # noqa: E402


def _patch(poly: Polytope, **style: Any) -> Polygon:
    return Polygon(poly.vertices(), closed=True, **style)


def draw(ax: Any, scene: Any, sets: Any, references: Any, title: str) -> None:
    """One panel: obstacles, the sets, the path's start and target, the references."""
    for i, obstacle in enumerate(scene.obstacles):
        ax.add_patch(_patch(obstacle, facecolor="0.35", edgecolor="k",
                            label="obstacle" if i == 0 else None))
    for i, s in enumerate(sets):
        ax.add_patch(_patch(s, facecolor="tab:blue", alpha=0.12, edgecolor="tab:blue",
                            label="safe set" if i == 0 else None))
    ax.add_patch(_patch(scene.target, facecolor="tab:green", edgecolor="tab:green"))
    ax.plot(*scene.target.center, "s", mfc="none", mec="tab:green", ms=10,
            label="target (a small box, ringed)")
    ax.plot(*scene.start, "o", color="tab:red", label="start")
    if references is not None and len(references):
        ax.plot(references[:, 0], references[:, 1], "x", color="k", label="reference points")
    lo, hi = scene.workspace.bounds
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", title=title,
           xlabel="x (m)", ylabel="y (m)")
    ax.legend(loc="lower right", fontsize=7)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Plan, draw both panels, save the figure; print and return the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=[n for n in SCENE_NAMES
                                            if get_scene(n).dim == 2], default="six_obstacles")
    parser.add_argument("--out", type=Path, default=Path("fig6_safe_sets.png"))
    args = parser.parse_args(argv)
    scene = get_scene(args.scene)
    plan = plan_safe_sets(scene)  # A* + Algorithm 2 (exact alpha) + Algorithm 3
    report = plan.verify()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.6))
    before = [s for s in plan.sets_before if s is not scene.target]
    draw(left, scene, before, None,
         f"(a) Algorithm 2: {plan.n_sets_before_simplification} sets (target included)")
    draw(right, scene, plan.sets[:-1], plan.references,
         f"(b) Algorithm 3: {plan.n_sets} sets kept (target included)")
    fig.suptitle(f"{args.scene}: homothetic safe sets keeping d_min = {scene.d_min} m "
                 "(cf. Fig. 6 of the paper)")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    result = {"scene": args.scene, "sets_before": plan.n_sets_before_simplification,
              "sets_after": plan.n_sets, "verified": bool(report.ok),
              "min_set_clearance_m": round(float(report.min_clearance), 4),
              "d_min_m": scene.d_min, "planning_s": round(plan.timings["total"], 4),
              "figure": str(args.out)}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
