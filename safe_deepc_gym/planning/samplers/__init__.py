"""Path samplers that produce Algorithm 2's input: A* on a grid and a seeded RRT*.

* :mod:`.astar` - grid shortest paths (scipy's Dijkstra or a heapq A*);
* :mod:`.rrt` - RRT* with exact segment checks;
* :mod:`.path` - :class:`SampledPath` and the distillation (Fig. 5b) both share.
"""

from .astar import astar_path, default_resolution
from .path import SampledPath, distill, resample
from .rrt import rrt_star_path

__all__ = ["SampledPath", "astar_path", "default_resolution", "distill", "resample",
           "rrt_star_path"]
