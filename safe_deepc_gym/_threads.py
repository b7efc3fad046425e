"""BLAS/OpenMP thread limits for the small dense problems of the package.

The package's QPs, Hankel SVDs and least-squares fits are small: a second BLAS thread only
adds synchronisation, and on a loaded machine a thread spin-waiting for a descheduled partner
makes them many times slower. :func:`limit_blas_threads` limits the pools at run time (with
:mod:`threadpoolctl`, which acts on the BLAS and OpenMP libraries already loaded, e.g. the
OpenBLAS of numpy and of scipy) and sets the usual environment variables, which act on the
libraries loaded later and on child processes (process pools, Ray workers).
"""

from __future__ import annotations

import os
from numbers import Integral
from types import TracebackType

from threadpoolctl import threadpool_limits

__all__ = ["THREAD_VARIABLES", "BlasThreadLimit", "limit_blas_threads"]

#: The environment variables read by OpenBLAS, OpenMP and MKL when they are loaded.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class BlasThreadLimit:
    """A thread limit set by :func:`limit_blas_threads`; ``restore()`` (or a ``with``) undoes it.

    Parameters
    ----------
    limits : threadpoolctl.threadpool_limits
        The run-time limit of the loaded libraries (it knows their previous thread counts).
    environ : dict
        The values of :data:`THREAD_VARIABLES` before the call (``None``: unset).
    """

    def __init__(self, limits: threadpool_limits, environ: dict[str, str | None]) -> None:
        self._limits = limits
        self._environ = environ
        self._restored = False

    def restore(self) -> None:
        """Give the loaded libraries their previous thread counts and the variables their values.

        A second call does nothing.
        """
        if self._restored:
            return
        self._restored = True
        self._limits.restore_original_limits()
        for var, value in self._environ.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value

    def __enter__(self) -> BlasThreadLimit:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.restore()


def limit_blas_threads(n: int = 1) -> BlasThreadLimit:
    """Limit the BLAS and OpenMP thread pools to ``n`` threads, now and in child processes.

    The libraries already loaded get ``n`` threads at once
    (:func:`threadpoolctl.threadpool_limits`); :data:`THREAD_VARIABLES` are set to ``n`` for the
    libraries loaded later and for the child processes started while the limit holds. Called as
    a statement, the limit holds for the rest of the process (a worker process); as
    ``with limit_blas_threads(1): ...`` it holds for the block, and the previous thread counts
    and variables come back after it.

    Parameters
    ----------
    n : int
        Threads per pool, at least 1.

    Returns
    -------
    BlasThreadLimit
        The limit (``restore()`` undoes it; usable as a context manager).

    Raises
    ------
    ValueError
        If ``n`` is not a whole number of at least 1.
    """
    if isinstance(n, bool) or not isinstance(n, Integral) or n < 1:
        raise ValueError(f"limit_blas_threads(n) needs a whole number of threads >= 1, got "
                         f"{n!r}; pass e.g. n=1")
    environ = {var: os.environ.get(var) for var in THREAD_VARIABLES}
    for var in THREAD_VARIABLES:
        os.environ[var] = str(int(n))
    return BlasThreadLimit(threadpool_limits(limits=int(n)), environ)
