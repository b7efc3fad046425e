"""What the benchmark scripts print: time statistics, a pure-JSON stdout, where the JSON goes."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def stats_ms(v: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Median, p95 and max of times given in seconds, in ms."""
    a = np.asarray(v) * 1e3
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)),
            "max_ms": float(np.max(a))}


def tail_stats_ms(v: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Count, median, p95, p99 and max of times given in seconds, in ms."""
    a = np.asarray(v, dtype=np.float64) * 1e3
    if a.size == 0:
        return {"count": 0}
    return {"count": int(a.size), "median_ms": float(np.median(a)),
            "p95_ms": float(np.percentile(a, 95)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max())}


class StdoutToStderr:
    """Redirect the C-level stdout (solver banners) to stderr so stdout stays pure JSON."""

    def __enter__(self) -> StdoutToStderr:
        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(2, 1)
        return self

    def __exit__(self, *exc: Any) -> None:
        sys.stdout.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)


def output_path(args: argparse.Namespace, default: Path) -> Path | None:
    """The JSON file to write besides stdout: ``--out``, else ``default`` for a full run.

    ``--out -`` writes none; a ``--quick`` or partial run writes only where ``--out`` says, so
    that it never replaces the full run's results.
    """
    if args.out is not None:
        return None if args.out == "-" else Path(args.out)
    return None if (args.quick or args.predict) else default
