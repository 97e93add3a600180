"""Geometric path search: A*, Dijkstra and JPS on grids, PRM / RRT / RRT* in continuous space, pruning.

See :mod:`flatpilot.planning.grid_graph` (moves, corner rule, heuristics),
:mod:`flatpilot.planning.astar`, :mod:`flatpilot.planning.dead_ends`, :mod:`flatpilot.planning.landmarks`,
:mod:`flatpilot.planning.jps`, :mod:`flatpilot.planning.sampling`,
:mod:`flatpilot.planning.prune`, :mod:`flatpilot.planning.on_world` and
:mod:`flatpilot.planning.ompl_adapter` (OMPL, when installed). Every planner returns a
result whose ``status`` is a :class:`PlanStatus`; it is truthy only when a path was found.

Examples
--------
>>> from flatpilot.world import builtin_world
>>> from flatpilot.planning import plan_path
>>> world = builtin_world("maze", seed=0)
>>> path = plan_path(world, world.landmarks["start"], world.landmarks["goal"], radius=0.2,
...                  resolution=0.2, prune=True)
>>> path.status.name, path.points.shape[1]
('FOUND', 3)
"""

from flatpilot.planning.astar import astar, dijkstra, distances
from flatpilot.planning.grid_graph import GridGraph
from flatpilot.planning.jps import jps
from flatpilot.planning.ompl_adapter import plan_with_ompl
from flatpilot.planning.on_world import plan_path
from flatpilot.planning.prune import prune_path, shortcut
from flatpilot.planning.result import GridPath, PlanStatus, SampledPath
from flatpilot.planning.sampling import discretized_motion_validator, prm, rrt, rrt_star, world_validators

__all__ = [
    "PlanStatus", "GridPath", "SampledPath", "GridGraph",
    "astar", "dijkstra", "distances", "jps", "plan_path",
    "prm", "rrt", "rrt_star", "plan_with_ompl", "discretized_motion_validator", "world_validators",
    "shortcut", "prune_path",
]
