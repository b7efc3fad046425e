"""Are the tracker's solvers bit for bit repeatable from process to process? Prints JSON.

The synthetic quadcopter-like ROPT system of ``bench_online.py`` (:mod:`benchlib.systems`: 12
outputs, T_ini 10, N 10, seeded data and noise) runs a closed loop of ``--steps`` steps with each
solver (``daqp``, the default; ``active_set``; ``proxsuite``) in ``--processes`` fresh Python
processes. Per solver: the distinct SHA-1 digests of the applied inputs over the processes (one
digest: the same bits in every process) and the largest difference of an input from the first
process's.

Usage: ``python scripts/check_repeatability.py [--steps 60] [--processes 6] [--out PATH]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

SOLVERS = ("daqp", "active_set", "proxsuite")


def child(solver: str, steps: int) -> list[list[float]]:
    """The inputs the closed loop applied, with ``solver``, in this process."""
    from benchlib.systems import closed_loop, make_data, quad_system, tracker

    cfg = quad_system()
    tr = tracker(cfg, make_data(cfg, cfg["T"]), True, solver=solver)
    closed_loop(cfg, tr, steps)
    return np.array([d.action for d in tr.diagnostics]).tolist()


def main() -> None:
    """Run the children, compare their inputs, print (and write) the JSON."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--processes", type=int, default=6)
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.steps)))
        return
    out: dict[str, object] = {"command": "python scripts/check_repeatability.py "
                              + " ".join(sys.argv[1:]), "steps": args.steps,
                              "processes": args.processes}
    for solver in SOLVERS:
        runs = []
        for _ in range(args.processes):
            r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", solver,
                                "--steps", str(args.steps)], check=True, capture_output=True,
                               text=True)
            runs.append(np.array(json.loads(r.stdout.splitlines()[-1])))
        digests = sorted({hashlib.sha1(u.tobytes()).hexdigest()[:12] for u in runs})
        out[solver] = {"distinct_digests": digests,
                       "same_bits_in_every_process": len(digests) == 1,
                       "max_input_diff": float(max(np.max(np.abs(u - runs[0])) for u in runs))}
    text = json.dumps(out, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
