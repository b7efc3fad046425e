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
"""

from __future__ import annotations

import os
import sys
import warnings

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
