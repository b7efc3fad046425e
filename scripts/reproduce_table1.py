"""Sec. 6.2 / Table 1: Algorithm 4 against MIP-based DeePC, subspace-identification DeePC and MPC.

Prints the markdown table (ours / paper) and writes the Fig. 11 and Fig. 12 equivalents.
Usage: ``python scripts/reproduce_table1.py [--seed 0] [--fig-dir docs/figures]``.
"""

from __future__ import annotations

import os

# small dense problems: BLAS threading only adds overhead (and noise to the timings)
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402

from safe_deepc_gym.experiments.reproduction import (  # noqa: E402
    bar_check,
    plot_fig11,
    plot_fig12,
    run_table1,
    table1_markdown,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fig-dir", default="docs/figures")
    args = ap.parse_args()
    res = run_table1(seed=args.seed)
    print(table1_markdown(res))
    for c, ok, m in bar_check(res):
        print(f"{'OK ' if ok else 'NO '} {c}: {m}")
    fig = Path(args.fig_dir)
    print(plot_fig11(res, fig / "repro_fig11_trajectories.png"))
    print(plot_fig12(res, fig / "repro_fig12_clearance.png"))
    print(json.dumps(res.rows(), indent=1))


if __name__ == "__main__":
    main()
