"""Regenerate every table and figure of docs/reproduction.md (Table 1, Figs. 6-7, 9-12).

Usage: ``python scripts/reproduce_paper.py [--seed 0]``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import json  # noqa: E402

from safe_deepc_gym.experiments.reproduction import reproduce_all  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--doc", default="docs/reproduction.md")
    ap.add_argument("--fig-dir", default="docs/figures")
    args = ap.parse_args()
    rec = reproduce_all(doc_path=args.doc, fig_dir=args.fig_dir, seed=args.seed)
    print(json.dumps({"table1": rec["table1"], "scenes": rec["scenes"], "bar": rec["bar"]},
                     indent=1, default=str))
    print(f"wrote {args.doc}")


if __name__ == "__main__":
    main()
