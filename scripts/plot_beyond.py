"""Figures (and the footprint measurement) of docs/beyond_the_paper.md.

``python scripts/plot_beyond.py`` writes ``docs/figures/beyond_footprint.png`` (the mecanum lab
with the robot's 0.5 m x 0.4 m body: the obstacles grown by the body, the workspace shrunk by
it, the planned box chain and the body drawn at its reference points) and
``docs/figures/beyond_appearing.png`` (``six_obstacles``: the box chain before and after
``SafeSetPlan.update`` for a 0.1 m obstacle beside the path, the cut sets hatched). Seconds.

``python scripts/plot_beyond.py --footprint-demo --seeds 5 --noises 0,0.005`` runs the
mecanum demo (``run_demo``) with ``footprint="body"`` in the lab with the body's start
(0.3, 0.25) and ``d_min`` = 0.02 m per seed and noise and writes
``docs/results/beyond/footprint_demo.json`` (minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import safe_deepc_gym.envs  # noqa: E402,F401
from safe_deepc_gym.envs import planning_scene, unwrap_safe_env  # noqa: E402
from safe_deepc_gym.geometry import Polytope  # noqa: E402
from safe_deepc_gym.planning import plan_safe_sets  # noqa: E402
from safe_deepc_gym.planning.repair import obstacle_beside_path, repair_plan  # noqa: E402
from safe_deepc_gym.scenes import Scene, get_scene  # noqa: E402

#: the lab with a start the body fits at and a 2 cm clearance of the body
BODY_LAB = dataclasses.replace(get_scene("mecanum_lab").with_start((0.3, 0.25)), d_min=0.02)


def _poly(ax, P: Polytope, **kw) -> None:  # type: ignore[no-untyped-def]
    ax.add_patch(Polygon(P.vertices(), closed=True, **kw))


def _scene(ax, sc: Scene) -> None:  # type: ignore[no-untyped-def]
    _poly(ax, sc.workspace, fill=False, ec="k", lw=1.0)
    for o in sc.obstacles:
        _poly(ax, o, fc="0.25", ec="k")
    _poly(ax, sc.target, fc="tab:green", ec="tab:green")
    ax.plot(*sc.start, "o", color="tab:red", ms=4)
    lo, hi = sc.workspace.bounds
    ax.set_xlim(lo[0] - 0.05, hi[0] + 0.05)
    ax.set_ylim(lo[1] - 0.05, hi[1] + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


#: Legend entries of the marks :func:`_scene` draws.
_SCENE_MARKS = [Patch(fc="0.25", ec="k", label="obstacle"),
                Patch(fc="tab:green", label="target"),
                Line2D([], [], marker="o", ls="", color="tab:red", ms=4, label="start")]


def footprint_figure(out: Path) -> None:
    env = gym.make("SafeDeePC-Mecanum-v0", scene=BODY_LAB, footprint="body")
    cs = planning_scene(env)
    plan = plan_safe_sets(dataclasses.replace(cs, d_min=cs.d_min + 0.01), set_shape="box")
    fig, ax = plt.subplots(figsize=(11, 4.2))
    _scene(ax, BODY_LAB)
    for o in cs.obstacles:
        _poly(ax, o, fill=False, ec="tab:orange", ls="--", lw=1)
    _poly(ax, cs.workspace, fill=False, ec="tab:orange", ls=":", lw=1)
    for S in plan.sets[:-1]:
        _poly(ax, S, fc="tab:blue", alpha=0.12, ec="tab:blue", lw=0.6)
    body = unwrap_safe_env(env).footprint.vertices
    for y in [BODY_LAB.start, *plan.references]:
        ax.add_patch(Polygon(body + y, closed=True, fill=False, ec="tab:red", lw=0.8))
    ax.legend(handles=[*_SCENE_MARKS,
                       Line2D([], [], color="tab:orange", ls="--",
                              label="obstacle grown by the body"),
                       Line2D([], [], color="tab:orange", ls=":",
                              label=f"centre's workspace (body and d_min={cs.d_min:g} m in)"),
                       Patch(fc="tab:blue", alpha=0.12, ec="tab:blue", label="safe sets (box)"),
                       Patch(fill=False, ec="tab:red", label="body at start / references")],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    ax.set_title("Footprint planning in the mecanum lab (footprint='body', 0.5 m x 0.4 m): "
                 "the centre's configuration-space scene\nand the box chain of Algorithms 1-3 "
                 "for the centre", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def appearing_figure(out: Path) -> dict:
    plan = plan_safe_sets("six_obstacles", set_shape="box")
    sc = plan.scene
    ob = obstacle_beside_path(plan)
    new_scene = Scene(sc.workspace, (*sc.obstacles, ob), sc.start, sc.target, sc.d_min, sc.name)
    new, rep = repair_plan(plan, new_scene, plan_safe_sets)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, p, title in ((axes[0], plan, "before: the chain and the new obstacle (red)"),
                         (axes[1], new, f"after update: sets {list(rep.cut)} cut, verified "
                                        f"{rep.verify.ok}")):
        _scene(ax, sc)
        for k, S in enumerate(p.sets[:-1]):
            hatch = "//" if p is new and k in rep.cut else None
            _poly(ax, S, fc="tab:blue", alpha=0.15, ec="tab:blue", lw=0.8, hatch=hatch)
        _poly(ax, ob, fc="tab:red", ec="tab:red")
        ax.set_title(f"six_obstacles, SafeSetPlan.update - {title}", fontsize=9)
    axes[1].legend(handles=[*_SCENE_MARKS, Patch(fc="tab:red", label="added obstacle"),
                            Patch(fc="tab:blue", alpha=0.15, ec="tab:blue", label="safe sets"),
                            Patch(fc="tab:blue", alpha=0.15, hatch="//", label="cut sets")],
                   fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return rep.summary()


def footprint_demo(seeds: int, noises: list[float]) -> dict:
    from safe_deepc_gym.experiments.demo import run_demo

    rows = []
    for noise in noises:
        for seed in range(seeds):
            r = run_demo("SafeDeePC-Mecanum-v0", seed=seed, out_dir=None,
                         env_kwargs={"footprint": "body", "scene": BODY_LAB,
                                     "measurement_noise_std": noise})
            rows.append({"noise_m": noise, "seed": seed, "reached": bool(r.reached),
                         "steps": int(r.steps), "min_body_clearance_m": round(r.min_clearance, 5),
                         "d_min": r.d_min, "fallbacks": int(r.fallbacks)})
            print(json.dumps(rows[-1]), flush=True)
    return {"scene": "mecanum_lab, start (0.3, 0.25), d_min 0.02 m", "footprint": "body",
            "runs": rows,
            "violations": sum(r["min_body_clearance_m"] < r["d_min"] for r in rows),
            "reached": sum(r["reached"] for r in rows), "n": len(rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footprint-demo", action="store_true")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--noises", default="0,0.005")
    args = ap.parse_args()
    if args.footprint_demo:
        res = footprint_demo(args.seeds, [float(v) for v in args.noises.split(",")])
        out = ROOT / "docs" / "results" / "beyond" / "footprint_demo.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=1) + "\n")
        print(json.dumps({k: v for k, v in res.items() if k != "runs"}))
        return
    figs = ROOT / "docs" / "figures"
    footprint_figure(figs / "beyond_footprint.png")
    print(json.dumps({"appearing_repair": appearing_figure(figs / "beyond_appearing.png")}))


if __name__ == "__main__":
    main()
