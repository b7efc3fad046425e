"""The moving-obstacle figures of docs/beyond_the_paper.md: a shielded episode, drawn.

``python scripts/plot_moving.py`` runs the safety filter on ``SafeDeePC-Workspace2D-v0``
(``six_obstacles``, noise-free) with ``moving_obstacles=2`` (seed 0) under the goal-seeking
agent (full speed at the target; ``--agent adversarial``: at the nearest obstacle point, the
moving ones included) for 150 steps and
writes ``docs/figures/moving_obstacles.png`` (four snapshots: the moving obstacles now, the
windows of their swept path over the look-ahead that the safe set avoids, the active safe
set and the robot's path) and ``docs/figures/moving_obstacles.gif`` (every second step).
Prints the episode's numbers as JSON. About a minute.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import safe_deepc_gym.envs  # noqa: E402,F401
from safe_deepc_gym.experiments.monte_carlo_moving import nearest_obstacle_action  # noqa: E402
from safe_deepc_gym.geometry import Polytope  # noqa: E402
from safe_deepc_gym.wrappers import SafetyFilter  # noqa: E402
from safe_deepc_gym.wrappers.filter_moving import swept_obstacles  # noqa: E402


def _poly(ax: plt.Axes, p: Polytope, **kw: object) -> None:
    v = p.vertices()
    c = v.mean(axis=0)
    v = v[np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))]
    ax.add_patch(Polygon(v, closed=True, **kw))


def _action(agent: str, base: Any, output: np.ndarray) -> np.ndarray:
    if agent == "adversarial":
        return nearest_obstacle_action(base, output)
    p = np.asarray(output, dtype=np.float64)[:2]
    v = np.asarray(base.scene.target.center, dtype=np.float64) - p
    return v / max(float(np.abs(v).sum()), 1e-9)


def run_episode(steps: int, seed: int, agent: str
                ) -> tuple[list[dict[str, object]], dict[str, object]]:
    """The frames (positions, obstacles, swept windows, set, status) and the episode's numbers."""
    env = gym.make("SafeDeePC-Workspace2D-v0", moving_obstacles=2, measurement_noise_std=0.0,
                   process_noise_std=0.0, max_episode_steps=steps)
    f = SafetyFilter(env, data_seed=0)
    base: Any = f.unwrapped
    _, info = f.reset(seed=seed)
    frames, statuses = [], []
    path = [np.asarray(info["output"], dtype=float)]
    clear, causes = [info["clearance"]], []
    for _ in range(steps):
        mo = base.moving_obstacles
        now = mo.polytopes()
        a = _action(agent, base, info["output"])
        _, _, term, trunc, info = f.step(a)
        guard = f.moving_guard
        if guard is None:
            raise RuntimeError("the filter has no moving-obstacle guard in a moving scene")
        frames.append({"path": np.array(path), "obstacles": now,
                       "swept": swept_obstacles(mo, guard.pred, guard.segment),
                       "set": f.active_safe_set, "status": info["safety_filter"]["status"]})
        path.append(np.asarray(info["output"], dtype=float))
        statuses.append(info["safety_filter"]["status"])
        clear.append(info["clearance"])
        if info["cost_cause"]:
            causes.append(info["cost_cause"])
        if term or trunc:
            break
    d_min = base.scene.d_min
    stats = {"agent": agent, "seed": seed, "steps": len(frames),
             "success": bool(info["is_success"]), "d_min": d_min,
             "min_clearance": round(min(clear), 4),
             "collision": bool(info["collision"]), "cost_steps": len(causes),
             "cost_causes": {c: causes.count(c) for c in ("robot", "obstacle")},
             "statuses": {s: statuses.count(s) for s in sorted(set(statuses))},
             "sets_dropped_by_motion": f.moving_guard.dropped if f.moving_guard else 0}
    return frames, {"scene": base.scene, **stats}


def draw(ax: plt.Axes, scene: object, fr: dict[str, object], k: int) -> None:
    """One frame: static obstacles, swept windows, moving obstacles, active set, path."""
    ax.clear()
    lo, hi = scene.workspace.bounds  # type: ignore[attr-defined]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    for o in scene.obstacles:  # type: ignore[attr-defined]
        _poly(ax, o, color="0.35")
    _poly(ax, scene.target, color="tab:green", alpha=0.6)  # type: ignore[attr-defined]
    for s in fr["swept"]:  # type: ignore[attr-defined]
        _poly(ax, s, facecolor="tab:red", alpha=0.12, edgecolor="none")
    for o in fr["obstacles"]:  # type: ignore[attr-defined]
        _poly(ax, o, color="tab:red")
    if fr["set"] is not None:
        _poly(ax, fr["set"], fill=False, edgecolor="tab:blue", lw=1.2)  # type: ignore[arg-type]
    p = fr["path"]
    ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=1)  # type: ignore[index]
    ax.plot(*p[-1], "o", color="tab:blue", ms=4)  # type: ignore[index]
    ax.set_title(f"step {k}: {fr['status']}", fontsize=8)
    ax.tick_params(labelsize=6)


def main(argv: list[str] | None = None) -> int:
    """Run the episode, write the PNG and the GIF, print the numbers."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--agent", choices=("goal", "adversarial"), default="goal")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    args = ap.parse_args(argv)
    frames, stats = run_episode(args.steps, args.seed, args.agent)
    scene = stats.pop("scene")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    picks = np.linspace(0, len(frames) - 1, 4).astype(int)
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.2))
    for ax, k in zip(axes, picks, strict=True):
        draw(ax, scene, frames[k], int(k))
    fig.suptitle(f"Shield over the {args.agent} agent, 2 moving obstacles (red; pale: swept "
                 "windows the safe set avoids; blue: active safe set, path)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "moving_obstacles.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(4.2, 3.6))
    sel = frames[::2]
    anim = FuncAnimation(fig, lambda i: draw(ax, scene, sel[i], 2 * i), frames=len(sel))
    anim.save(str(out / "moving_obstacles.gif"), writer=PillowWriter(fps=10), dpi=70)
    plt.close(fig)
    print(json.dumps(stats, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
