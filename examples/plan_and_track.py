"""Plan safe sets and track them with DeePC from data alone (Algorithm 4).

``DeePCTracker.from_env`` collects persistently exciting data through the env (inputs in ``U``,
under a position hold that never leaves the free space), plans the chain of safe sets
(Algorithms 1-3) and chooses the regularisation, the rank and the set tightening from held-out
prediction errors of the data. The loop below is the SB3-style policy API: ``predict`` then
``observe`` the input the env applied.

Run::

    python examples/plan_and_track.py [--env mecanum|workspace2d] [--noise 0.005] [--seed 0]
    python examples/plan_and_track.py --quick     # Workspace2D, noise-free: a few seconds

Prints a JSON summary: reached, steps, the closest distance to an obstacle and ``d_min``, the
number of sets and the values ``from_env`` chose.
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym

import safe_deepc_gym  # noqa: F401  (registers the SafeDeePC-* ids)
from safe_deepc_gym.control import DeePCTracker

ENVS = {"mecanum": "SafeDeePC-Mecanum-v0", "workspace2d": "SafeDeePC-Workspace2D-v0"}


def run(env_name: str, noise: float, seed: int) -> dict[str, object]:
    """One episode of the self-configured DeePC policy on ``env_name``."""
    env = gym.make(ENVS[env_name], measurement_noise_std=noise)
    policy = DeePCTracker.from_env(env, seed=seed)
    report = policy.plan.verify()  # Problem 3.2: sets keep d_min, neighbours intersect
    obs, info = env.reset(seed=seed)
    min_clearance = info["clearance"]
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated or info.get("is_success", False)):
        action, _ = policy.predict(obs, output=info["output"])
        obs, reward, terminated, truncated, info = env.step(action)
        policy.observe(info["applied_action"], info["output"])
        min_clearance = min(min_clearance, info["clearance"])
        steps += 1
    env.close()  # (the env's d_min below; the plan keeps d_min + a margin chosen from the data)
    return {
        "env_id": ENVS[env_name],
        "noise_m": noise,
        "reached": bool(info.get("is_success", False)),
        "steps": steps,
        "min_clearance_m": round(float(min_clearance), 4),
        "d_min_m": env.unwrapped.scene.d_min,
        "n_sets": policy.plan.n_sets,
        "plan_verified": bool(report.ok),
        "autoconf": {k: v for k, v in policy.autoconf.items() if isinstance(v, (int, float))},
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Parse the options, run one episode, print and return its summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", choices=sorted(ENVS), default="mecanum")
    parser.add_argument("--noise", type=float, default=0.005,
                        help="measurement noise std in m (the env's default is 0.005)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true",
                        help="the smallest setting: Workspace2D without noise")
    args = parser.parse_args(argv)
    if args.quick:
        args.env, args.noise = "workspace2d", 0.0
    result = run(args.env, args.noise, args.seed)
    print(json.dumps(result, default=str))
    return result


if __name__ == "__main__":
    main()
