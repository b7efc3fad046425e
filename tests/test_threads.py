"""``limit_blas_threads`` limits the loaded BLAS at run time, and the env variables of children."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS is loaded too)
from threadpoolctl import threadpool_info, threadpool_limits

from safe_deepc_gym._threads import THREAD_VARIABLES, limit_blas_threads

ROOT = Path(__file__).resolve().parents[1]


def _blas_threads() -> list[int]:
    return [int(p["num_threads"]) for p in threadpool_info() if p["user_api"] == "blas"]


def test_the_loaded_blas_gets_one_thread_and_gets_its_count_back_after_the_block() -> None:
    assert _blas_threads(), "no BLAS found by threadpoolctl: nothing to check"
    with threadpool_limits(limits=2):  # what a session without conftest's variables may have
        # (a single-threaded build, e.g. the OpenBLAS bundled with SCS once cvxpy is loaded,
        # stays at 1: the counts are compared library by library)
        raised = _blas_threads()
        assert 2 in raised, raised
        before = {v: os.environ.get(v) for v in THREAD_VARIABLES}
        with limit_blas_threads(1):
            assert set(_blas_threads()) == {1}
            assert all(os.environ[v] == "1" for v in THREAD_VARIABLES)
        assert _blas_threads() == raised
        assert {v: os.environ.get(v) for v in THREAD_VARIABLES} == before


def test_a_statement_call_holds_until_restore_which_is_idempotent() -> None:
    with threadpool_limits(limits=2):
        raised = _blas_threads()
        assert 2 in raised, raised
        limit = limit_blas_threads(1)
        try:
            np.linalg.svd(np.ones((50, 40)))  # the limit holds across BLAS calls
            assert set(_blas_threads()) == {1}
        finally:
            limit.restore()
        limit.restore()
        assert _blas_threads() == raised


def test_a_fresh_process_with_numpy_loaded_first_is_limited_and_its_children_inherit_it() -> None:
    code = (
        "import json, os, subprocess, sys\n"
        "import numpy, scipy.linalg\n"
        "from threadpoolctl import threadpool_info\n"
        "from safe_deepc_gym._threads import limit_blas_threads\n"
        "before = [p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas']\n"
        "limit_blas_threads(1)\n"
        "after = [p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas']\n"
        "child = subprocess.run([sys.executable, '-c', 'import os; print(os.environ["
        "\"OPENBLAS_NUM_THREADS\"])'], capture_output=True, text=True, check=True).stdout\n"
        "print(json.dumps({'before': before, 'after': after, 'child': child.strip()}))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    env["PYTHONPATH"] = str(ROOT)  # the BLAS starts with a thread per core
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=120)
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(rec["before"]) >= 1 and max(rec["before"]) >= 1  # numpy's and scipy's OpenBLAS
    assert set(rec["after"]) == {1}
    assert rec["child"] == "1"


@pytest.mark.parametrize("n", [0, -2, 1.5, True, "1"])
def test_a_bad_thread_count_is_refused(n: object) -> None:
    with pytest.raises(ValueError, match=r"whole number of threads >= 1, got .*pass e\.g\. n=1"):
        limit_blas_threads(n)  # type: ignore[arg-type]


def test_numpy_integers_are_taken() -> None:
    with limit_blas_threads(np.int64(1)):
        assert set(_blas_threads()) == {1}
        assert os.environ["OMP_NUM_THREADS"] == "1"
