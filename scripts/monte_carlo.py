"""Seeded Monte Carlo of the DeePC policy and the safety filter.

    python scripts/monte_carlo.py                 # the full grid (about 30 min on 2 cores)
    python scripts/monte_carlo.py --quick         # seconds-long smoke grid
    python scripts/monte_carlo.py --arms shield --envs mecanum,workspace2d --runs-per-cell 2

Writes ``monte_carlo.json`` (every run's record and the cell summaries) and ``monte_carlo.md``
(the table, the command that made it and the bar check of the safe-by-default targets) to ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from safe_deepc_gym.experiments.monte_carlo import (  # noqa: E402
    default_config,
    quick_config,
    run_monte_carlo,
    write_outputs,
)
from safe_deepc_gym.experiments.monte_carlo_runs import ENVS  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the grid, write the outputs; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="seconds-long smoke grid")
    ap.add_argument("--runs-per-cell", type=int, default=None,
                    help="shield episodes per (agent, start) on each shield (default 2)")
    ap.add_argument("--random-scenes", type=int, default=None,
                    help="random scenes per env (default 30)")
    ap.add_argument("--seeds", type=str, default=None, help="comma-separated seeds (default 0)")
    ap.add_argument("--out", default="docs/results", help="output folder")
    ap.add_argument("--arms", default=None, help="comma-separated: policy,shield")
    ap.add_argument("--envs", default=None,
                    help="comma-separated: mecanum,workspace2d,quadcopter-linear,"
                         "quadcopter-nonlinear")
    ap.add_argument("--noises", default=None,
                    help="comma-separated noise levels (m) to keep of each env's levels, e.g. 0")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default 2)")
    ap.add_argument("--inject-failure", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    cfg = quick_config() if args.quick else default_config(args.runs_per_cell)
    upd: dict[str, object] = {}
    if args.quick and args.runs_per_cell is not None:
        upd["shield_episodes"] = args.runs_per_cell
    if args.random_scenes is not None:
        upd["n_random_scenes"] = args.random_scenes
    if args.seeds:
        seeds = tuple(int(s) for s in args.seeds.split(","))
        upd["policy_seeds"] = upd["shield_seeds"] = seeds
    if args.arms:
        upd["arms"] = tuple(a.strip() for a in args.arms.split(","))
    if args.envs:
        upd["envs"] = tuple(e.strip() for e in args.envs.split(","))
    if args.noises:
        keep = [float(x) for x in args.noises.split(",")]
        envs = upd.get("envs", cfg.envs)
        upd["noises"] = {e: tuple(n for n in cfg.noises.get(e, ENVS[e]["noises"])
                                  if any(abs(n - k) < 1e-12 for k in keep))
                         for e in envs}  # type: ignore[union-attr]
    if args.workers is not None:
        upd["workers"] = args.workers
    if args.inject_failure:
        upd["inject_failure"] = args.inject_failure
    cfg = dataclasses.replace(cfg, **upd)  # type: ignore[arg-type]
    result = run_monte_carlo(cfg, progress=True)
    cmd = "python scripts/monte_carlo.py " + " ".join(sys.argv[1:] if argv is None else argv)
    for p in write_outputs(result, args.out, cmd.strip()):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
