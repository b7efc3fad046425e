"""Offline phase (Sec. 4): sample-based safe-set planning.

``plan_safe_sets(scene, ...)`` samples a path (A* on a grid or RRT*), builds the safe sets of
Algorithm 2 (the paper's homothety with an exact or bisection ``alpha``, or boxes / IRIS regions),
simplifies them with Algorithm 3 and returns a :class:`SafeSetPlan` that can verify itself.
"""

from ._errors import PlanningError
from .plan import SafeSetPlan, VerifyReport, plan_safe_sets
from .safe_set import (
    SceneGeometry,
    alpha_bisection,
    alpha_exact,
    alpha_exact_batch,
    lemma41_certificate,
    pi_nonempty,
)
from .samplers import SampledPath, astar_path, default_resolution, rrt_star_path
from .sequence import algorithm2, algorithm3
from .shapes import SET_SHAPES, SetShape, is_set_shape

__all__ = [
    "PlanningError",
    "SET_SHAPES",
    "SafeSetPlan",
    "SampledPath",
    "SceneGeometry",
    "SetShape",
    "VerifyReport",
    "algorithm2",
    "algorithm3",
    "alpha_bisection",
    "alpha_exact",
    "alpha_exact_batch",
    "astar_path",
    "default_resolution",
    "is_set_shape",
    "lemma41_certificate",
    "pi_nonempty",
    "plan_safe_sets",
    "rrt_star_path",
]
