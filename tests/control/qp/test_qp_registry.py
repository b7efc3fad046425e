"""The solver registry: names, the error for an unknown one, and one answer from every solver."""

from __future__ import annotations

import numpy as np
import pytest

import safe_deepc_gym.control as control
import safe_deepc_gym.control.qp as qp_pkg
from safe_deepc_gym.control.qp import (
    INF,
    SOLVERS,
    QPError,
    QpsolversQP,
    make_dense_qp,
)

# qpsolvers converts dense matrices for sparse backends and OSQP announces a future default
pytestmark = pytest.mark.filterwarnings("ignore::Warning")


def small_qp():
    """Strictly convex, with an active upper bound, an active lower bound and an idle row."""
    H = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]])
    g = np.array([-8.0, 6.0, -1.0])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    lo = np.array([-INF, -0.5, -10.0, -INF])
    up = np.array([1.0, INF, 10.0, INF])
    return H, C, lo, up, g


def clarabel_reference():
    return QpsolversQP(*small_qp(), solver="clarabel", tol_gap_abs=1e-12, tol_gap_rel=1e-12,
                       tol_feas=1e-12).solve()


def test_registry_names_and_classes():
    assert set(SOLVERS) == {"proxsuite", "daqp", "active_set", "qpsolvers"}
    for name, cls in SOLVERS.items():
        assert isinstance(make_dense_qp(*small_qp(), solver=name), cls)


def test_unknown_solver_names_the_known_ones():
    with pytest.raises(QPError, match="unknown QP solver 'no_such_solver'") as err:
        make_dense_qp(*small_qp(), solver="no_such_solver")
    for name in SOLVERS:
        assert repr(name) in str(err.value)
    assert "qpsolvers:<backend>" in str(err.value) and "clarabel" in str(err.value)
    with pytest.raises(QPError, match="not installed"):
        make_dense_qp(*small_qp(), solver="qpsolvers:no_such_backend")


@pytest.mark.parametrize("name", [*SOLVERS, "qpsolvers:osqp", "clarabel"])
def test_every_solver_matches_clarabel(name):
    ref = clarabel_reference()
    assert ref.found
    opts = {"eps_abs": 1e-9, "eps_rel": 1e-9} if name == "qpsolvers:osqp" else {}
    qp = make_dense_qp(*small_qp(), solver=name, **opts)
    s = qp.solve()
    assert s.found, s.status
    np.testing.assert_allclose(s.x, ref.x, atol=1e-6)
    assert abs(s.objective - ref.objective) <= 1e-6 * max(1.0, abs(ref.objective))
    assert s.primal_residual <= 1e-7
    if name in ("proxsuite", "daqp", "active_set"):
        assert s.solver == name
        assert getattr(qp, "n_fallbacks", 0) == 0


def test_qpsolvers_names_select_the_backend():
    assert make_dense_qp(*small_qp(), solver="qpsolvers").solver_name == "clarabel"
    assert make_dense_qp(*small_qp(), solver="qpsolvers:osqp").solver_name == "osqp"
    assert make_dense_qp(*small_qp(), solver="highs").solver_name == "highs"


def test_public_api_is_importable_from_the_package_and_control():
    for name in qp_pkg.__all__:
        assert hasattr(qp_pkg, name), name
    for name in ("INF", "ActiveSetDenseQP", "DaqpDenseQP", "PersistentDenseQP", "QPError",
                 "QPSolution", "QpsolversQP", "make_dense_qp"):
        assert getattr(control, name) is getattr(qp_pkg, name)


def test_the_factory_default_is_the_tracker_and_shield_default():
    # DAQP (certified, ProxQP fallback) everywhere a solver is not named
    import inspect

    from safe_deepc_gym.control import TrackerConfig
    from safe_deepc_gym.wrappers import SafetyFilter

    assert isinstance(make_dense_qp(*small_qp()), qp_pkg.DaqpDenseQP)
    shield_default = inspect.signature(SafetyFilter.__init__).parameters["solver"].default
    assert TrackerConfig.__dataclass_fields__["solver"].default == shield_default == "daqp"
