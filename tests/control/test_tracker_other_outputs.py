"""DeePCTracker options ``Q_other`` (weights on non-position outputs) and ``lookahead``."""

import logging
from types import SimpleNamespace

import numpy as np
import pytest
from oracles import direct_qp

from safe_deepc_gym.control import DeePCTracker, TrackerConfigError
from safe_deepc_gym.control.qp import INF, QpsolversQP
from safe_deepc_gym.data import IOData, excitation_signal
from safe_deepc_gym.geometry import Polytope

DT = 0.1
BOX = Polytope.from_bounds([-1.0, -1.0], [1.0, 1.0])  # input set (accelerations)


def double_integrator():
    """Two axes ``(p, v)``; the output is the full state ``(p_x, p_y, v_x, v_y)``."""
    Ai = np.array([[1.0, DT], [0.0, 1.0]])
    Bi = np.array([[0.5 * DT**2], [DT]])
    A = np.zeros((4, 4))
    B = np.zeros((4, 2))
    for ax in range(2):
        idx = np.ix_([ax, 2 + ax], [ax, 2 + ax])
        A[idx] = Ai
        B[[ax, 2 + ax], ax] = Bi[:, 0]
    return A, B, np.eye(4)


def data(seed=3, T=200):
    A, B, C = double_integrator()
    us = excitation_signal(BOX, T, "uniform", seed=seed)
    x = np.zeros(4)
    ys = []
    for u in us:
        ys.append(C @ x)
        x = A @ x + B @ u
    return IOData(us, np.array(ys), DT)


def plan():
    return SimpleNamespace(sets=[Polytope.from_bounds([-0.5, -0.5], [3.0, 0.5]),
                                 Polytope.from_bounds([2.8, 0.2], [2.9, 0.3])],
                           references=np.array([[2.85, 0.25]]))


def tracker(**kw):
    base = dict(T_ini=3, N=10, robust=False, input_set=BOX, Q=10.0, R=0.1, n_x=4,
                output_indices=(0, 1), solver_options={"eps_abs": 1e-10})
    base.update(kw)
    return DeePCTracker(data(), plan(), **base)


def mpc_first_input(A, B, x0, tr):
    """Model-based MPC with the tracker's cost (incl. Q_other, lookahead) and constraints."""
    N, nu, ny = tr.N, tr.n_u, 4
    j = tr.active_set
    F, h = tr.tightened.qp_sets[j]
    yr = tr.qp_references[j]
    yq = tr.q_reference(j, x0[:2])
    Phi = np.vstack([np.linalg.matrix_power(A, k) for k in range(1, N + 1)])
    Gam = np.zeros((N * ny, N * nu))
    for k in range(1, N + 1):
        for i in range(k):
            Gam[(k - 1) * ny:k * ny, i * nu:(i + 1) * nu] = np.linalg.matrix_power(A, k - 1 - i) @ B
    pos = np.array([k * ny + c for k in range(N) for c in (0, 1)])
    oth = np.array([k * ny + c for k in range(N) for c in tr.other_outputs], dtype=int)
    Gp, Go = Gam[pos], Gam[oth]
    fp, fo = (Phi @ x0)[pos], (Phi @ x0)[oth]
    n = N * nu + 1  # inputs and beta_N
    Qb, Rb = np.kron(np.eye(N), tr.setup.Q), np.kron(np.eye(N), tr.setup.R)
    Qob = np.kron(np.eye(N), tr.setup.Q_other)
    H = np.zeros((n, n))
    H[:-1, :-1] = 2 * (Rb + Gp.T @ Qb @ Gp + Go.T @ Qob @ Go)
    H[-1, -1] = 2 * tr.beta_reg
    g = np.zeros(n)
    g[:-1] = 2 * (Gp.T @ Qb @ (fp - np.tile(yq, N)) - Rb @ np.tile(tr.u_ref, N)
                  + Go.T @ Qob @ (fo - np.tile(tr.y_other_ref, N)))
    g[-1] = tr.rho
    nf = F.shape[0]
    Cu = np.zeros((N * 4, n))
    Cu[:, :-1] = np.kron(np.eye(N), BOX.A)
    Cy = np.zeros((N * nf, n))
    Cy[:, :-1] = np.kron(np.eye(N), F) @ Gp
    rhs = np.tile(h, N) - np.kron(np.eye(N), F) @ fp
    d = h - F @ yr
    Cy[(N - 1) * nf:, -1] = -d  # terminal contraction, intermediate betas eliminated
    rhs[(N - 1) * nf:] = F @ yr - F @ fp[-2:]
    Cb = np.zeros((1, n))
    Cb[0, -1] = 1.0
    C = np.vstack([Cu, Cy, Cb])
    lo = np.r_[np.full(N * 4 + N * nf, -INF), 0.0]
    up = np.r_[np.tile(BOX.b, N), rhs, 1.0]
    qp = QpsolversQP(H, C, lo, up, g, solver="osqp", eps_abs=1e-11, eps_rel=1e-11,
                     max_iter=400000, polishing=True)
    return qp.solve().x[:nu]


@pytest.mark.parametrize("kw", [
    dict(Q_other=[1.0, 2.0]),
    dict(Q_other=1.5, lookahead=0.4),
    dict(Q_other=np.diag([3.0, 0.5]), y_other_ref=[0.2, -0.1], lookahead=0.3),
])
def test_first_input_equals_model_based_mpc(kw):
    """The reduced DeePC QP with the new terms equals the model-based MPC on exact data."""
    A, B, _ = double_integrator()
    tr = tracker(**kw)
    x = np.zeros(4)
    for _ in range(12):
        u, _ = tr.predict(None, output=x)
        np.testing.assert_allclose(u, mpc_first_input(A, B, x, tr), atol=2e-4)
        x = A @ x + B @ u


def test_reduced_equals_direct_form_with_new_terms():
    A, B, _ = double_integrator()
    tr = tracker(Q_other=[2.0, 2.0], lookahead=0.5, robust=True, lambda_g=1e-3)
    x = np.zeros(4)
    for _ in range(6):
        u, _ = tr.predict(None, output=x)
        x = A @ x + B @ u
    u, _ = tr.predict(None, output=x)
    qp, first = direct_qp(tr)
    qp.solver_name = "osqp"
    qp.options = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 400000, "polishing": True}
    sol = qp.solve()
    np.testing.assert_allclose(first(sol.x)[0], u, atol=1e-4)


def test_defaults_are_unchanged():
    """Q_other=None / lookahead=None is the previous QP; a zero weight or a far carrot too."""
    ref = tracker()
    assert ref.other_outputs == () and ref.lookahead is None
    variants = [tracker(Q_other=0.0), tracker(lookahead=100.0)]
    A, B, _ = double_integrator()
    x = np.zeros(4)
    for _ in range(8):
        u, _ = ref.predict(None, output=x)
        for v in variants:
            np.testing.assert_allclose(v.predict(None, output=x)[0], u, atol=1e-7)
        x = A @ x + B @ u
    np.testing.assert_array_equal(ref._H, tracker()._H)


def test_velocity_weight_damps_and_lookahead_caps_the_pull(caplog):
    """Closed loop on the integrator chain: without damping the short horizon overshoots out of
    the safe set (fallbacks); Q_other on the velocities stops it at the reference."""
    A, B, _ = double_integrator()

    def fly(tr, steps=60):
        x, vmax = np.zeros(4), 0.0
        for _ in range(steps):
            u, _ = tr.predict(None, output=x)
            x = A @ x + B @ u
            vmax = max(vmax, float(np.linalg.norm(x[2:])))
        return vmax, x, tr.stats["fallback_shifted"] + tr.stats["fallback_stop"]

    with caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        v_free, x_free, fb_free = fly(tracker(Q=10.0))
    assert "QP not solved" in caplog.text
    assert fb_free > 0 and x_free[0] > 3.0  # left the safe set [-0.5, 3]
    v_damped, x_damped, fb_damped = fly(tracker(Q=10.0, Q_other=5.0))
    assert fb_damped == 0 and v_damped < v_free
    np.testing.assert_allclose(x_damped[:2], plan().references[0], atol=0.05)
    tr = tracker(lookahead=0.25)
    p = np.array([0.0, 0.0])
    q = tr.q_reference(0, p)
    np.testing.assert_allclose(np.linalg.norm(q - p), 0.25)
    a, b = q - p, tr.qp_references[0] - p
    assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-12 and a @ b > 0  # on the segment
    near = tr.qp_references[0] - np.array([0.1, 0.0])
    np.testing.assert_allclose(tr.q_reference(0, near), tr.qp_references[0])


@pytest.mark.parametrize("kw,match", [
    (dict(Q_other=1.0, other_outputs=(0, 2)), "not position components"),
    (dict(Q_other=1.0, other_outputs=(2, 2)), "distinct"),
    (dict(Q_other=1.0, other_outputs=(7,)), "distinct output indices"),
    (dict(Q_other=[1.0, 2.0, 3.0]), "Q_other must be a PSD"),
    (dict(Q_other=-1.0), "Q_other must be a PSD"),
    (dict(Q_other=np.inf), "Q_other must be finite"),
    (dict(Q_other=1.0, y_other_ref=[0.0]), "y_other_ref must be 2"),
    (dict(lookahead=0.0), "lookahead must be a finite distance > 0"),
    (dict(lookahead=np.nan), "lookahead must be a finite distance > 0"),
])
def test_bad_options_raise_clear_errors(kw, match):
    with pytest.raises(TrackerConfigError, match=match):
        tracker(**kw)


def test_q_other_needs_other_outputs():
    pos_only = IOData(data().u, data().y[:, :2], DT)
    with pytest.raises(TrackerConfigError, match="no other output components"):
        DeePCTracker(pos_only, plan(), T_ini=3, N=10, robust=False, input_set=BOX, n_x=4,
                     Q_other=1.0)
