"""Gymnasium wrappers: the DeePC predictive safety filter for learned agents.

:class:`SafetyFilter` wraps any env exposing a Scene (``env.unwrapped.scene``), the input set and
the measured output (``info["output"]``) and replaces every proposed action by the closest input
whose N-step data-driven prediction stays in a convex safe set around the robot and ends at an
equilibrium; see :mod:`safe_deepc_gym.wrappers.safety_filter` (the wrapper),
:mod:`~safe_deepc_gym.wrappers.filter_sets` (its safe sets),
:mod:`~safe_deepc_gym.wrappers.filter_episode` (its history and plan),
:mod:`~safe_deepc_gym.wrappers.filter_env` (what it reads from the env) and
:mod:`safe_deepc_gym.control.filter_qp` (its QP).
"""

from safe_deepc_gym.wrappers.quad_velocity_loop import QuadVelocityLoop
from safe_deepc_gym.wrappers.safe_sets import BoxSetGrower, HomothetySetGrower, make_set_grower
from safe_deepc_gym.wrappers.safety_filter import (
    SafetyFilter,
    SafetyFilterError,
    select_rank,
    wrap_filter,
)

__all__ = [
    "BoxSetGrower",
    "HomothetySetGrower",
    "QuadVelocityLoop",
    "SafetyFilter",
    "SafetyFilterError",
    "make_set_grower",
    "select_rank",
    "wrap_filter",
]
