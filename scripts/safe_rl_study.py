"""The safe-RL study: PPO, PPO-Lagrangian and the DeePC shield (and the standalone DeePC).

Thin command line around :mod:`safe_deepc_gym.experiments.ppo_study`::

    python scripts/safe_rl_study.py            # full study, writes docs/results/safe_rl_study.md
    python scripts/safe_rl_study.py --quick --out /tmp/ppo_quick
    python scripts/safe_rl_study.py --from-json result.json --notes notes.md   # re-render only
    python scripts/safe_rl_study.py --partial cells.jsonl --resume   # go on after a stop
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import sys
from typing import Any

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads: the QPs are tiny, threads add latency

from safe_deepc_gym.experiments.ppo_study import (  # noqa: E402 - after the thread limits
    ARMS,
    default_study,
    quick_study,
    replace_config,
    run_study,
)
from safe_deepc_gym.experiments.ppo_study_report import (  # noqa: E402
    load_json,
    save_json,
    write_study_report,
)

_NOISE = {"none": (False,), "default": (True,), "both": (False, True)}


def merge_results(paths: list[str]) -> dict[str, Any]:
    """One result from saved runs that differ only in their env ids or arms (cells joined).

    Raises ValueError when the runs' other settings differ (their tables would not compare).
    """
    runs = []
    for path in paths:
        runs.append(load_json(path))
    first = runs[0]
    for path, r in zip(paths[1:], runs[1:], strict=True):
        diff = sorted(k for k in first["config"] if k not in ("env_ids", "arms")
                      and r["config"].get(k) != first["config"][k])
        if diff:
            raise ValueError(f"{path} differs from {paths[0]} in {diff}; merge only runs that "
                             "differ in --envs or --arms")
    if len(runs) == 1:
        first.setdefault("command", "(not recorded)")
        return first
    env_ids = list(dict.fromkeys(e for r in runs for e in r["config"]["env_ids"]))
    arms = list(dict.fromkeys(a for r in runs for a in r["config"]["arms"]))
    return {"config": {**first["config"], "env_ids": env_ids, "arms": arms},
            "cells": [c for r in runs for c in r["cells"]],
            "wall_s": sum(r["wall_s"] for r in runs),
            "command": "`; `".join(r.get("command", "(not recorded)") for r in runs)}


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the study (or re-render a saved one), write the report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="seconds-long smoke run")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (0..n-1)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per trained arm")
    p.add_argument("--eval-episodes", type=int, default=None)
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--envs", nargs="+", default=None, help="env ids")
    p.add_argument("--noise", choices=sorted(_NOISE), default=None,
                   help="noise-free envs, the envs' default noise, or both")
    p.add_argument("--arms", nargs="+", choices=ARMS, default=None)
    p.add_argument("--tie-break", type=float, default=None, help="goal tie-break weight")
    p.add_argument("--out", default="docs/results", help="output directory")
    p.add_argument("--md-name", default="safe_rl_study.md", help="file name of the report")
    p.add_argument("--json", default=None, help="also write every episode record here")
    p.add_argument("--from-json", nargs="+", default=None,
                   help="only re-render the report from saved --json results (no run); "
                        "several results (e.g. one per env) are merged")
    p.add_argument("--notes", default=None, help="a markdown file appended to the report")
    p.add_argument("--partial", default=None,
                   help="append one JSON line per finished cell to this file while running")
    p.add_argument("--resume", action="store_true",
                   help="with --partial: keep the cells that file records, run only the rest")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the stages, per cell
    args = argv if argv is not None else sys.argv[1:]
    cmd = ("python scripts/safe_rl_study.py " + " ".join(shlex.quote(x) for x in args)).strip()
    notes = open(a.notes).read() if a.notes else ""
    if a.from_json:
        result = merge_results(a.from_json)
        md = write_study_report(result, a.out, f"{result['command']}` (report rendered by `{cmd}",
                                notes, md_name=a.md_name)
        print(f"wrote {md} from {a.from_json}")
        return 0
    cfg = quick_study() if a.quick else default_study()
    changes = {"seeds": None if a.seeds is None else tuple(range(a.seeds)),
               "total_timesteps": a.timesteps, "eval_episodes": a.eval_episodes,
               "workers": a.workers, "env_ids": None if a.envs is None else tuple(a.envs),
               "noise": None if a.noise is None else _NOISE[a.noise],
               "arms": None if a.arms is None else tuple(a.arms), "tie_break": a.tie_break}
    cfg = replace_config(cfg, **{k: v for k, v in changes.items() if v is not None})
    result = run_study(cfg, partial=a.partial, resume=a.resume)
    result["command"] = cmd
    if a.json:
        save_json(result, a.json)
    md = write_study_report(result, a.out, cmd, notes, md_name=a.md_name)
    print(f"wrote {md} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
