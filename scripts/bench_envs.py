"""Benchmark the SafeDeePC environments; prints JSON.

Measures, for every id (and both quadcopter models):

- single-env steps/s through ``gym.make`` (time-limit and order wrappers included), random actions
  drawn uniformly from the action box beforehand, automatic reset on episode end; median of
  ``--repeats`` runs;
- env-steps/s of ``gym.make_vec(id, num_envs=8)`` (sync vectorization), median of runs;
- milliseconds per ``render()`` frame with ``render_mode="rgb_array"`` (median).

Usage: ``python scripts/bench_envs.py [--steps 20000] [--repeats 5]`` (about 20 s).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import safe_deepc_gym.envs  # noqa: E402,F401  (registers the ids)

VARIANTS = {
    "SafeDeePC-Workspace2D-v0": ("SafeDeePC-Workspace2D-v0", {}),
    "SafeDeePC-Mecanum-v0": ("SafeDeePC-Mecanum-v0", {}),
    "SafeDeePC-Quadcopter-v0[linear]": ("SafeDeePC-Quadcopter-v0", {"dynamics": "linear"}),
    "SafeDeePC-Quadcopter-v0[nonlinear]": ("SafeDeePC-Quadcopter-v0", {"dynamics": "nonlinear"}),
}


def _box(space: gym.Space[Any]) -> gym.spaces.Box:
    """``space``, which the envs define as a Box (their action space)."""
    if not isinstance(space, gym.spaces.Box):
        raise TypeError(f"expected a Box action space, got {space}")
    return space


def single_env_rate(env_id: str, kwargs: dict, steps: int, repeats: int) -> float:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    box = _box(env.action_space)
    actions = rng.uniform(box.low, box.high, size=(steps, *box.shape)).astype(box.dtype)
    rates = []
    for r in range(repeats):
        env.reset(seed=r)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        rates.append(steps / (time.perf_counter() - t0))
    env.close()
    return statistics.median(rates)


def vec_env_rate(env_id: str, kwargs: dict, steps: int, repeats: int, num_envs: int = 8) -> float:
    vec = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    rng = np.random.default_rng(0)
    box = _box(vec.action_space)
    actions = rng.uniform(box.low, box.high, size=(steps, *box.shape)).astype(box.dtype)
    rates = []
    for r in range(repeats):
        vec.reset(seed=r)
        t0 = time.perf_counter()
        for a in actions:
            vec.step(a)
        rates.append(steps * num_envs / (time.perf_counter() - t0))
    vec.close()
    return statistics.median(rates)


def render_ms(env_id: str, kwargs: dict, frames: int) -> float:
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    env.render()  # first frame builds the figure
    times = []
    for _ in range(frames):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
        t0 = time.perf_counter()
        env.render()
        times.append(1e3 * (time.perf_counter() - t0))
    env.close()
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per single-env run")
    parser.add_argument("--vec-steps", type=int, default=1_000, help="vector steps per run")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--frames", type=int, default=50)
    args = parser.parse_args()
    out: dict = {
        "config": {
            "steps": args.steps,
            "vec_steps": args.vec_steps,
            "repeats": args.repeats,
            "frames": args.frames,
            "python": platform.python_version(),
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
        },
        "single_env_steps_per_s": {},
        "make_vec8_env_steps_per_s": {},
        "render_rgb_array_ms_per_frame": {},
    }
    for name, (env_id, kwargs) in VARIANTS.items():
        out["single_env_steps_per_s"][name] = round(
            single_env_rate(env_id, kwargs, args.steps, args.repeats)
        )
        out["make_vec8_env_steps_per_s"][name] = round(
            vec_env_rate(env_id, kwargs, args.vec_steps, max(1, args.repeats // 2))
        )
        if "nonlinear" not in name:
            out["render_rgb_array_ms_per_frame"][name] = round(
                render_ms(env_id, kwargs, args.frames), 2
            )
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
