"""Command-line entry point ``safe-deepc``.

Sub-commands
------------
``demo``
    Algorithm 4 end to end on one environment: collect persistently exciting data through the env,
    plan the safe sets, track them with DeePC; prints a summary and writes figures.
``scenes``
    Lists the named scenes of the paper.
``sweep``
    Runs a study's grid (``monte-carlo``, ``ppo``) as Ray tasks, or serially without Ray.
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
    _add_sweep_parser(sub)
    return p


def _add_sweep_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from .experiments.sweep_commands import add_monte_carlo_arguments, add_ppo_arguments

    s = sub.add_parser(
        "sweep", help="run a study's grid of cells as Ray tasks (or serially without Ray)",
        description="Run a grid of (env, scene, seed, noise, arm) cells as tasks: on a local Ray "
        "(ray.init()) by default, on an existing cluster with --address, or, without Ray "
        "installed, on a local process pool or serially (pip install 'safe_deepc_gym[ray]' for "
        "Ray). Results are the same on every backend. See docs/sweeps.md.")
    studies = s.add_subparsers(dest="study", required=True)
    mc = studies.add_parser(
        "monte-carlo", help="the Monte Carlo of the DeePC policy and the safety filter",
        description="The Monte Carlo of scripts/monte_carlo.py: writes monte_carlo.json, .md "
        "(and .parquet with pyarrow) to --out. Example: safe-deepc sweep monte-carlo --envs "
        "mecanum --scenes two_obstacles --seeds 0,1 --noises 0 --arms shield --out DIR")
    add_monte_carlo_arguments(mc)
    ppo = studies.add_parser(
        "ppo", help="PPO with and without the safety filter, and the DeePC tracker",
        description="The PPO comparison of scripts/compare_ppo.py (needs the 'rl' extra): "
        "writes ppo_comparison.md and the learning curves to --out. Example: safe-deepc sweep "
        "ppo --quick --out DIR")
    add_ppo_arguments(ppo)


def _sweep(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    import shlex

    from .experiments.sweep_commands import monte_carlo_command, ppo_command

    words = list(sys.argv[1:] if argv is None else argv)
    command = "safe-deepc " + " ".join(shlex.quote(w) for w in words)
    run = monte_carlo_command if args.study == "monte-carlo" else ppo_command
    try:
        return run(args, command)
    except (ValueError, ImportError) as e:
        print(f"safe-deepc sweep {args.study}: error: {e}", file=sys.stderr)
        return 2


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
    if args.command == "sweep":
        return _sweep(args, argv)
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
