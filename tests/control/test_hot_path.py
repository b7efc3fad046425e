"""The tracker's step: DAQP by default, a per-step time budget, the cheap record by default."""

import warnings

import numpy as np
import pytest
from tracker_cases import L1, point_data, three_boxes

from safe_deepc_gym.control import DeePCTracker, TrackerConfigError
from safe_deepc_gym.control.certify import certify_solution
from safe_deepc_gym.control.qp import DaqpDenseQP, PersistentDenseQP


def _tracker(**kw):
    return DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, n_x=2, **kw)


def _episode(tr, steps):
    """Closed loop of the point robot; every position must stay in a safe set."""
    plan, y, us = three_boxes(), np.zeros(2), []
    for _ in range(steps):
        a, _ = tr.predict(None, output=y)
        assert L1.contains(a, 1e-6), a
        us.append(a)
        y = y + 0.1 * a
        assert any(s.contains(y, 1e-6) for s in plan.sets), y
    return y, np.array(us)


def test_daqp_is_the_default_and_proxsuite_selectable_by_name():
    assert isinstance(_tracker().qp, DaqpDenseQP)
    tr = _tracker(solver="proxsuite")
    assert isinstance(tr.qp, PersistentDenseQP) and tr.solver == "proxsuite"
    y = np.array([0.05, 0.02])  # the same problem, two solvers (Q, R: a unique minimiser)
    u_d = _tracker(Q=1.0, R=0.1)(y)
    u_p = _tracker(Q=1.0, R=0.1, solver="proxsuite")(y)
    np.testing.assert_allclose(u_d, u_p, atol=1e-5)


def test_tiny_time_budget_is_a_counted_fallback_and_the_episode_continues():
    # DAQP checks its time limit between outer iterations: the iteration limit stops the
    # solve in the inner loop; either stop is over budget
    tr = _tracker(time_budget_s=1e-9, solver_options={"iter_limit": 3})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        y, _ = _episode(tr, 150)
    st = tr.stats
    over = [d for d in tr.diagnostics if d.status in ("max_iter", "time_limit")]
    assert st["over_budget"] == len(over) > 0
    assert all(d.fallback in ("shifted", "stop") for d in over)
    assert st["fallback_shifted"] + st["fallback_stop"] == st["over_budget"]
    assert tr.qp.n_over_budget == st["over_budget"] and tr.qp.n_fallbacks == 0  # no ProxQP
    assert st["solved"] > 0 and three_boxes().sets[-1].contains(y)  # still reaches the target


def test_spent_budget_skips_the_proxqp_fallback(monkeypatch):
    tr = _tracker(time_budget_s=1e-9)
    _episode(tr, 3)
    monkeypatch.setattr(tr.qp, "_backend_solve", lambda: None)  # an answer that fails
    sol = tr.qp.solve()
    assert sol.status == "time_limit" and sol.x is None and sol.extras["over_budget"]
    assert tr.qp.n_fallbacks == 0 and tr.qp.n_over_budget == 1
    free = _tracker()  # no budget: ProxQP answers
    _episode(free, 3)
    monkeypatch.setattr(free.qp, "_backend_solve", lambda: None)
    assert free.qp.solve().found and free.qp.n_fallbacks == 1


@pytest.mark.parametrize("kw,match", [
    (dict(time_budget_s=0.0), "positive number of seconds"),
    (dict(time_budget_s=float("nan")), "positive number of seconds"),
    (dict(time_budget_s="1ms"), "positive number of seconds"),
    (dict(time_budget_s=1e-3, solver="proxsuite"), "needs solver='daqp'"),
])
def test_time_budget_bad_values(kw, match):
    with pytest.raises(TrackerConfigError, match=match):
        _tracker(**kw)


def test_cheap_record_equals_the_full_one():
    cheap, full = _tracker(), _tracker(detailed_diagnostics=True)
    _, u_c = _episode(cheap, 40)
    _, u_f = _episode(full, 40)
    np.testing.assert_array_equal(u_c, u_f)
    for dc, df in zip(cheap.diagnostics, full.diagnostics, strict=True):
        assert df._betas is not None and dc._betas is None  # formed at the step / on demand
        np.testing.assert_array_equal(dc.predicted_outputs, df.predicted_outputs)
        np.testing.assert_array_equal(dc.betas, df.betas)
        np.testing.assert_array_equal(dc.predicted_inputs, df.predicted_inputs)
        assert dc.as_dict().keys() == df.as_dict().keys() and "betas" in repr(dc)
    d = cheap.last_diagnostics
    assert d is not None and np.all(np.diff(d.betas) <= 1e-9) and d.betas[0] <= 1


def test_lazy_predictions_match_certify_solution():
    tr = _tracker()
    _episode(tr, 10)
    y = tr.history.y[-1] + 0.01
    tr.predict(None, output=y)
    th, d = tr.current_theta(), tr.last_diagnostics  # the step's initial trajectory
    x = d._lazy[2]  # the solver's vector of the step
    cert = certify_solution(x, th, tr.aff, tr._per_set[d.active_set], tr.setup.Fu,
                            tr.setup.fu, y[tr._pos], tr.primal_tol)
    assert cert.ok
    np.testing.assert_allclose(d.predicted_inputs, cert.inputs, atol=1e-9)
    np.testing.assert_allclose(d.predicted_outputs, cert.outputs, atol=1e-9)
    np.testing.assert_allclose(d.betas, cert.betas, atol=1e-9)


def test_opt_ini_residual_formed_when_read_equals_the_full_record():
    cheap = _tracker(robust=False, Q=1.0, R=0.1)
    full = _tracker(robust=False, Q=1.0, R=0.1, detailed_diagnostics=True)
    _, u_c = _episode(cheap, 30)
    _, u_f = _episode(full, 30)
    np.testing.assert_array_equal(u_c, u_f)
    for dc, df in zip(cheap.diagnostics, full.diagnostics, strict=True):
        assert df._ini_source is None and dc._ini_source is not None  # at the step / on read
        assert dc.ini_residual == df.ini_residual and dc._ini_source is None
    d = cheap.last_diagnostics
    d.ini_residual = 0.5  # an assigned value replaces the lazy one
    assert d.ini_residual == 0.5


def test_copied_qp_assembly_and_certifier_fill_their_own_vectors():
    import copy

    tr = _tracker(Q=1.0, R=0.1)
    _episode(tr, 15)
    core, cert = tr.contraction, tr._certifier
    twin, twin_cert = copy.deepcopy(core), copy.deepcopy(cert)  # no stored views
    theta, rows = tr.current_theta(), tr._per_set[1]
    core.fill(rows, theta, core.g, core.u)
    twin.fill(rows, theta, twin.g, twin.u)
    g, u = core.g.copy(), core.u.copy()
    core.fill(rows, theta, g, u)  # the general path (other arrays): the same values
    for a, b in ((twin.g, core.g), (twin.u, core.u), (g, core.g), (u, core.u)):
        np.testing.assert_array_equal(a, b)
    x = tr.qp.solve().x
    assert cert.inputs_ok(1, x, theta)[0] == twin_cert.inputs_ok(1, x, theta)[0]
    np.testing.assert_array_equal(cert.inputs_ok(1, x, theta)[2],
                                  twin_cert.inputs_ok(1, x, theta, finite=True)[2])


def test_set_rows_are_validated_once_and_other_matrices_every_time():
    tr = _tracker()
    qp = tr.qp
    rows = [ps.C for ps in tr._per_set]
    assert all(qp._known_C.get(id(C)) is C for C in rows)  # checked at construction
    bad = rows[0].copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        qp.update(C=bad)  # not one of the checked matrices
    with pytest.raises(ValueError, match="non-finite"):
        qp.prevalidate_C([bad])
    qp.update(C=rows[1])
    assert qp.C is rows[1]


def test_a_kkt_certified_solve_is_marked():
    tr = _tracker()
    tr(np.array([0.05, 0.02]))
    sol = tr.qp.solve()
    assert sol.found and sol.kkt_certified and tr.stats["solved"] == 1


@pytest.mark.parametrize("n", [1, 2, 12, 16, 17, 40])  # a Python sum up to 16 entries, a dot above
def test_all_finite_is_the_exact_test(n):
    from safe_deepc_gym.control.diagnostics import all_finite

    rng = np.random.default_rng(n)
    for bad in (None, np.nan, np.inf, -np.inf, 1e308):  # 1e308: the sum overflows, entries finite
        a = rng.standard_normal(n)
        if bad is not None:
            a[rng.integers(n)] = bad
            if bad == 1e308:
                a[:] = 1e308
        with np.errstate(over="ignore"):  # the dot of 1e308s overflows (then the exact test)
            assert all_finite(a) == bool(np.all(np.isfinite(a)))


def test_read_output_takes_a_float64_output_as_is_and_converts_the_rest():
    from safe_deepc_gym.control.diagnostics import read_output

    y = np.array([0.5, -1.0])
    assert read_output(None, y, None, None, 2) is y  # the memory asarray(y).ravel() views
    for other in ([0.5, -1.0], np.array([[0.5, -1.0]]), np.array([1, 2]),
                  np.array([0.5, 9.0, -1.0])[::2], np.array([0.5, -1.0], dtype=">f8")):
        out = read_output(None, other, None, None, 2)
        assert out.dtype == np.float64 and out.shape == (2,)
        np.testing.assert_array_equal(out, np.asarray(other, dtype=np.float64).ravel())
    with pytest.raises(TrackerConfigError, match="must have 2 entries"):
        read_output(None, np.zeros(3), None, None, 2)
