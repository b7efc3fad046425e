"""DeePC control: behavioural model, exact reduced QP, persistent solver, safe-set tracker.

Modules
-------
:mod:`~safe_deepc_gym.control.qp`
    :class:`PersistentDenseQP` (ProxQP dense, built once, updated and warm-started per step),
    :class:`ActiveSetDenseQP` (warm-started dual active set with a KKT certificate and a
    ProxQP fallback, written here), :class:`DaqpDenseQP` (the same kind of method in C through
    a persistent DAQP model, certified, ProxQP fallback: the fast path of the demo and the
    safety filter),
    :class:`QpsolversQP` (slow path through qpsolvers backends), :class:`QPSolution`.
:mod:`~safe_deepc_gym.control.deepc`
    :class:`BehavioralModel` (Hankel data, normalisation, SVD) and its exact reduced
    parametrisation :class:`AffineDeePC` (affine maps from the initial trajectory and a small
    decision vector to predicted inputs/outputs and the regularisation cost). Reusable by other
    DeePC QPs (e.g. a safety filter).
:mod:`~safe_deepc_gym.control.tracker`
    :class:`DeePCTracker`: OPT (11) / ROPT (12) safe-set tracking with the switching of
    Algorithm 4, an SB3-like ``predict``, diagnostics and a counted fallback.
"""

from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import (
    INF,
    ActiveSetDenseQP,
    DaqpDenseQP,
    PersistentDenseQP,
    QPError,
    QPSolution,
    QpsolversQP,
    make_dense_qp,
)
from safe_deepc_gym.control.tracker import DeePCTracker, StepDiagnostics, TrackerConfigError

__all__ = [
    "INF",
    "ActiveSetDenseQP",
    "AffineDeePC",
    "BehavioralModel",
    "DaqpDenseQP",
    "DeePCTracker",
    "PersistentDenseQP",
    "QPError",
    "QPSolution",
    "QpsolversQP",
    "StepDiagnostics",
    "TrackerConfigError",
    "make_dense_qp",
]
