"""Offline phase (Sec. 4): sample-based safe-set planning.

``plan_safe_sets(scene, ...)`` samples a path (A* on a grid or RRT*, :mod:`.samplers`), builds
the safe sets of Algorithm 2 (:mod:`.chain`; the paper's homothety (5) with the exact
``alpha*`` of problem (6), :mod:`.alpha`, or Algorithm 1's bisection, :mod:`.bisection`; or
boxes / IRIS regions, :mod:`.shapes`), simplifies them with Algorithm 3 and returns a
:class:`SafeSetPlan` that can verify itself (:mod:`.verify`).
"""

from ._errors import PlanningError
from .alpha import alpha_exact, alpha_exact_batch
from .bisection import alpha_bisection, pi_nonempty
from .chain import algorithm2, algorithm3
from .lemma41 import lemma41_certificate
from .plan import SafeSetPlan, plan_safe_sets
from .samplers import SampledPath, astar_path, default_resolution, rrt_star_path
from .scene_geometry import SceneGeometry
from .shapes import SET_SHAPES, SetShape, is_set_shape
from .verify import VerifyReport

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
