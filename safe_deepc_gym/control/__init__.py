"""DeePC control: behavioural model, the reduced contraction QP, solvers, the safe-set tracker.

Modules
-------
:mod:`~safe_deepc_gym.control.deepc`
    :class:`BehavioralModel` (Hankel data, normalisation, SVD) and the affine predictors
    :class:`AffineDeePC` (exact reduced DeePC parametrisation) and :class:`AffinePredictor`
    (also from a state-space model).
:mod:`~safe_deepc_gym.control.contraction`
    The reduced QP of OPT (11) / ROPT (12) with the Remark 5.2 terms (:class:`ContractionRows`),
    and :class:`ContractionQP` on a persistent ProxQP. :mod:`~.tracking_qp`: the tracking QP (10).
:mod:`~safe_deepc_gym.control.qp`
    Persistent dense QP solvers (ProxQP, DAQP, a numpy active set, qpsolvers backends).
:mod:`~safe_deepc_gym.control.switching`, :mod:`~.history`, :mod:`~.fallback`
    Algorithm 4's target switching, the ``(u_ini, y_ini)`` window, the fallback chain.
:mod:`~safe_deepc_gym.control.tracker`
    :class:`DeePCTracker`: safe-set tracking (Algorithm 4) with an SB3-like ``predict``,
    configured by :class:`TrackerConfig` (:mod:`~.config`), sets tightened by
    :mod:`~.tightening`, per-step :class:`StepDiagnostics`.
"""

from safe_deepc_gym.control.config import TrackerConfig, TrackerConfigError
from safe_deepc_gym.control.contraction import ContractionQP, ContractionRows
from safe_deepc_gym.control.deepc import (
    AffineDeePC,
    AffinePredictor,
    BehavioralModel,
    predictor_from_deepc,
    predictor_from_state_space,
)
from safe_deepc_gym.control.diagnostics import StepDiagnostics
from safe_deepc_gym.control.fallback import FallbackChain
from safe_deepc_gym.control.filter_certificate import BrakingCertificate
from safe_deepc_gym.control.filter_qp import FilterQP
from safe_deepc_gym.control.history import IOHistory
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
from safe_deepc_gym.control.switching import SetSwitcher, carrot_reference, next_active_set
from safe_deepc_gym.control.tracker import DeePCTracker
from safe_deepc_gym.control.tracking_qp import TrackingQP

__all__ = [
    "INF",
    "ActiveSetDenseQP",
    "AffineDeePC",
    "AffinePredictor",
    "BehavioralModel",
    "BrakingCertificate",
    "ContractionQP",
    "ContractionRows",
    "DaqpDenseQP",
    "DeePCTracker",
    "FallbackChain",
    "FilterQP",
    "IOHistory",
    "PersistentDenseQP",
    "QPError",
    "QPSolution",
    "QpsolversQP",
    "SetSwitcher",
    "StepDiagnostics",
    "TrackerConfig",
    "TrackerConfigError",
    "TrackingQP",
    "carrot_reference",
    "make_dense_qp",
    "next_active_set",
    "predictor_from_deepc",
    "predictor_from_state_space",
]
