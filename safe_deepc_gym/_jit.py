"""Compiled loops: numba's ``njit`` on a plain Python function, the function itself without it.

A per-step check or a box grower walks a few dozen floats; in Python each element costs an
interpreter step and each numpy call a microsecond of dispatch, so the small loops of the hot
path are written once as plain Python (loops over floats and 1-D/2-D float arrays, no objects)
and compiled by numba when it is installed. The compiled function does the same IEEE
operations in the same order as the Python one (no ``fastmath``: no reassociation, no
contraction into fused multiply-adds), so its floats are the same bits; ``error_model="numpy"``
only drops the Python-style zero-division checks the kernels guard themselves.

Compiled functions are cached on disk (``cache=True``, next to the module): the first call in a
fresh install compiles (about a second per kernel), later processes load the cache. Set the
environment variable ``SAFE_DEEPC_GYM_JIT=0`` (before the import) to run the Python
functions instead (slower, the same results), e.g. to step through a kernel in a debugger.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

from ._typing import F64, FloatArray

__all__ = ["jit", "jit_enabled", "plain", "sort_head"]

_F = TypeVar("_F", bound=Callable[..., Any])


def jit_enabled() -> bool:
    """Whether :func:`jit` compiles (numba importable and ``SAFE_DEEPC_GYM_JIT`` not ``0``)."""
    if os.environ.get("SAFE_DEEPC_GYM_JIT", "1").strip() == "0":
        return False
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    return True


def jit(fn: _F) -> _F:
    """``fn`` compiled by ``numba.njit`` (cached, no fastmath), or ``fn`` itself without numba.

    The compiled function keeps the Python one as ``py_func`` (the tests compare the two).
    """
    if not jit_enabled():
        return fn
    import numba

    return cast(_F, numba.njit(cache=True, error_model="numpy", nogil=True)(fn))


def plain(a: ArrayLike) -> FloatArray:
    """``a`` as the kernels take it: a float64, C-ordered, writable array (else a copy).

    A compiled function is specialised per argument type, and a read-only or strided array is
    another type: passed from outside (a frozen action, a view), it would compile a new
    specialisation at its first call, seconds in the middle of an episode.
    """
    if type(a) is np.ndarray and a.dtype is F64:
        f = a.flags
        if f.c_contiguous and f.writeable:
            return a
    return np.array(a, dtype=np.float64, order="C")


@jit
def sort_head(a: FloatArray, n: int) -> None:
    """Sort ``a[:n]`` ascending in place (insertion sort: the kernels' handful of breakpoints).

    Equal floats are the same values, so the order is that of any sort (``list.sort``,
    ``np.sort``) up to the sign of a zero.
    """
    for i in range(1, n):
        v = a[i]
        j = i
        while j > 0 and a[j - 1] > v:
            a[j] = a[j - 1]
            j -= 1
        a[j] = v
