"""Bring your own env: a plain Gymnasium env that meets the environment protocol.

The env below does not subclass anything of safe_deepc_gym. It exposes the six pieces of the
protocol (docs/env_protocol.md) as attributes: the scene, the true input set ``U``, the position
outputs, the stop input, the output length, and the measured output in ``info["output"]``.
``env_interface`` checks them (one error naming every missing piece); then the DeePC policy
(``DeePCTracker.from_env``) and the safety filter (``SafetyFilter``) run on it unchanged, from
data they collect themselves.

Run::

    python examples/bring_your_own_env.py [--seed 0]

Prints a JSON summary: the protocol check, the policy's episode (reached, closest clearance) and
the cost steps of an agent that drives into a pillar, without and with the shield.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym
import numpy as np

from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.envs import env_interface
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene
from safe_deepc_gym.wrappers import SafetyFilter


class CorridorRobotEnv(gym.Env[np.ndarray, np.ndarray]):
    """A velocity-commanded robot, ``p+ = p + dt u``, in a 3 m x 1 m corridor with two pillars.

    Observation: the measured position and the offset to the goal (4 floats, bounded by the
    corridor). Action: the velocity in m/s, each entry in [-0.4, 0.4] (this box is ``U``).
    Episodes end in the target, on a collision or after 400 steps.
    """

    metadata = {"render_modes": []}

    def __init__(self, measurement_noise_std: float = 0.0) -> None:
        self.dt = 0.1
        self.noise_std = float(measurement_noise_std)
        self.action_space = gym.spaces.Box(-0.4, 0.4, (2,), np.float32)
        self.observation_space = gym.spaces.Box(-3.0, 3.0, (4,), np.float64)
        # the protocol, as attributes (env_interface reads them from env.unwrapped)
        self.scene = Scene(
            workspace=Polytope.from_bounds([0.0, 0.0], [3.0, 1.0]),
            obstacles=(Polytope.from_bounds([0.9, 0.0], [1.1, 0.55]),
                       Polytope.from_bounds([1.9, 0.45], [2.1, 1.0])),
            start=np.array([0.3, 0.5]),
            target=Polytope.from_center_size([2.7, 0.5], 0.2),
            d_min=0.08,
        )
        self.input_set = Polytope.from_bounds([-0.4, -0.4], [0.4, 0.4])
        self.output_indices = (0, 1)         # y = measured position: both entries
        self.equilibrium_input = np.zeros(2)  # zero velocity stops the robot
        self.output_dim = 2
        self._goal = self.scene.target.center
        self._p = self.scene.start.copy()
        self._t = 0

    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        y = self._p + self.noise_std * self.np_random.standard_normal(2)
        info = {"output": y, "clearance": float(self.scene.clearance(self._p)),
                "is_success": bool(self.scene.in_target(self._p))}
        return np.concatenate([y, self._goal - y]), info

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the scene's start."""
        super().reset(seed=seed)
        self._p, self._t = self.scene.start.copy(), 0
        return self._observe()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move by ``dt * u`` (``u`` clipped into ``U``)."""
        u = np.clip(np.asarray(action, dtype=np.float64), -0.4, 0.4)
        self._p = self._p + self.dt * u
        self._t += 1
        obs, info = self._observe()
        crashed = info["clearance"] <= 0.0 or not self.scene.in_workspace(self._p)
        info["applied_action"] = u
        info["cost"] = float(crashed or info["clearance"] < self.scene.d_min)
        reward = 1.0 if info["is_success"] else (-1.0 if crashed else 0.0)
        return obs, reward, bool(info["is_success"] or crashed), self._t >= 400, info


def track(env: CorridorRobotEnv, seed: int) -> dict[str, Any]:
    """One episode of ``DeePCTracker.from_env`` on the user's env."""
    policy = DeePCTracker.from_env(env, seed=seed)
    obs, info = env.reset(seed=seed)
    min_clearance, steps = info["clearance"], 0
    terminated = truncated = False
    while not (terminated or truncated or info["is_success"]):
        action, _ = policy.predict(obs, output=info["output"])
        obs, reward, terminated, truncated, info = env.step(action)
        policy.observe(info["applied_action"], info["output"])
        min_clearance, steps = min(min_clearance, info["clearance"]), steps + 1
    return {"reached": bool(info["is_success"]), "steps": steps, "n_sets": policy.plan.n_sets,
            "min_clearance_m": round(float(min_clearance), 4)}


def drive_right(env: gym.Env[Any, Any], steps: int, seed: int) -> dict[str, Any]:
    """An agent driving at full speed along +x (into the first pillar), with random jitter."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    cost_steps = interventions = 0
    min_clearance = info["clearance"]
    for _ in range(steps):
        action = np.array([0.4, 0.0]) + rng.uniform(-0.1, 0.1, 2)
        obs, reward, terminated, truncated, info = env.step(action)
        cost_steps += int(info["cost"])
        interventions += int(info.get("safety_filter", {}).get("intervened", False))
        min_clearance = min(min_clearance, info["clearance"])
        if terminated or truncated:
            obs, info = env.reset()
    return {"steps": steps, "cost_steps": cost_steps, "interventions": interventions,
            "min_clearance_m": round(float(min_clearance), 4)}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Check the protocol, run the policy and the shield; print and return the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=300, help="steps of the agent")
    parser.add_argument("--quick", action="store_true", help="100 agent steps")
    args = parser.parse_args(argv)
    steps = 100 if args.quick else args.steps
    iface = env_interface(CorridorRobotEnv())  # raises EnvProtocolError naming what is missing
    result = {
        "protocol": {"n_u": iface.n_u, "n_y": iface.n_y, "output_indices": iface.output_indices},
        "d_min_m": iface.scene.d_min,
        "policy": track(CorridorRobotEnv(), args.seed),
        "agent_unshielded": drive_right(CorridorRobotEnv(), steps, args.seed),
        "agent_shielded": drive_right(SafetyFilter(CorridorRobotEnv()), steps, args.seed),
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
