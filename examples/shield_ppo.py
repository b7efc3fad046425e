"""Train PPO (Stable-Baselines3) behind the DeePC safety filter and count its unsafe steps.

Every action PPO applies during training passes through ``SafetyFilter``, so exploration stays
safe from the first step; the same PPO without the shield is trained for comparison. The cost
steps (``info["cost"]``: closer than ``d_min`` or outside the workspace) are counted by a small
wrapper around each training env. Needs the ``rl`` extra (``pip install -e ".[rl]"``).

Run::

    python examples/shield_ppo.py [--steps 20000] [--seed 0]
    python examples/shield_ppo.py --quick     # 512 training steps: seconds, not a trained agent

Prints a JSON summary. The measured comparison is the safe-RL study
``python scripts/compare_ppo.py`` (docs/results/ppo_comparison.md): PPO, PPO-Lagrangian at
cost limits 0 and 7.5, PPO and PPO-Lagrangian trained under the shield, PPO evaluated under the
shield and the standalone DeePC tracker, on two envs with and without noise, 5 seeds x 20
evaluation episodes, confidence intervals and learning curves.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym

import safe_deepc_gym  # noqa: F401  (registers the SafeDeePC-* ids)
from safe_deepc_gym.wrappers import SafetyFilter

ENV_ID = "SafeDeePC-Workspace2D-v0"


class CostCounter(gym.Wrapper[Any, Any, Any, Any]):
    """Counts the steps with ``info["cost"] > 0`` and the episodes that reach the target."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.cost_steps = self.steps = self.successes = 0

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and count."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self.cost_steps += int(info["cost"] > 0)
        self.successes += int(info.get("is_success", False))
        return obs, float(reward), terminated, truncated, info


def train(shielded: bool, steps: int, seed: int) -> dict[str, Any]:
    """Train PPO for ``steps`` env steps; the counts of its training env."""
    from stable_baselines3 import PPO

    env = gym.make(ENV_ID)
    counter = CostCounter(SafetyFilter(env) if shielded else env)
    n_steps = min(2048, max(64, steps // 4))
    model = PPO("MlpPolicy", counter, n_steps=n_steps, batch_size=64, seed=seed, device="cpu")
    model.learn(steps)
    return {"training_steps": counter.steps, "cost_steps": counter.cost_steps,
            "successes": counter.successes}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Train PPO with and without the shield; print and return the counts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="512 training steps")
    args = parser.parse_args(argv)
    steps = 512 if args.quick else args.steps
    result = {"env_id": ENV_ID, "steps": steps,
              "unshielded": train(False, steps, args.seed),
              "shielded": train(True, steps, args.seed)}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
