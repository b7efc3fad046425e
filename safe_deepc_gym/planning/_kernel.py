"""Moved: see safe_deepc_gym.geometry.distance."""

from ..geometry.distance import (
    PolyArrays,
    box_dist,
    point_dist,
    poly_arrays,
    poly_dist,
    polytope_edges,
    seg_seg,
    segment_box_dist,
    segment_dist,
)

__all__ = ["PolyArrays", "box_dist", "point_dist", "poly_arrays", "poly_dist", "polytope_edges",
           "seg_seg", "segment_box_dist", "segment_dist"]
