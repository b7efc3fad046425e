"""BLAS thread limits for the small dense problems of the package."""

from __future__ import annotations

import os

__all__ = ["limit_blas_threads"]


def limit_blas_threads(n: int = 1) -> None:
    """Limit the BLAS thread pools to ``n`` (the QPs are tiny: threads only add latency).

    Uses :mod:`threadpoolctl` when installed; otherwise it sets the usual environment
    variables, which only act if numpy has not loaded its BLAS yet.
    """
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(n))
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(n)
