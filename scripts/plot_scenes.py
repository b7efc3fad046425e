"""Render every named scene through its environment's rgb_array mode into docs/figures/.

Usage: python scripts/plot_scenes.py [--out docs/figures]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from PIL import Image

import safe_deepc_gym  # noqa: F401  (registers the ids)

SCENES: dict[str, tuple[str, dict[str, Any]]] = {
    "mecanum_lab": ("SafeDeePC-Mecanum-v0", {}),
    "six_obstacles": ("SafeDeePC-Workspace2D-v0", {"scene": "six_obstacles"}),
    "two_obstacles": ("SafeDeePC-Workspace2D-v0", {"scene": "two_obstacles"}),
    "quadcopter_walls": ("SafeDeePC-Quadcopter-v0", {}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs/figures")
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    for name, (env_id, kw) in SCENES.items():
        env = gym.make(env_id, render_mode="rgb_array", **kw)
        env.reset(seed=0)
        frame = env.render()
        env.close()
        if not isinstance(frame, np.ndarray):
            raise TypeError(f"{env_id} rendered {type(frame).__name__}, not an RGB array")
        path = out / f"{name}_scene.png"
        Image.fromarray(frame).save(path)
        print(path)


if __name__ == "__main__":
    main()
