"""DeePC: the behavioural model from data and its affine (reduced) predictors.

``model = BehavioralModel(data, T_ini, N)`` builds the Hankel blocks, normalises the channels and
factorises once; ``aff = model.parametrize(robust=..., lambda_g=..., lambda_sigma=...,
output_components=...)`` returns an :class:`AffineDeePC`, the affine map from the initial
trajectory ``theta = [u_ini; y_ini]`` and a small decision vector ``omega`` to the predicted
inputs, outputs and the regularisation cost of OPT (11) / ROPT (12). Any DeePC QP (the tracker,
the safety filter, the baselines) is built on that map::

    u_f   = aff.Au_theta @ theta + aff.Au_omega @ omega
    y_sel = aff.Ay_theta @ theta + aff.Ay_omega @ omega
    cost  = omega' aff.H_omega omega + 2 (aff.H_theta @ theta)' omega + your terms

:class:`AffinePredictor` is the same map for a condensed state-space model
(:func:`predictor_from_state_space`).

Modules: :mod:`.model` (``BehavioralModel``), :mod:`.predictor` (``AffinePredictor``,
``AffineDeePC``), :mod:`.reduction` (the exact reduction), :mod:`.least_squares`.
"""

from safe_deepc_gym.control.deepc.model import BehavioralModel
from safe_deepc_gym.control.deepc.predictor import (
    AffineDeePC,
    AffinePredictor,
    predictor_from_deepc,
    predictor_from_state_space,
)

__all__ = [
    "AffineDeePC",
    "AffinePredictor",
    "BehavioralModel",
    "predictor_from_deepc",
    "predictor_from_state_space",
]
