"""DeePCTracker: reduced QP vs the direct form and model-based MPC, closed loops, fallback."""

import logging
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from oracles import direct_qp
from tracker_cases import DT, L1, point_data, simulate, three_boxes

from safe_deepc_gym.control import (
    BehavioralModel,
    DeePCTracker,
    QPSolution,
    QpsolversQP,
    TrackerConfigError,
)
from safe_deepc_gym.control.qp import INF
from safe_deepc_gym.data import (
    DataLengthError,
    ExcitationError,
    IOData,
    LagError,
    excitation_signal,
)
from safe_deepc_gym.geometry import Polytope


# --------------------------------------------------------------------------- behaviour
def test_reduced_size_independent_of_T():
    sizes = []
    for T in (200, 2000):
        tr = DeePCTracker(point_data(T), three_boxes(), T_ini=3, N=8, input_set=L1, Q=1.0,
                          R=0.1, n_x=2)
        sizes.append((tr.aff.n_omega, tr.n_var, tr.n_con))
    assert sizes[0] == sizes[1]
    assert sizes[0][0] <= (2 + 2) * 8


def _run_to(tr, x, steps):
    for _ in range(steps):
        u, _ = tr.predict(None, output=x)
        x = x + DT * u
    return x


def _direct_first_input(tr, solver="osqp"):
    qp, first = direct_qp(tr)
    qp.solver_name = solver
    if solver == "osqp":
        qp.options = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polishing": True,
                      "eps_prim_inf": 1e-12}
    sol = qp.solve()
    assert sol.x is not None
    return first(sol.x)[0]


@pytest.mark.parametrize("robust", [False, True])
def test_reduced_equals_direct_first_input(robust):
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, robust=robust, input_set=L1,
                      Q=1.0, R=0.1, lambda_g=1e-3 if robust else 0.0, n_x=2,
                      solver_options={"eps_abs": 1e-9})
    x = _run_to(tr, np.zeros(2), 6)
    u, _ = tr.predict(None, output=x)
    for solver in ("osqp", "highs"):
        np.testing.assert_allclose(_direct_first_input(tr, solver), u, atol=2e-5)


def test_qpsolvers_slow_path_agrees():
    kw = dict(T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1, n_x=2, lambda_g=1e-3)
    a = DeePCTracker(point_data(), three_boxes(), solver_options={"eps_abs": 1e-9}, **kw)
    b = DeePCTracker(point_data(), three_boxes(), solver="clarabel",
                     solver_options={"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11,
                                     "tol_feas": 1e-11}, **kw)
    x = np.zeros(2)
    for _ in range(5):
        ua, _ = a.predict(None, output=x)
        ub, _ = b.predict(None, output=x)
        np.testing.assert_allclose(ua, ub, atol=1e-5)
        x = x + DT * ua


# ------------------------------------------------------------- model-based MPC check
def mpc_first_input(A, B, C, x0, tr, set_index):
    """Model-based MPC QP with the tracker's cost and constraints (full beta chain)."""
    N, nu = tr.N, tr.n_u
    F, h = tr.setup.sets[set_index]
    yr = tr.references[set_index]
    nx = A.shape[0]
    # y_{k} = C A^k x0 + sum C A^{k-1-j} B u_j, k = 1..N
    Phi = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(1, N + 1)])
    Gam = np.zeros((N * C.shape[0], N * nu))
    for k in range(1, N + 1):
        for j in range(k):
            Gam[(k - 1) * C.shape[0]:k * C.shape[0], j * nu:(j + 1) * nu] = (
                C @ np.linalg.matrix_power(A, k - 1 - j) @ B)
    n = N * nu + N + 1
    Rb = np.kron(np.eye(N), tr.setup.R)
    Qb = np.kron(np.eye(N), tr.setup.Q)
    H = np.zeros((n, n))
    H[:N * nu, :N * nu] = 2 * (Rb + Gam.T @ Qb @ Gam)
    H[-1, -1] = 2 * tr.beta_reg  # the tracker regularises beta_N only
    g = np.zeros(n)
    g[:N * nu] = 2 * Gam.T @ Qb @ (Phi @ x0 - np.tile(yr, N))
    g[-1] = tr.rho
    Cs, ls, us_ = [], [], []
    Ci = np.zeros((N * 4, n))
    Ci[:, :N * nu] = np.kron(np.eye(N), L1.A)
    Cs.append(Ci), ls.append(np.full(N * 4, -INF)), us_.append(np.tile(L1.b, N))
    nf = F.shape[0]
    d = h - F @ yr
    Cy = np.zeros((N * nf, n))
    Cy[:, :N * nu] = np.kron(np.eye(N), F) @ Gam
    for k in range(N):
        Cy[k * nf:(k + 1) * nf, N * nu + k + 1] = -d
    Cs.append(Cy), ls.append(np.full(N * nf, -INF))
    us_.append(np.tile(F @ yr, N) - np.kron(np.eye(N), F) @ Phi @ x0)
    Cb = np.zeros((N + 1, n))
    Cb[:, N * nu:] = np.eye(N + 1)
    Cs.append(Cb), ls.append(np.zeros(N + 1)), us_.append(np.ones(N + 1))
    Cm = np.zeros((N, n))
    Cm[np.arange(N), N * nu + np.arange(N) + 1] = 1
    Cm[np.arange(N), N * nu + np.arange(N)] = -1
    Cs.append(Cm), ls.append(np.full(N, -INF)), us_.append(np.zeros(N))
    assert nx == x0.size
    qp = QpsolversQP(H, np.vstack(Cs), np.concatenate(ls), np.concatenate(us_), g,
                     solver="osqp", eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True)
    sol = qp.solve()
    return sol.x[:nu]


def test_deepc_matches_model_based_mpc_point_robot():
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=2, N=8, robust=False, input_set=L1,
                      Q=1.0, R=0.1, n_x=2, solver_options={"eps_abs": 1e-9})
    A, B, C = np.eye(2), DT * np.eye(2), np.eye(2)
    x = np.zeros(2)
    for _ in range(25):
        u, _ = tr.predict(None, output=x)
        u_mpc = mpc_first_input(A, B, C, x, tr, tr.active_set)
        np.testing.assert_allclose(u, u_mpc, atol=5e-5)
        x = x + DT * u


def test_deepc_matches_model_based_mpc_double_integrator():
    # double integrator per axis, state (p, v), output p: lag 2
    Ai = np.array([[1, DT], [0, 1]])
    Bi = np.array([[0.5 * DT**2], [DT]])
    A = np.kron(np.eye(2), Ai)
    B = np.kron(np.eye(2), Bi)
    C = np.kron(np.eye(2), np.array([[1.0, 0.0]]))
    D = np.zeros((2, 2))
    us = excitation_signal(L1, 300, "uniform", seed=4)
    ys, _ = simulate(A, B, C, D, us)
    plan = SimpleNamespace(sets=[Polytope.from_bounds([-1, -1], [1, 1]),
                                 Polytope.from_bounds([0.5, 0.5], [0.7, 0.7])],
                           references=np.array([[0.6, 0.6]]))
    tr = DeePCTracker(IOData(us, ys, DT), plan, T_ini=3, N=10, robust=False, input_set=L1,
                      Q=10.0, R=0.1, n_x=4, solver_options={"eps_abs": 1e-9})
    x = np.zeros(4)
    # warm-up history: the system rests at 0 under zero input (the tracker's assumption)
    for _ in range(15):
        y = C @ x
        u, _ = tr.predict(None, output=y)
        u_mpc = mpc_first_input(A, B, C, x, tr, tr.active_set)
        np.testing.assert_allclose(u, u_mpc, atol=1e-4)
        x = A @ x + B @ u


# ------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("robust,noise", [(False, 0.0), (True, 0.0), (True, 5e-4)])
def test_closed_loop_point_robot_reaches_target(robust, noise):
    plan = three_boxes()
    tr = DeePCTracker(point_data(noise=noise), plan, T_ini=3, N=10, robust=robust,
                      input_set=L1, Q=1.0, R=0.1, n_x=2)
    x = np.zeros(2)
    reached = None
    for t in range(150):
        u, _ = tr.predict(None, output=x)
        assert L1.contains(u, 1e-6), u
        x = x + DT * u
        assert any(s.contains(x, 1e-6) for s in plan.sets), (t, x)
        if reached is None and plan.sets[-1].contains(x):
            reached = t
    assert reached is not None
    assert tr.active_set == 2
    assert tr.stats["fallback_stop"] == 0
    d = tr.last_diagnostics
    assert d.betas is not None and np.all(np.diff(d.betas) <= 1e-9) and d.betas[0] <= 1
    assert d.status == "solved" and d.fallback is None


def test_switching_rules():
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1,
                      n_x=2)
    tr.predict(None, output=np.array([0.9, 0.1]))  # in sets 0 and 1 -> highest: 1
    assert tr.active_set == 1
    tr.predict(None, output=np.array([0.5, 0.1]))  # left set 1, back to set 0
    assert tr.active_set == 0
    tr.predict(None, output=np.array([0.95, 0.9]))  # in 0? no; in 1 and 2
    assert tr.active_set == 2
    tr.predict(None, output=np.array([0.95, 0.5]))  # out of the target: highest containing
    assert tr.active_set == 1


def test_output_reading_paths():
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, n_x=2)
    a, s = tr.predict(np.zeros(2), state="S")
    assert s == "S" and a.shape == (2,)
    tr.predict({"output": np.zeros(2)})
    tr.predict(np.ones(7), info={"output": np.zeros(2)})
    with pytest.raises(TrackerConfigError, match="output must have 2"):
        tr.predict(np.ones(1))
    tr.predict(np.r_[0.0, 0.0, 5.0, 5.0])  # SafeDeePC layout: the output leads
    assert np.array_equal(tr.history.y[-1], np.zeros(2))
    tr.predict(np.zeros(2), episode_start=np.array([True]))
    assert tr.t == 1
    tr.observe(np.zeros(2), np.array([0.01, 0.0]))
    tr.predict(None, output=np.array([0.01, 0.0]))


# -------------------------------------------------------------------- bad configs
def test_bad_configurations():
    plan = three_boxes()
    with pytest.raises(DataLengthError, match="T >="):
        DeePCTracker(point_data(T=40), plan, T_ini=3, N=10, input_set=L1, n_x=2)
    const = IOData(np.tile([0.2, 0.1], (200, 1)),
                   np.cumsum(np.tile([0.02, 0.01], (200, 1)), 0))
    with pytest.raises(ExcitationError):
        DeePCTracker(const, plan, T_ini=3, N=10, input_set=L1, n_x=2)
    A = np.array([[0.9, 1, 0], [0, 0.8, 1], [0, 0, 0.7]])
    B = np.array([[0.0], [0.0], [1.0]])
    C = np.array([[1.0, 0, 0]])
    us = np.random.default_rng(2).uniform(-1, 1, (300, 1))
    ys, _ = simulate(A, B, C, np.zeros((1, 1)), us)
    plan1 = SimpleNamespace(sets=[Polytope.from_bounds([-5], [5])], references=np.zeros((0, 1)))
    with pytest.raises(LagError):
        DeePCTracker(IOData(us, ys), plan1, T_ini=1, N=5, n_x=3)
    DeePCTracker(IOData(us, ys), plan1, T_ini=3, N=5, n_x=3)
    with pytest.raises(TrackerConfigError, match="stop_input"):
        DeePCTracker(point_data(), plan, T_ini=3, N=8, input_set=L1, stop_input=[2, 0], n_x=2)
    bad_ref = SimpleNamespace(sets=plan.sets, references=np.array([[5.0, 5.0], [0.95, 0.9]]))
    with pytest.raises(TrackerConfigError, match="not in that set"):
        DeePCTracker(point_data(), bad_ref, T_ini=3, N=8, input_set=L1, n_x=2)
    with pytest.raises(TrackerConfigError, match="references has"):
        DeePCTracker(point_data(), SimpleNamespace(sets=plan.sets, references=np.zeros((1, 2))),
                     T_ini=3, N=8, input_set=L1, n_x=2)


def test_diagnostics_keep_the_most_recent_records():
    # a long run's memory stays bounded: at most max_diagnostics + a tenth records, the newest
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=4, input_set=L1, n_x=2,
                      max_diagnostics=20)
    x = np.array([0.1, 0.1])
    seen = []
    for _ in range(45):
        x = _run_to(tr, x, 1)
        seen.append(tr.last_diagnostics)
        assert len(tr.diagnostics) <= 22
    assert tr.diagnostics == seen[-len(tr.diagnostics):] and len(tr.diagnostics) >= 20
    assert [d.t for d in tr.diagnostics] == list(range(45 - len(tr.diagnostics), 45))
    every = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=4, input_set=L1, n_x=2,
                         max_diagnostics=None)
    _run_to(every, np.array([0.1, 0.1]), 45)
    assert len(every.diagnostics) == 45
    with pytest.raises(TrackerConfigError, match="max_diagnostics"):
        DeePCTracker(point_data(), three_boxes(), T_ini=3, N=4, input_set=L1, n_x=2,
                     max_diagnostics=0)


# ----------------------------------------------------------------- fallback
def test_solver_failure_uses_counted_fallback(monkeypatch, caplog):
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=4, input_set=L1, Q=1.0, R=0.1,
                      n_x=2, stop_input=[0.0, 0.0])
    x = _run_to(tr, np.zeros(2), 3)
    plan_u = tr.last_diagnostics.predicted_inputs.copy()
    monkeypatch.setattr(tr.qp, "solve", lambda: QPSolution(None, status="max_iter"))
    acts = []
    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        for _ in range(5):
            u, _ = tr.predict(None, output=x)
            acts.append(u)
            x = x + DT * u
    assert caplog.text.count("fallback") == 1  # once per episode
    np.testing.assert_allclose(acts[0], plan_u[1])
    np.testing.assert_allclose(acts[2], plan_u[3])
    np.testing.assert_allclose(acts[3], [0, 0])
    assert tr.stats["fallback_shifted"] == 3 and tr.stats["fallback_stop"] == 2
    assert [d.fallback for d in tr.diagnostics[-5:]] == ["shifted"] * 3 + ["stop"] * 2


def test_infeasible_problem_falls_back_not_crash():
    # robot far outside every set: predictions cannot enter the set within the horizon
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=3, robust=False, input_set=L1,
                      n_x=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        u, _ = tr.predict(None, output=np.array([5.0, 5.0]))
    assert tr.last_diagnostics.outside_set
    assert tr.last_diagnostics.fallback == "stop"
    np.testing.assert_allclose(u, 0)


def test_online_refresh_runs():
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1,
                      n_x=2, refresh_every=30)
    cols = tr.model.n_cols
    _run_to(tr, np.zeros(2), 61)
    assert tr.model.n_cols > cols and tr.model.data.n_experiments == 2
    assert tr.data.n_experiments == 1  # the offline data are kept


# ------------------------------------------------- pure objective, tightening
def _mecanum_like_data(noise=0.0, seed=0):
    # velocity-commanded base with a first-order lag (n_x = 4), closed-loop-free excitation
    a = 0.6
    A = np.block([[np.eye(2), DT * np.eye(2)], [np.zeros((2, 2)), a * np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), (1 - a) * np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    us = excitation_signal(L1, 200, "uniform", seed=seed)
    ys, _ = simulate(A, B, C, np.zeros((2, 2)), us)
    if noise:
        ys = ys + noise * np.random.default_rng(seed + 1).standard_normal(ys.shape)
    return IOData(us, ys, DT), (A, B, C)


@pytest.mark.parametrize("robust", [False, True])
def test_noise_free_pure_objective_solves_without_fallback(robust):
    """Pure (11)/(12) objective (beta_N only + regularisers) on exact-rank data: no fallback."""
    data, (A, B, C) = _mecanum_like_data()
    plan = SimpleNamespace(sets=[Polytope.from_bounds([-0.2, -0.2], [1.5, 0.4]),
                                 Polytope.from_bounds([1.2, -0.2], [1.6, 1.2]),
                                 Polytope.from_bounds([1.38, 1.0], [1.42, 1.04])],
                           references=np.array([[1.4, 0.2], [1.4, 1.02]]))
    tr = DeePCTracker(data, plan, T_ini=20, N=10, robust=robust, input_set=L1, n_x=4,
                      lambda_g=1e-3 if robust else 0.0, lambda_sigma=1e4)
    x = np.zeros(4)
    for _ in range(60):
        u, _ = tr.predict(None, output=C @ x)
        assert L1.contains(u, 1e-6)
        x = A @ x + B @ u
    assert tr.stats["fallback_shifted"] == 0 and tr.stats["fallback_stop"] == 0
    assert tr.stats["solved"] == 60
    # the pure objective does not pull toward y_r: a stall may be reported (not a fallback)
    assert all(d.status in ("solved", "stalled") for d in tr.diagnostics)


def test_output_margin_tightens_sets_but_not_target():
    plan = three_boxes()
    tr0 = DeePCTracker(point_data(), plan, T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1, n_x=2)
    tr = DeePCTracker(point_data(), plan, T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1, n_x=2,
                      output_margin=0.03)
    assert np.all(tr.margins[:-1] > 0) and tr.margins[-1] == 0.0
    assert np.all(tr.margins[:-1] <= 0.03 + 1e-12)
    for i in range(len(plan.sets) - 1):
        F, h = tr.switcher.sets[i]
        F0, h0 = tr0.switcher.sets[i]
        w = tr.facet_weights[i]
        np.testing.assert_allclose(h, h0 - tr.margins[i] * w * np.linalg.norm(F0, axis=1))
        # the moved reference lies deep in both tightened sets
        Fn, hn = tr.switcher.sets[i + 1]
        assert np.all(F @ tr.references[i] <= h + 1e-9)
        assert np.all(Fn @ tr.references[i] <= hn + 1e-9)
    F, h = tr.switcher.sets[-1]
    np.testing.assert_allclose(h, plan.sets[-1].b)
    # set 0's facet x <= 1 opens into set 1 (covered: not tightened); its other facets are
    np.testing.assert_array_equal(tr.facet_weights[0], (plan.sets[0].A[:, 0] <= 0.5) * 1.0)
    # a thin set is not emptied: the margin is capped by its Chebyshev radius
    thin = SimpleNamespace(sets=[Polytope.from_bounds([0, 0], [1.0, 0.02]),
                                 Polytope.from_bounds([0.9, 0.0], [1.0, 0.5])],
                           references=np.array([[0.95, 0.01]]))
    tr2 = DeePCTracker(point_data(), thin, T_ini=3, N=8, input_set=L1, n_x=2, output_margin=0.5)
    assert 0 < tr2.margins[0] <= 0.45 * 0.01 + 1e-12
    with pytest.raises(TrackerConfigError, match="output_margin"):
        DeePCTracker(point_data(), plan, T_ini=3, N=8, input_set=L1, n_x=2, output_margin=-1)


def test_tightened_closed_loop_keeps_margin_with_noise():
    plan = three_boxes()
    tr = DeePCTracker(point_data(noise=5e-4), plan, T_ini=3, N=10, robust=True, input_set=L1,
                      Q=1.0, R=0.1, n_x=2, output_margin=0.02)
    x = np.zeros(2)
    reached = False
    for _ in range(150):
        u, _ = tr.predict(None, output=x)
        x = x + DT * u
        assert any(s.contains(x, 1e-6) for s in plan.sets)
        reached = reached or plan.sets[-1].contains(x)
    assert reached
    assert tr.stats["fallback_stop"] == 0


@pytest.mark.parametrize("predictor", ["deepc", "least_squares"])
def test_relative_outputs_and_least_squares_predictor(predictor):
    """Translation-invariant re-centring and the least-squares predictor are exact on LTI data."""
    data, (A, B, C) = _mecanum_like_data()
    model = BehavioralModel(data, 5, 6, n_x=4, relative_outputs=(0, 1))
    rng = np.random.default_rng(3)
    x0 = np.r_[rng.uniform(5, 9, 2), rng.standard_normal(2)]  # far from the data
    u_all = rng.uniform(-0.4, 0.4, (12, 2))
    ys, _ = simulate(A, B, C, np.zeros((2, 2)), u_all, x0)
    u_ini, y_ini, u_f, y_true = u_all[:5], ys[1:6], u_all[5:11], ys[6:12]
    np.testing.assert_allclose(model.predict_outputs(u_ini, y_ini, u_f), y_true, atol=1e-7)
    aff = model.parametrize(robust=False, lambda_g=0.0, predictor=predictor)
    th = aff.theta(u_ini, y_ini)
    om = np.linalg.lstsq(aff.Au_omega, u_f.ravel() - aff.Au_theta @ th, rcond=None)[0]
    u_pred, y_pred = aff.predict(th, om)
    np.testing.assert_allclose(u_pred, u_f, atol=1e-8)
    np.testing.assert_allclose(y_pred, y_true, atol=1e-6)


def test_relative_outputs_reduced_equals_direct():
    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, robust=True, input_set=L1,
                      Q=1.0, R=0.1, lambda_g=1e-3, n_x=2, relative_outputs=True,
                      solver_options={"eps_abs": 1e-9})
    x = _run_to(tr, np.zeros(2), 6)
    u, _ = tr.predict(None, output=x)
    np.testing.assert_allclose(_direct_first_input(tr, "osqp"), u, atol=2e-5)


def test_tracker_active_set_solver_agrees_with_proxsuite():
    kw = dict(T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1, n_x=2, lambda_g=1e-3)
    a = DeePCTracker(point_data(), three_boxes(), solver_options={"eps_abs": 1e-9}, **kw)
    b = DeePCTracker(point_data(), three_boxes(), solver="active_set", **kw)
    x = np.zeros(2)
    for t in range(30):
        ua, _ = a.predict(None, output=x)
        ub, _ = b.predict(None, output=x)
        # ProxQP stops at eps_abs on the residuals (first inputs within ~1e-5); the active set
        # is exact up to its KKT tolerance: compare it with the high-accuracy direct form
        np.testing.assert_allclose(ua, ub, atol=5e-5)
        if t % 5 == 0:
            np.testing.assert_allclose(_direct_first_input(b, "osqp"), ub, atol=5e-6)
        x = x + DT * ua
    assert b.stats["fallback_stop"] == 0 and b.qp.n_fallbacks == 0
