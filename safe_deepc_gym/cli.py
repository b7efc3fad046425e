"""Command-line entry point ``safe-deepc``.

Sub-commands
------------
``demo``
    Algorithm 4 end to end on one environment: collect persistently exciting data through the env,
    plan the safe sets, track them with DeePC; prints a summary and writes figures.
``scenes``
    Lists the named scenes of the paper.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

ENV_ALIASES = {
    "mecanum": "SafeDeePC-Mecanum-v0",
    "workspace2d": "SafeDeePC-Workspace2D-v0",
    "quadcopter": "SafeDeePC-Quadcopter-v0",
}


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="safe-deepc", description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="collect data, plan safe sets and track them with DeePC")
    d.add_argument(
        "--env",
        default="mecanum",
        help=f"one of {sorted(ENV_ALIASES)} or a registered SafeDeePC id (default: mecanum)",
    )
    d.add_argument("--seed", type=int, default=0, help="seed of data collection and noise")
    d.add_argument(
        "--out", default="demo_output", help="directory for figures (default: %(default)s)"
    )
    d.add_argument("--gif", action="store_true", help="also write a GIF of the env's frames")
    d.add_argument(
        "--quad-mode",
        choices=("thrust", "velocity"),
        default=None,
        help="quadcopter only: DeePC on the rotor thrusts (default) or on the velocity commands "
        "of the PD loop",
    )
    d.add_argument(
        "--measurement-noise",
        type=float,
        default=None,
        metavar="STD",
        help="std (m, rad) of the env's output noise instead of its default (e.g. 0.001 for the "
        "quadcopter; noisy quadcopters use QUAD_NOISY_SETTINGS)",
    )
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    sub.add_parser("scenes", help="list the paper's named scenes")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    args = _parser().parse_args(argv)
    if args.command == "scenes":
        from .scenes import SCENE_NAMES, get_scene

        for name in SCENE_NAMES:
            s = get_scene(name)
            lo, hi = s.workspace.bounds
            print(
                f"{name:18s} {s.dim}-D  {len(s.obstacles)} obstacles  size {(hi - lo).tolist()} m"
                f"  d_min {s.d_min} m"
            )
        return 0
    from .experiments.demo import run_demo

    env_id = ENV_ALIASES.get(args.env.lower(), args.env)
    noise = args.measurement_noise
    if noise is not None and not (noise >= 0.0 and noise < float("inf")):
        print(f"safe-deepc demo: error: --measurement-noise must be a finite std >= 0, got "
              f"{noise}", file=sys.stderr)
        return 2
    env_kwargs = None if noise is None else {"measurement_noise_std": noise}
    try:
        result = run_demo(env_id, seed=args.seed, out_dir=args.out, gif=args.gif,
                          quad_mode=args.quad_mode, env_kwargs=env_kwargs)
    except ValueError as e:
        print(f"safe-deepc demo: error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result.summary(), indent=2))
    else:
        print(result.report())
    return 0 if result.reached and result.safe else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
