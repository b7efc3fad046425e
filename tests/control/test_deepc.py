"""The behavioural model and its reduced parametrisation predict the true system."""

import numpy as np
import pytest
from tracker_cases import random_system, simulate

from safe_deepc_gym.control.deepc import BehavioralModel
from safe_deepc_gym.data import IOData


@pytest.mark.parametrize("shift,D", [(1, False), (0, True)])
def test_predictions_equal_true_model(shift, D):
    A, B, C, Dm = random_system(1, D=D)
    T_ini, N = 4, 6
    us = np.random.default_rng(0).uniform(-1, 1, (150, 2))
    ys, _ = simulate(A, B, C, Dm, us)
    model = BehavioralModel(IOData(us, ys), T_ini, N, n_x=3, output_shift=shift)
    rng = np.random.default_rng(5)
    x0 = rng.standard_normal(3)
    u_all = rng.uniform(-1, 1, (T_ini + N + 1, 2))
    y_all, _ = simulate(A, B, C, Dm, u_all, x0)
    if shift:
        u_ini, y_ini = u_all[:T_ini], y_all[1:T_ini + 1]
        u_f, y_true = u_all[T_ini:T_ini + N], y_all[T_ini + 1:T_ini + N + 1]
    else:
        u_ini, y_ini = u_all[:T_ini], y_all[:T_ini]
        u_f, y_true = u_all[T_ini:T_ini + N], y_all[T_ini:T_ini + N]
    np.testing.assert_allclose(model.predict_outputs(u_ini, y_ini, u_f), y_true, atol=1e-7)
    # the affine reduced map reproduces the same prediction for OPT
    aff = model.parametrize(robust=False, lambda_g=0.0)
    th = aff.theta(u_ini, y_ini)
    # find omega reproducing u_f by least squares, then compare outputs
    om = np.linalg.lstsq(aff.Au_omega, u_f.ravel() - aff.Au_theta @ th, rcond=None)[0]
    u_pred, y_pred = aff.predict(th, om)
    np.testing.assert_allclose(u_pred, u_f, atol=1e-8)
    np.testing.assert_allclose(y_pred, y_true, atol=1e-7)
