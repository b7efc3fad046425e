"""Make every SafeDeePC environment, step it, and read what the controllers read.

Each id exposes its scene (workspace, obstacles, start, target, ``d_min``), its true input set
``U`` and the measured output ``info["output"]``; ``info["cost"]`` is 1 when the robot is closer
than ``d_min`` to an obstacle (the Safety-Gymnasium convention).

Run::

    python examples/make_env.py [--steps 50] [--seed 0]

Prints one JSON line per env id (dimensions, ``d_min``, steps taken, cost steps, closest
clearance).
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import safe_deepc_gym  # noqa: F401  (registers the SafeDeePC-* ids)
from safe_deepc_gym.envs import ENV_IDS


def run(env_id: str, steps: int, seed: int) -> dict[str, object]:
    """Step ``env_id`` with seeded random actions and summarise what it exposes."""
    env = gym.make(env_id)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    scene = env.unwrapped.scene
    cost_steps, clearances = 0, [info["clearance"]]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        cost_steps += int(info["cost"])
        clearances.append(info["clearance"])
        if terminated or truncated:
            obs, info = env.reset()
    env.close()
    return {
        "env_id": env_id,
        "n_u": int(env.action_space.shape[0]),
        "n_y": int(np.asarray(info["output"]).size),
        "scene_dim": scene.dim,
        "obstacles": len(scene.obstacles),
        "d_min": scene.d_min,
        "input_set_constraints": env.unwrapped.input_set.n_constraints,
        "steps": steps,
        "cost_steps": cost_steps,
        "min_clearance": round(float(min(clearances)), 4),
    }


def main(argv: list[str] | None = None) -> list[dict[str, object]]:
    """Run every registered id; returns the summaries it prints."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    results = [run(env_id, args.steps, args.seed) for env_id in ENV_IDS]
    for r in results:
        print(json.dumps(r))
    return results


if __name__ == "__main__":
    main()
