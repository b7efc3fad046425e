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
import logging
import sys
from collections.abc import Sequence

ENV_ALIASES = {
    "mecanum": "SafeDeePC-Mecanum-v0",
    "workspace2d": "SafeDeePC-Workspace2D-v0",
    "quadcopter": "SafeDeePC-Quadcopter-v0",
}

DESCRIPTION = """\
Safe motion planning for robots with unknown dynamics: collect persistently exciting data
through a Gymnasium env, plan a chain of convex safe sets around its obstacles, and track them
with data-enabled predictive control (DeePC), as a policy or as a safety filter (shield) over
learned agents."""
EPILOG = """examples:
  safe-deepc demo                          the mecanum robot in the lab scene (writes demo_output/)
  safe-deepc demo --env quadcopter --gif   the quadcopter through two walls, with a GIF
  safe-deepc demo --env workspace2d --json the point robot; the summary as JSON
  safe-deepc demo -v                       also log the demo's stages (INFO records)
  safe-deepc scenes                        the paper's named scenes
  python -m safe_deepc_gym --help          the same command line

'safe-deepc <command> --help' describes a command's options."""

_HANDLER_NAME = "safe-deepc-cli"


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="safe-deepc", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _logging_options(p, 0, False)
    common = argparse.ArgumentParser(add_help=False)  # the same options after the command
    _logging_options(common, argparse.SUPPRESS, argparse.SUPPRESS)
    sub = p.add_subparsers(dest="command", required=True, title="commands", metavar="<command>")
    d = sub.add_parser(
        "demo", parents=[common], help="collect data, plan safe sets and track them with DeePC",
        description="Algorithm 4 end to end on one environment: collect persistently exciting "
        "data through the env, plan the safe sets, track them with DeePC; prints a summary and "
        "writes the figures. Exit code 0 if the target was reached safely, else 1.")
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
        "quadcopter; the tracker chooses its data length and margin from the data)",
    )
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    sub.add_parser("scenes", parents=[common], help="list the paper's named scenes")
    _add_sweep_parser(sub, common)
    return p


def _logging_options(p: argparse.ArgumentParser, verbose: object, quiet: object) -> None:
    p.add_argument("-v", "--verbose", action="count", default=verbose,
                   help="log more: -v the stages (INFO), -vv everything (DEBUG)")
    p.add_argument("-q", "--quiet", action="store_true", default=quiet,
                   help="log errors only and show no progress bar")


def configure_logging(verbosity: int) -> logging.Handler:
    """Log the package's records (and Python warnings) to stderr at a level set by verbosity.

    Parameters
    ----------
    verbosity : int
        -1 (``--quiet``): errors only; 0: warnings; 1 (``-v``): info; 2 (``-vv``): debug.

    Returns
    -------
    logging.Handler
        The handler on the ``safe_deepc_gym`` and ``py.warnings`` loggers (replacing the one of
        an earlier call).
    """
    level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(
        max(-1, min(verbosity, 2)), logging.DEBUG)
    handler = logging.StreamHandler(sys.stderr)
    handler.set_name(_HANDLER_NAME)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    for name in ("safe_deepc_gym", "py.warnings"):
        log = logging.getLogger(name)
        for h in [h for h in log.handlers if h.get_name() == _HANDLER_NAME]:
            log.removeHandler(h)
        log.addHandler(handler)
        log.setLevel(level)
        log.propagate = False
    return handler


def _add_sweep_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                      common: argparse.ArgumentParser) -> None:
    from .experiments.sweep_commands import add_monte_carlo_arguments, add_ppo_arguments

    s = sub.add_parser(
        "sweep", parents=[common],
        help="run a study's grid of cells as Ray tasks (or serially without Ray)",
        description="Run a grid of (env, scene, seed, noise, arm) cells as tasks: on a local Ray "
        "(ray.init()) by default, on an existing cluster with --address, or, without Ray "
        "installed, on a local process pool or serially (pip install 'safe_deepc_gym[ray]' for "
        "Ray). Results are the same on every backend. See docs/sweeps.md.")
    studies = s.add_subparsers(dest="study", required=True)
    mc = studies.add_parser(
        "monte-carlo", parents=[common],
        help="the Monte Carlo of the DeePC policy and the safety filter",
        description="The Monte Carlo of scripts/monte_carlo.py: writes monte_carlo.json, .md "
        "(and .parquet with pyarrow) to --out. Example: safe-deepc sweep monte-carlo --envs "
        "mecanum --scenes two_obstacles --seeds 0,1 --noises 0 --arms shield --out DIR")
    add_monte_carlo_arguments(mc)
    ppo = studies.add_parser(
        "ppo", parents=[common],
        help="the safe-RL study: PPO, PPO-Lagrangian, the DeePC shield, the DeePC tracker",
        description="The safe-RL study of scripts/compare_ppo.py (needs the 'rl' extra): PPO, "
        "PPO-Lagrangian (cost limits 0 and 7.5), PPO trained or evaluated under the shield, "
        "PPO-Lagrangian under the shield and the standalone DeePC tracker on every env, noise "
        "setting and seed; writes ppo_comparison.md and the learning curves to --out. "
        "Example: safe-deepc sweep ppo --quick --envs SafeDeePC-Workspace2D-v0 --out DIR")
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
    configure_logging(-1 if args.quiet else args.verbose)
    logging.captureWarnings(True)  # a warning is a log line, not a source line
    try:
        return _run(args, argv)
    finally:
        logging.captureWarnings(False)


def _run(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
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
                          quad_mode=args.quad_mode, env_kwargs=env_kwargs,
                          progress=not args.quiet and sys.stderr.isatty())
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
