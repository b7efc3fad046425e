"""Shield a random agent with the DeePC safety filter and count the unsafe steps it prevents.

``SafetyFilter`` wraps the env: at every step it certifies the agent's proposed action (or
replaces it by the closest certified one) using a predictive model learnt from data it
collects itself when constructed -- no model of the robot. The same agent with the same seed
runs once without and once with the shield; ``info["cost"]`` is 1 on every step closer than
``d_min`` to an obstacle or outside the workspace.

Run::

    python examples/shield_random_agent.py [--steps 1000] [--seed 0]
    python examples/shield_random_agent.py --quick      # 200 steps

Prints a JSON summary: cost steps without and with the shield, interventions, fallbacks and the
closest clearance of the shielded run.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym

import safe_deepc_gym  # noqa: F401  (registers the SafeDeePC-* ids)
from safe_deepc_gym.wrappers import SafetyFilter

ENV_ID = "SafeDeePC-Mecanum-v0"


def rollout(env: gym.Env[Any, Any], steps: int, seed: int) -> dict[str, float]:
    """Uniform random actions for ``steps`` steps (episodes restart); cost and clearance."""
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    cost_steps, interventions, fallbacks, min_clearance = 0, 0, 0, float(info["clearance"])
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        cost_steps += int(info["cost"])
        min_clearance = min(min_clearance, float(info["clearance"]))
        report = info.get("safety_filter")
        if report is not None:
            interventions += int(report["intervened"])
            fallbacks += int(report["fallback"] is not None)
        if terminated or truncated:
            obs, info = env.reset()
    return {"cost_steps": cost_steps, "interventions": interventions,
            "fallback_steps": fallbacks, "min_clearance_m": round(min_clearance, 4)}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the random agent unshielded and shielded; print and return the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="200 steps")
    args = parser.parse_args(argv)
    steps = 200 if args.quick else args.steps
    bare = rollout(gym.make(ENV_ID), steps, args.seed)
    shield = SafetyFilter(gym.make(ENV_ID))  # collects its own data, then certifies each step
    shielded = rollout(shield, steps, args.seed)
    result = {"env_id": ENV_ID, "steps": steps, "d_min_m": shield.scene.d_min,
              "unshielded": bare, "shielded": shielded}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
