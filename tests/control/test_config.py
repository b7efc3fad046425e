"""TrackerConfig: defaults, normalisation, validation, and the two ways to build a tracker."""

import dataclasses

import numpy as np
import pytest
from tracker_cases import L1, point_data, three_boxes

from safe_deepc_gym.control import DeePCTracker, TrackerConfig, TrackerConfigError


def test_defaults_and_normalisation():
    c = TrackerConfig(T_ini=3, N=8)
    assert c.robust and c.effective_lambda_g == 1e-3 and c.lambda_g is None
    assert TrackerConfig(T_ini=3, N=8, robust=False).effective_lambda_g == 0.0
    assert c.solver_options == {} and c.lookahead is None and c.output_shift == 1
    c2 = TrackerConfig(T_ini=np.int64(3), N=8.0, rho=2, lookahead=1)  # type: ignore[arg-type]
    assert c2.T_ini == 3 and isinstance(c2.N, int) and isinstance(c2.rho, float)
    assert isinstance(c2.T_ini, int)
    assert c2.lookahead == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.rho = 2.0  # type: ignore[misc]


@pytest.mark.parametrize("kw, match", [
    (dict(output_margin=-0.1), "output_margin must be a finite distance >= 0"),
    (dict(output_margin=np.inf), "output_margin"),
    (dict(beta_reg=-1.0), "beta_reg must be finite and >= 0"),
    (dict(rho=-1.0), "rho must be >= 0"),
    (dict(lookahead=0.0), "lookahead must be a finite distance > 0"),
    (dict(lookahead=np.nan), "lookahead"),
])
def test_validation_errors(kw, match):
    with pytest.raises(TrackerConfigError, match=match):
        TrackerConfig(T_ini=3, N=8, **kw)
    with pytest.raises(TrackerConfigError, match=match):
        DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, n_x=2, **kw)


@pytest.mark.parametrize("kw, match", [
    (dict(T_ini=2.5), r"T_ini must be an integer >= 1, got 2\.5"),
    (dict(N=True), "N must be an integer >= 1, got True"),
    (dict(N="10"), "N must be an integer >= 1, got '10'"),
    (dict(N=0), "N must be an integer >= 1, got 0"),
    (dict(T_ini=np.nan), "T_ini must be an integer"),
    (dict(rank=1.5), "rank must be an integer"),
    (dict(refresh_every=-3), "refresh_every must be an integer >= 1"),
    (dict(output_shift=2), "output_shift must be 0 or 1"),
    (dict(stall_steps=0.5), "stall_steps must be an integer"),
    (dict(stall_tol=-1.0), "stall_tol must be finite and >= 0"),
])
def test_lengths_and_horizons_must_be_integers(kw, match):
    base = dict(T_ini=3, N=8)
    with pytest.raises(TrackerConfigError, match=match):
        TrackerConfig(**{**base, **kw})


def test_unknown_or_missing_keyword_is_a_type_error():
    with pytest.raises(TypeError):
        DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, horizon=3)
    with pytest.raises(TypeError):
        DeePCTracker(point_data(), three_boxes(), N=8)


def test_config_and_keywords_build_the_same_tracker():
    kw = dict(T_ini=3, N=8, input_set=L1, Q=1.0, R=0.1, n_x=2)
    a = DeePCTracker(point_data(), three_boxes(), **kw)
    b = DeePCTracker(point_data(), three_boxes(), TrackerConfig(**kw))
    c = DeePCTracker(point_data(), three_boxes(), TrackerConfig(**{**kw, "N": 5}), N=8)
    assert b.config.N == c.config.N == 8 and a.rho == b.rho == 1.0 and a.N == 8
    x = np.zeros(2)
    for _ in range(3):
        ua, _ = a.predict(None, output=x)
        ub, _ = b.predict(None, output=x)
        uc, _ = c.predict(None, output=x)
        # same arithmetic (round-off may still differ with the memory layout of the BLAS calls)
        np.testing.assert_allclose(ua, ub, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ua, uc, rtol=0, atol=1e-10)
        x = x + 0.1 * ua
