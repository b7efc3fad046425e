"""The command lines of the sweeps: ``safe-deepc sweep monte-carlo|ppo`` and the two scripts.

``scripts/monte_carlo.py`` and ``scripts/compare_ppo.py`` and the ``sweep`` sub-command parse the
same flags (:func:`add_monte_carlo_arguments`, :func:`add_ppo_arguments`) and run the same
functions (:func:`monte_carlo_command`, :func:`ppo_command`); each writes its study's JSON,
Markdown table and plots. ``--backend`` and ``--address`` choose where the cells run
(:func:`~safe_deepc_gym.experiments.sweep.run_sweep`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

from .sweep_backends import BACKENDS

__all__ = ["add_backend_arguments", "add_monte_carlo_arguments", "add_ppo_arguments",
           "monte_carlo_command", "ppo_command"]


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """``--backend`` and ``--address``."""
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="where the cells run: ray (a local Ray, or --address), process (a local "
                        "process pool), serial, or auto (Ray if installed, else the process "
                        "pool; serial for one worker) (default: %(default)s)")
    p.add_argument("--address", default=None,
                   help="an existing Ray cluster ('auto' or HOST:PORT) instead of a local Ray")


def _csv(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def add_monte_carlo_arguments(p: argparse.ArgumentParser) -> None:
    """The Monte Carlo's flags (``scripts/monte_carlo.py``, ``safe-deepc sweep monte-carlo``)."""
    p.add_argument("--quick", action="store_true", help="seconds-long smoke grid")
    p.add_argument("--runs-per-cell", type=int, default=None,
                   help="shield episodes per (agent, start) on each shield (default 2)")
    p.add_argument("--random-scenes", type=int, default=None,
                   help="random scenes per env (default 30)")
    p.add_argument("--scenes", default=None,
                   help="comma-separated scenes instead of named + random_1..N: 'named' (the "
                        "env's default), 'random_<i>' or a paper scene (safe-deepc scenes)")
    p.add_argument("--seeds", type=str, default=None, help="comma-separated seeds (default 0)")
    p.add_argument("--out", default="docs/results", help="output folder")
    p.add_argument("--arms", default=None, help="comma-separated: policy,shield")
    p.add_argument("--envs", default=None,
                   help="comma-separated: mecanum,workspace2d,quadcopter-linear,"
                        "quadcopter-nonlinear (the default grid), or the opt-in cells "
                        "workspace2d-moving,mecanum-moving")
    p.add_argument("--noises", default=None,
                   help="comma-separated noise levels (m) to keep of each env's levels, e.g. 0")
    p.add_argument("--workers", "--num-cpus", dest="workers", type=int, default=None,
                   help="worker processes / Ray CPUs (default 2)")
    p.add_argument("--inject-failure", default=None, help=argparse.SUPPRESS)
    add_backend_arguments(p)


def monte_carlo_command(args: argparse.Namespace, command: str) -> int:
    """Run the Monte Carlo the parsed ``args`` describe and write its outputs to ``args.out``.

    ``command`` is recorded in the JSON and the Markdown. Returns the exit code.
    """
    from .monte_carlo import default_config, quick_config, run_monte_carlo, write_outputs
    from .monte_carlo_runs import ENVS

    cfg = quick_config() if args.quick else default_config(args.runs_per_cell)
    upd: dict[str, Any] = {}
    if args.quick and args.runs_per_cell is not None:
        upd["shield_episodes"] = args.runs_per_cell
    if args.random_scenes is not None:
        upd["n_random_scenes"] = args.random_scenes
    if args.seeds:
        upd["policy_seeds"] = upd["shield_seeds"] = tuple(int(s) for s in _csv(args.seeds))
    if args.arms:
        upd["arms"] = _csv(args.arms)
    if args.envs:
        upd["envs"] = _csv(args.envs)
        bad = [e for e in upd["envs"] if e not in ENVS]
        if bad:
            raise ValueError(f"unknown envs {bad}; choose from {list(ENVS)}")
    if args.noises:
        keep = [float(x) for x in _csv(args.noises)]
        upd["noises"] = {e: tuple(n for n in cfg.noises.get(e, ENVS[e]["noises"])
                                  if any(abs(n - k) < 1e-12 for k in keep))
                         for e in upd.get("envs", cfg.envs)}
        empty = [e for e, levels in upd["noises"].items() if not levels]
        if empty:
            raise ValueError(f"--noises {args.noises} keeps no level of {empty}; their levels: "
                             f"{ {e: ENVS[e]['noises'] for e in empty} }")
    if args.workers is not None:
        upd["workers"] = args.workers
    if args.inject_failure:
        upd["inject_failure"] = args.inject_failure
    cfg = dataclasses.replace(cfg, **upd)
    result = run_monte_carlo(cfg, progress=True, backend=args.backend, address=args.address,
                             scenes=_csv(args.scenes) if args.scenes else None)
    for p in write_outputs(result, args.out, command):
        print(f"wrote {p}")
    return 0


def add_ppo_arguments(p: argparse.ArgumentParser) -> None:
    """The PPO comparison's flags (``scripts/compare_ppo.py``, ``safe-deepc sweep ppo``)."""
    p.add_argument("--quick", action="store_true", help="seconds-long smoke run")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (0..n-1)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per trained arm")
    p.add_argument("--eval-episodes", type=int, default=None)
    p.add_argument("--workers", "--num-cpus", dest="workers", type=int, default=None,
                   help="worker processes / Ray CPUs")
    p.add_argument("--envs", nargs="+", default=None, help="env ids")
    p.add_argument("--correction-penalty", type=float, default=None)
    p.add_argument("--out", default="docs/results", help="output directory")
    p.add_argument("--json", default=None, help="also write every episode record here")
    p.add_argument("--from-json", default=None,
                   help="only re-render the report from a saved --json result (no run)")
    p.add_argument("--command", default=None,
                   help="with --from-json: the command that produced the result (if the JSON "
                        "does not record it)")
    add_backend_arguments(p)


def ppo_command(args: argparse.Namespace, command: str) -> int:
    """Run (or with ``--from-json`` re-render) the PPO comparison; returns the exit code."""
    from .ppo import default_config as ppo_default
    from .ppo import quick_config as ppo_quick
    from .ppo import run_comparison, save_json, write_report

    if args.from_json:
        with open(args.from_json) as fh:
            result = json.load(fh)
        run_cmd = result.get("command") or args.command or "(not recorded)"
        md = write_report(result, args.out, run_cmd, rendered_by=command)
        print(f"wrote {md} from {args.from_json}")
        return 0
    cfg = ppo_quick() if args.quick else ppo_default()
    for flag, name in (("timesteps", "total_timesteps"), ("eval_episodes", "eval_episodes"),
                       ("workers", "workers"), ("correction_penalty", "correction_penalty")):
        if getattr(args, flag) is not None:
            cfg = dataclasses.replace(cfg, **{name: getattr(args, flag)})
    if args.seeds is not None:
        cfg = dataclasses.replace(cfg, seeds=tuple(range(args.seeds)))
    if args.envs is not None:
        cfg = dataclasses.replace(cfg, env_ids=tuple(args.envs))
    result = run_comparison(cfg, backend=args.backend, address=args.address, progress=True)
    result["command"] = command
    md = write_report(result, args.out, command)
    if args.json:
        save_json(result, args.json)
    print(f"wrote {md} ({result['wall_s']:.0f} s)")
    return 0
