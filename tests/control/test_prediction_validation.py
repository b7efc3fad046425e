"""Held-out prediction errors, the validated choices and the data-length rule (synthetic data)."""

from types import SimpleNamespace

import numpy as np
import pytest

from safe_deepc_gym.control.validation import (
    Candidate,
    candidate_grid,
    choose_data_length,
    fold_windows,
    prediction_errors,
    select_by_validation,
)
from safe_deepc_gym.data import DataError, IOData


def _integrator(T, noise, seed=0, dt=0.1):
    """2-D single integrator y+ = y + dt u, outputs measured with noise."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, (T, 2))
    x = np.zeros((T, 2))
    for t in range(1, T):
        x[t] = x[t - 1] + dt * u[t - 1]
    return IOData(u, x + noise * rng.standard_normal((T, 2)), dt=dt)


def test_folds_hold_out_disjoint_blocks():
    d = _integrator(200, 0.0)
    folds = fold_windows(d, 4, 5, 5)
    assert len(folds) == 5
    held = np.concatenate([h for _, h in folds])
    assert len(held) == len(np.unique(held)) == 200 - 4 - 5
    for train, h in folds:
        assert train.T <= 200 - (h[-1] - h[0] + 10)  # the held-out block is cut out
    with pytest.raises(DataError, match="collect more data"):
        fold_windows(_integrator(12, 0.0), 4, 5, 5)


@pytest.mark.parametrize("predictor", ["deepc", "least_squares"])
def test_exact_data_predict_exactly(predictor):
    d = _integrator(150, 0.0)
    (e,) = prediction_errors(d, 2, 5, [0, 1], [Candidate(1e-6, 1e6, None)], robust=True,
                             predictor=predictor, relative_outputs=True)
    assert e.shape == (150 - 2 - 5, 5)
    assert e.max() < 1e-6


def test_margin_grows_with_the_noise_and_is_a_quantile():
    stages = candidate_grid(0.1, 1e4, robust=True, predictor="deepc", n_u=2, n_y=2, T_ini=4,
                            N=5)
    assert [len(s) for s in stages] == [4, 3, 2]  # rank; lambda_g x 0.1, x 10, 0; lambda_sigma
    m = []
    for noise in (0.0, 0.005, 0.01):
        r = select_by_validation(_integrator(200, noise), 4, 5, [0, 1], stages,
                                 relative_outputs=True)
        np.testing.assert_allclose(r.step_margins, np.quantile(r.errors, 0.95, axis=0))
        assert r.margin == pytest.approx(r.step_margins.max())
        assert r.best in [c for c, _ in r.scores]
        m.append(r.margin)
    assert m[0] < 1e-4 < m[1] < m[2]
    # noise-driven error ~ sqrt(2) sigma per axis: the 95 % quantile is a few sigma
    assert 0.005 < m[1] < 0.05


def test_data_length_doubles_until_the_margin_fits():
    stages = candidate_grid(0.1, 1e4, robust=True, predictor="least_squares", n_u=2, n_y=2,
                            T_ini=4, N=5)
    calls = []

    def collect(T):
        calls.append(T)
        return _integrator(T, 0.01, seed=T)

    def validate(d):
        return select_by_validation(d, 4, 5, [0, 1], stages, predictor="least_squares",
                                    relative_outputs=True)

    data, res = choose_data_length(collect, 50, validate, size=1e-6, T_max=400)
    assert calls[0] == 50 and all(b == 2 * a for a, b in zip(calls, calls[1:], strict=False))
    assert calls[-1] <= 400 and res.T == data.T
    assert [h["T"] for h in res.T_history] == calls
    data, res = choose_data_length(collect, 50, validate, size=10.0)  # fits at once
    assert data.T == 50 and len(res.T_history) == 1


def test_data_length_follows_the_non_position_outputs():
    """With outputs besides the positions, T doubles while their held-out error falls."""
    from safe_deepc_gym.control.validation import FULL_SCORE_FLOOR, Candidate, ValidationResult

    def result(full: float, T: int) -> ValidationResult:  # noqa: N803
        return ValidationResult(best=Candidate(0.0, 1e4, None), errors=np.zeros((3, 2)),
                                quantile=0.95, step_margins=np.zeros(2), margin=1e-3,
                                scores=[], T=T, full_score=full)

    falls = {50: 1.0, 100: 0.2, 200: 0.15, 400: 0.148, 800: 0.01}
    calls = []

    def collect(T):  # noqa: N803
        calls.append(T)
        return SimpleNamespace(T=T)

    data, res = choose_data_length(collect, 50, lambda d: result(falls[d.T], d.T),
                                   size=10.0, T_max=4000)
    assert calls == [50, 100, 200, 400] and data.T == 400  # < 10 % better at 400: stop there
    calls.clear()
    data, res = choose_data_length(collect, 50, lambda d: result(FULL_SCORE_FLOOR / 2, d.T),
                                   size=10.0)
    assert calls == [50]  # exact data: no more
    calls.clear()
    data, res = choose_data_length(collect, 50, lambda d: result(float("nan"), d.T), size=10.0)
    assert calls == [50]  # positions only: the margin rule alone
