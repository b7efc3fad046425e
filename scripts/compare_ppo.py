"""The safe-RL study: PPO, PPO-Lagrangian and the DeePC shield, and the standalone DeePC tracker.

Thin command line around :mod:`safe_deepc_gym.experiments.ppo_study` (the same parser and
function as ``safe-deepc sweep ppo``: :mod:`safe_deepc_gym.experiments.sweep_commands`)::

    python scripts/compare_ppo.py            # full study, writes docs/results/ppo_comparison.md
    python scripts/compare_ppo.py --quick --out /tmp/ppo_quick
    python scripts/compare_ppo.py --envs SafeDeePC-Mecanum-v0 --json mecanum.json.gz \\
        --partial mecanum.jsonl --out /tmp/mec          # one env; --resume goes on after a stop
    python scripts/compare_ppo.py --from-json mecanum.json.gz w2d.json.gz --notes notes.md
    python scripts/compare_ppo.py --backend ray --workers 8   # the cells as Ray tasks
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads: the QPs are tiny, threads add latency

from safe_deepc_gym.experiments.sweep_commands import (  # noqa: E402 - after the thread limits
    add_ppo_arguments,
    ppo_command,
)


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the study (or render saved results), write the report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_ppo_arguments(p)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # one line per cell
    cmd = "python scripts/compare_ppo.py " + " ".join(shlex.quote(x) for x in
                                                     (argv if argv is not None else sys.argv[1:]))
    try:
        return ppo_command(a, cmd.strip())
    except ValueError as e:
        print(f"compare_ppo.py: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
