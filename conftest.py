"""Process-wide setup of the test suite, loaded by pytest before any test module imports numpy.

One BLAS/OpenMP thread per process. The problems of the suite are small dense matrices (Hankel
SVDs, QPs), for which a second BLAS thread only adds synchronisation; on a loaded machine, and
under ``pytest -n`` (one worker per core), OpenBLAS threads spin-waiting for a descheduled
partner made one SVD of a 480 x 220 Hankel matrix 37 times slower (1.9 s vs 72.6 s for five).
:func:`safe_deepc_gym._threads.limit_blas_threads` (called by the experiments around their
runs) limits the loaded libraries with ``threadpoolctl`` and sets the same variables.
The variables are inherited by the suite's subprocesses (xdist workers, process pools, Ray).
A value set in the environment is kept.

Property tests (hypothesis) run derandomised: the same examples on every run.

Tests marked ``long(cpu_s)`` (the longest of the default suite, tens of CPU seconds to a few)
run first, longest first: under ``pytest -n auto --dist loadgroup`` the workers take one test
at a time, so the short tests fill in behind them and the workers finish together instead of
one worker ending the run on a cold mypy check. The other tests keep their order.
"""

from __future__ import annotations

import os
import sys
import warnings

import pytest

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

if "numpy" in sys.modules:  # imported by a plugin first: the variables came too late
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        warnings.warn("numpy was imported before conftest.py: BLAS keeps its thread count "
                      "(install threadpoolctl to limit it)", stacklevel=1)
    else:
        threadpool_limits(1)

# Property tests draw their examples from a seed fixed per test (and keep no example database
# between runs), so that every run of the suite checks the same cases:
# HYPOTHESIS_PROFILE=explore draws new examples on each run.
try:
    from hypothesis import settings as _hypothesis_settings
except ImportError:  # the test extra brings it; a partial install still collects the rest
    pass
else:
    _hypothesis_settings.register_profile("suite", derandomize=True, database=None)
    _hypothesis_settings.register_profile("explore", derandomize=False)
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))


def _long_cpu_s(item: pytest.Item) -> float:
    """The CPU seconds a ``long`` marker states (0 for the unmarked tests)."""
    mark = item.get_closest_marker("long")
    if mark is None:
        return 0.0
    if len(mark.args) != 1 or isinstance(mark.args[0], bool) or \
            not isinstance(mark.args[0], (int, float)) or not mark.args[0] > 0:
        raise pytest.UsageError(f"{item.nodeid}: @pytest.mark.long takes one positive number, "
                                f"the test's CPU seconds, e.g. @pytest.mark.long(10); got "
                                f"{mark.args!r}")
    return float(mark.args[0])


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Run the ``long`` tests first, longest first (a stable sort: the rest keep their order)."""
    items.sort(key=lambda item: -_long_cpu_s(item))
