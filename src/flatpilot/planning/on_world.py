"""Plan on a :class:`~flatpilot.world.World` directly: rasterize, inflate, search, back to metres.

The grid is :func:`flatpilot.world.rasterize` with ``whole_cell=True`` and the search obeys the
no-corner-cutting rule, so the returned polyline (start, cell centres, goal) keeps the robot ball
of ``radius`` clear of every obstacle and inside the bounds (see :mod:`flatpilot.world.rasterize`).
The first and last cell centres are replaced by the exact start and goal, which lie in those
cells. ``prune=True`` then shortcuts the polyline with exact swept-sphere checks.

Examples
--------
>>> from flatpilot.world import builtin_world
>>> world = builtin_world("window")
>>> result = plan_path(world, world.landmarks["start"], world.landmarks["goal"], radius=0.2, resolution=0.1)
>>> result.status.name, 7.0 < result.cost < 8.0
('FOUND', True)
>>> len(plan_path(world, world.landmarks["start"], world.landmarks["goal"], radius=0.2,
...               resolution=0.1, prune=True).points) <= 4
True
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.planning.astar import astar, dijkstra
from flatpilot.planning.grid_graph import GridGraph
from flatpilot.planning.jps import jps
from flatpilot.planning.prune import prune_path
from flatpilot.planning.result import GridPath, PlanStatus
from flatpilot.world.rasterize import rasterize

__all__ = ["plan_path"]

_METHODS = ("astar", "dijkstra", "jps")


def plan_path(world, start, goal, *, radius: float, resolution: float, method: str = "astar",
              connectivity: int | None = None, weight: float = 1.0, max_expansions=None,
              prune: bool = False) -> GridPath:
    """Shortest grid path for a ball robot between two points of a world.

    Parameters
    ----------
    world : World
    start, goal : array_like, shape (d,)
        Points (m).
    radius : float
        Robot radius (m), >= 0.
    resolution : float
        Grid cell edge (m), > 0.
    method : {"astar", "dijkstra", "jps"}
        ``jps`` needs a 2-D world.
    connectivity : int, optional
        Defaults to 8 (2-D) or 26 (3-D).
    weight : float, optional
        A* heuristic weight (>= 1).
    max_expansions : int, optional
    prune : bool, optional
        Shortcut the polyline by line of sight (``cells`` then keeps the full grid path).

    Returns
    -------
    GridPath
        ``points`` (K, d): start, interior cell centres, goal (m); ``cost`` the polyline length
        (m). Failures name the reason (e.g. start inside the inflated obstacles).
    """
    if method not in _METHODS:
        raise InvalidInput(f"method: expected one of {_METHODS}, got {method!r}")
    radius = check_positive("radius", radius, allow_zero=True)
    a = check_array("start", start, shape=(world.dim,))
    b = check_array("goal", goal, shape=(world.dim,))
    grid = rasterize(world, resolution, radius)
    graph = GridGraph(grid, connectivity, corner_cutting=False)
    cells = grid.world_to_cell(np.stack([a, b]))
    for point, cell, status, name in ((a, cells[0], PlanStatus.INVALID_START, "start"), (b, cells[1], PlanStatus.INVALID_GOAL, "goal")):
        if not world.bounds.contains(point)[0] or not grid.in_bounds(cell)[0]:
            return GridPath.failure(status, world.dim, f"{name} {point.tolist()} is outside the world bounds")
        if grid.occupied[tuple(cell)]:
            why = "the inflated grid has no free cell" if grid.occupied.all() else f"its cell is within radius {radius} m (plus half a cell diagonal) of an obstacle or the bounds"
            return GridPath.failure(status, world.dim, f"{name} {point.tolist()} is not free: {why}")
    if method == "jps":
        found = jps(graph, cells[0], cells[1], max_expansions=max_expansions)
    elif method == "dijkstra":
        found = dijkstra(graph, cells[0], cells[1], max_expansions=max_expansions)
    else:
        found = astar(graph, cells[0], cells[1], weight=weight, max_expansions=max_expansions)
    if not found:
        return found
    points = found.points.copy()
    points[0], points[-1] = a, b
    if len(points) == 1:
        points = np.stack([a, b])
    if prune:
        points = prune_path(world, points, radius)
    cost = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    return GridPath(PlanStatus.FOUND, found.cells, points, cost, found.expansions, found.message)
