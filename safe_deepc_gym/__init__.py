"""safe_deepc_gym: safe motion planning for robots with unknown dynamics.

Offline, a sample-based planner turns a workspace with polytopic obstacles into a chain of convex
safe sets; online, data-enabled predictive control (DeePC) tracks the chain from one persistently
exciting input-output trajectory, either as a standalone policy or as a safety filter over learned
agents. Importing the package registers the Gymnasium environments ``SafeDeePC-*-v0``.

The package logs through :mod:`logging` (the logger ``"safe_deepc_gym"`` and one per module,
with a ``NullHandler``: silent until the application configures logging, as the ``safe-deepc``
command line does); e.g. ``logging.basicConfig(level=logging.INFO)`` shows the demo's stages
and the tracker's fallback warnings.
"""

import logging

from . import envs  # noqa: F401  (registers the SafeDeePC-* ids)
from .geometry import Polytope
from .scenes import SCENE_NAMES, Scene, get_scene, random_scene

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"

__all__ = ["SCENE_NAMES", "Polytope", "Scene", "__version__", "get_scene", "random_scene"]
