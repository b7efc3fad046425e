"""Seeded Monte Carlo of the DeePC policy and the safety filter.

    python scripts/monte_carlo.py                 # the full grid (about 30 min on 2 cores)
    python scripts/monte_carlo.py --quick         # seconds-long smoke grid
    python scripts/monte_carlo.py --arms shield --envs mecanum,workspace2d --runs-per-cell 2
    python scripts/monte_carlo.py --backend ray --address auto   # on an existing Ray cluster

Writes ``monte_carlo.json`` (every run's record and the cell summaries) and ``monte_carlo.md``
(the table, the command that made it and the bar check of the safe-by-default targets) to ``--out``.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from safe_deepc_gym.experiments.sweep_commands import (  # noqa: E402
    add_monte_carlo_arguments,
    monte_carlo_command,
)


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the grid, write the outputs; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_monte_carlo_arguments(ap)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the stages, per cell
    cmd = "python scripts/monte_carlo.py " + " ".join(sys.argv[1:] if argv is None else argv)
    return monte_carlo_command(args, cmd.strip())


if __name__ == "__main__":
    raise SystemExit(main())
