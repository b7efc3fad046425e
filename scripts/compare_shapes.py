"""Compare the safe-set shapes (homothety = paper, box, iris) in closed loop; print JSON.

For six_obstacles and two_obstacles (SafeDeePC-Workspace2D-v0, noise-free) and mecanum_lab
(SafeDeePC-Mecanum-v0, default measurement noise): per seed one data set, then every shape is
planned and tracked by DeePCTracker with the same data and the per-env settings of
``safe_deepc_gym.experiments.demo.DEMO_SETTINGS``.

Usage::

    python scripts/compare_shapes.py [--seeds 0 1 2] [--scenes six_obstacles ...] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from safe_deepc_gym.experiments.shape_comparison import (  # noqa: E402
    CASES,
    SHAPES,
    compare_shapes,
    markdown_table,
)


def main() -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--scenes", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=list(SHAPES))
    ap.add_argument("--max-steps", type=int, default=None, help="closed-loop step cap")
    ap.add_argument("--markdown", action="store_true", help="also print the table to stderr")
    args = ap.parse_args()
    res = compare_shapes(args.scenes, args.seeds, args.shapes, max_steps=args.max_steps)
    if args.markdown:
        print(markdown_table(res), file=sys.stderr)
    print(json.dumps(res, indent=1, default=float))


if __name__ == "__main__":
    main()
