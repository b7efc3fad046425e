"""The command lines of the sweeps: ``safe-deepc sweep monte-carlo|ppo`` and the two scripts.

``scripts/monte_carlo.py`` and ``scripts/compare_ppo.py`` and the ``sweep`` sub-command parse the
same flags (:func:`add_monte_carlo_arguments`, :func:`add_ppo_arguments`) and run the same
functions (:func:`monte_carlo_command`, :func:`ppo_command`); each writes its study's JSON,
Markdown table and plots. ``--backend`` and ``--address`` choose where the cells run
(:func:`~safe_deepc_gym.experiments.sweep.run_sweep`). The ``ppo`` study is the safe-RL study
of :mod:`~safe_deepc_gym.experiments.ppo_study` (PPO, PPO-Lagrangian, the shield, the DeePC
tracker), reported in ``ppo_comparison.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from .sweep_backends import BACKENDS

__all__ = ["PPO_NOISE", "add_backend_arguments", "add_monte_carlo_arguments",
           "add_ppo_arguments", "monte_carlo_command", "ppo_command"]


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


#: ``--noise``: the noise settings of the study's envs.
PPO_NOISE = {"none": (False,), "default": (True,), "both": (False, True)}


def add_ppo_arguments(p: argparse.ArgumentParser) -> None:
    """The safe-RL study's flags (``scripts/compare_ppo.py``, ``safe-deepc sweep ppo``).

    ``--arms`` is checked by :class:`~.ppo_study.StudyConfig` (the parser does not import the
    study, so that building the ``safe-deepc`` parser stays fast).
    """
    p.add_argument("--quick", action="store_true",
                   help="smoke run (1 seed, noise-free, 512 steps, 2 evaluation episodes)")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (0..n-1; default 5)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="env steps per trained arm and seed (default 20000)")
    p.add_argument("--eval-episodes", type=int, default=None,
                   help="evaluation episodes per seed and arm (default 20)")
    p.add_argument("--workers", "--num-cpus", dest="workers", type=int, default=None,
                   help="worker processes / Ray CPUs (default 2)")
    p.add_argument("--envs", nargs="+", default=None,
                   help="env ids (default SafeDeePC-Mecanum-v0 SafeDeePC-Workspace2D-v0)")
    p.add_argument("--noise", choices=sorted(PPO_NOISE), default=None,
                   help="noise-free envs, the envs' default noise, or both (default both)")
    p.add_argument("--arms", nargs="+", default=None,
                   help="arms of experiments.ppo_study.ARMS (default: all seven)")
    p.add_argument("--tie-break", type=float, default=None,
                   help="goal tie-break weight of the _tb / _tangent rows (default 0.5)")
    p.add_argument("--out", default="docs/results", help="output directory")
    p.add_argument("--md-name", default="ppo_comparison.md", help="file name of the report")
    p.add_argument("--json", default=None,
                   help="also write the result (every episode record) here; gzip for *.gz")
    p.add_argument("--from-json", nargs="+", default=None, metavar="RESULT",
                   help="no run: render the report from saved --json results; several (e.g. "
                        "one per env) are united into one report")
    p.add_argument("--notes", default=None, help="a markdown file appended to the report")
    p.add_argument("--partial", default=None,
                   help="append one JSON line per finished cell to this file while running")
    p.add_argument("--resume", action="store_true",
                   help="with --partial: keep the cells that file records, run only the rest")
    add_backend_arguments(p)


def ppo_command(args: argparse.Namespace, command: str) -> int:
    """Run (or with ``--from-json`` render) the safe-RL study; returns the exit code.

    Writes ``args.md_name`` and its learning curves to ``args.out`` and, with ``--json``, the
    result. ``command`` is recorded in the result and the report.

    Raises
    ------
    ValueError
        Bad flags, unreadable ``--from-json`` files, or results that cannot be united
        (:func:`~.ppo_study_results.merge_results`).
    """
    from .ppo_study import default_study, quick_study, replace_config, run_study
    from .ppo_study_report import write_study_report
    from .ppo_study_results import load_results, merge_results, save_json

    try:
        notes = Path(args.notes).read_text() if args.notes else ""
    except OSError as e:
        raise ValueError(f"--notes {args.notes!r}: cannot read it ({e})") from None
    if args.from_json:
        run_flags = [f for f in ("quick", "seeds", "timesteps", "eval_episodes", "workers",
                                 "envs", "noise", "arms", "tie_break", "partial", "resume")
                     if getattr(args, f) not in (None, False)]
        if run_flags:
            raise ValueError(f"--from-json renders saved results and runs nothing: drop "
                             f"{['--' + f.replace('_', '-') for f in run_flags]}")
        result = merge_results(load_results(args.from_json), list(args.from_json))
        if args.json:
            save_json(result, args.json)
        md = write_study_report(result, args.out, notes, md_name=args.md_name,
                                rendered_by=command)
        print(f"wrote {md} from {len(args.from_json)} result(s)")
        return 0
    if args.resume and not args.partial:
        raise ValueError("--resume needs --partial FILE: the record of the run to go on with")
    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    cfg = quick_study() if args.quick else default_study()
    changes = {"seeds": None if args.seeds is None else tuple(range(args.seeds)),
               "total_timesteps": args.timesteps, "eval_episodes": args.eval_episodes,
               "workers": args.workers, "env_ids": None if args.envs is None else
               tuple(args.envs), "noise": None if args.noise is None else PPO_NOISE[args.noise],
               "arms": None if args.arms is None else tuple(args.arms),
               "tie_break": args.tie_break}
    cfg = replace_config(cfg, **{k: v for k, v in changes.items() if v is not None})
    for path in (args.json, args.partial):  # before hours of training, not after
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
    result = run_study(cfg, partial=args.partial, resume=args.resume, backend=args.backend,
                       address=args.address, progress=True)
    result["command"] = command
    if args.json:
        save_json(result, args.json)
    md = write_study_report(result, args.out, notes, md_name=args.md_name)
    print(f"wrote {md} ({result['wall_s']:.0f} s)")
    return 0
