"""The compiled loops (``safe_deepc_gym._jit``): the same results as their Python functions."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from safe_deepc_gym._jit import jit, jit_enabled
from safe_deepc_gym.control.qp import INF, DaqpDenseQP
from safe_deepc_gym.control.qp.kkt import kkt_verdict


def test_jit_compiles_and_keeps_the_python_function():
    assert jit_enabled()  # numba is a dependency

    def f(a: np.ndarray) -> float:
        s = 0.0
        for i in range(a.shape[0]):
            s += a[i] * a[i]
        return s

    c = jit(f)
    assert c is not f and c.py_func is f
    a = np.random.default_rng(0).standard_normal(7)
    assert c(a) == f(a)


def test_jit_switched_off_by_the_environment_runs_python():
    code = ("from safe_deepc_gym._jit import jit, jit_enabled\n"
            "def f(x):\n    return x\n"
            "assert not jit_enabled() and jit(f) is f\n")
    env = {**os.environ, "SAFE_DEEPC_GYM_JIT": "0"}
    subprocess.run([sys.executable, "-c", code], env=env, check=True)


@pytest.mark.parametrize("nan_l", [False, True])
def test_kkt_kernel_is_its_python_function(nan_l):
    rng = np.random.default_rng(5)
    n, m = 6, 20
    M = rng.standard_normal((n, n))
    qp = DaqpDenseQP(M @ M.T + np.eye(n), rng.standard_normal((m, n)),
                     np.where(rng.random(m) < 0.3, -0.4, -INF), np.full(m, 0.4),
                     3.0 * rng.standard_normal(n))
    s = qp.solve()
    lower, ktt = qp._kkt_data()
    lo = qp.l.copy()
    if nan_l:  # the kernel's own NaN-in-l path (the QP data refuses one)
        lo[3] = np.nan
    verdicts = set()
    for k in range(150):
        x = s.x + 1e-7 * 10.0 ** rng.uniform(-3, 3) * rng.standard_normal(n) * (k % 4 > 0)
        z = s.z + 1e-7 * 10.0 ** rng.uniform(-3, 3) * rng.standard_normal(m) * (k % 2)
        if k % 17 == 0:
            (x if k % 2 else z)[k % n] = np.nan
        args = (qp.C.dot(x), qp.u, lo, lower, nan_l, ktt, x, z, qp.g, 1e-7, 1e-7,
                qp._sum_margin, bool(k % 3))
        got, want = kkt_verdict(*args), kkt_verdict.py_func(*args)
        assert (bool(got[0]), float(got[1])) == (bool(want[0]), float(want[1]))
        verdicts.add(bool(got[0]))
    assert verdicts == {True, False}


def test_plan_rows_in_csr_are_the_dense_test():
    from safe_deepc_gym.control.filter_certificate import _rows_within

    rng = np.random.default_rng(2)
    rows, cols = 40, 25
    Q = np.zeros((rows, cols))
    for i in range(rows):  # one or two nonzeros per row, as the plan check's rows
        Q[i, rng.choice(cols, size=1 + i % 2, replace=False)] = rng.standard_normal(1 + i % 2)
    nz = Q != 0.0
    ptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))]).astype(np.intp)
    col, val = np.nonzero(nz)[1].astype(np.intp), Q[nz]
    seen = set()
    for k in range(300):
        w = rng.standard_normal(cols)
        r = Q @ w
        r[k % rows] += 1e-6 * rng.uniform(-2.0, 0.0)  # one row around the tolerance
        if k % 25 == 0:
            w[k % cols] = (np.nan, np.inf, -np.inf)[k % 3]
        with np.errstate(invalid="ignore"):
            dense = Q @ w - r
        want = bool(dense.max() <= 1e-6) and bool(np.all(np.isfinite(w)))
        got = _rows_within(ptr, col, val, w, r, 1e-6)
        assert got == want == _rows_within.py_func(ptr, col, val, w, r, 1e-6)
        seen.add(got)
    assert seen == {True, False}


def test_frozen_or_strided_inputs_compile_nothing_new():
    # a read-only array (a frozen action) or a strided view is another numba type: taken as a
    # copy instead of a new specialisation compiled in the middle of an episode
    from safe_deepc_gym.control.qp.kkt import kkt_verdict as kkt
    from safe_deepc_gym.planning.shapes import BoxSetGrower
    from safe_deepc_gym.planning.shapes.box_kernels import first_unsafe, grow_rows
    from safe_deepc_gym.scenes import get_scene

    g = BoxSetGrower(get_scene("mecanum_lab"), 0.01)
    p, u = np.array([0.3, 0.3]), np.array([0.1, 0.0, 0.0])
    qp = DaqpDenseQP(np.eye(3), np.eye(3), np.full(3, -1.0), np.full(3, 1.0), np.ones(3))
    want = (g.grow_rows(None, 0, p, u)[1], g.is_safe(p, p), qp.solve().x)
    kernels = (kkt, grow_rows, first_unsafe)
    before = [len(f.signatures) for f in kernels]
    frozen_p, frozen_u, lin = p.copy(), u.copy(), np.ones(3)
    for a in (frozen_p, frozen_u, lin):
        a.flags.writeable = False
    strided = np.array([0.1, 9.0, 0.0, 9.0, 0.0])[::2]
    qp.update(g=lin)
    got = (g.grow_rows(None, 0, frozen_p, frozen_u)[1], g.is_safe(frozen_p, frozen_p),
           qp.solve().x)
    np.testing.assert_array_equal(g.grow_rows(None, 0, p, strided)[1], want[0])
    assert [len(f.signatures) for f in kernels] == before
    np.testing.assert_array_equal(got[0], want[0])
    assert got[1] == want[1]
    np.testing.assert_array_equal(got[2], want[2])
    data = [np.eye(3), np.eye(3), np.full(3, -1.0), np.full(3, 1.0), np.ones(3)]
    for a in data:
        a.flags.writeable = False  # a frozen problem's data is taken too
    np.testing.assert_array_equal(DaqpDenseQP(*data).solve().x, want[2])
