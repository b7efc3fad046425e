"""Moved: see safe_deepc_gym.planning.scene_geometry, .alpha, .bisection and .lemma41."""

from .alpha import alpha_exact, alpha_exact_batch
from .bisection import alpha_bisection, lemma41_values_socp, pi_nonempty
from .lemma41 import Lemma41Certificate, distance_qp, lemma41_certificate
from .scene_geometry import SAFETY_MARGIN, SceneGeometry

__all__ = ["SAFETY_MARGIN", "Lemma41Certificate", "SceneGeometry", "alpha_bisection",
           "alpha_exact", "alpha_exact_batch", "distance_qp", "lemma41_certificate",
           "lemma41_values_socp", "pi_nonempty"]
