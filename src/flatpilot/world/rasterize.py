"""Rasterize a world into an occupancy grid inflated by the robot's radius.

Guarantee (``whole_cell=True``, the default): every point of a **free** cell is at distance
``> radius`` from every obstacle and ``>= radius`` inside the bounds. A cell is marked occupied
when ``distance(centre, obstacle) <= radius + h`` or ``margin(centre, bounds) < radius + s / 2``,
with ``s`` the resolution and ``h = s sqrt(d) / 2`` the cell's half-diagonal. Polytope distances
are lower bounds (face distances), which only adds occupied cells.

Consequence: a grid path that obeys the no-corner-cutting rule (every cell of each move's
bounding box free), flown straight from cell centre to cell centre, keeps the whole robot ball
clear, because each such segment lies inside the union of its move's bounding-box cells.

With ``whole_cell=False`` only the ball around each cell *centre* is guaranteed free.

Examples
--------
>>> from flatpilot.world import World, Bounds, Box
>>> world = World(Bounds([0, 0], [4, 2]), [Box([1.8, 0], [2.2, 1.2])])
>>> grid = rasterize(world, resolution=0.5, radius=0.0)
>>> grid.shape
(8, 4)
>>> grid.occupied[:, 0].astype(int).tolist()
[0, 0, 0, 1, 1, 0, 0, 0]
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.world.grid import OccupancyGrid
from flatpilot.world.shapes import Box, Polytope

__all__ = ["rasterize"]


def rasterize(world, resolution: float, radius: float = 0.0, *, whole_cell: bool = True) -> OccupancyGrid:
    """Occupancy grid of a world, inflated by a robot radius (conservative).

    Parameters
    ----------
    world : World
    resolution : float
        Cell edge (m), > 0.
    radius : float, optional
        Robot ball radius (m), >= 0.
    whole_cell : bool, optional
        Guarantee the whole cell (default) or only its centre free for the robot.

    Returns
    -------
    OccupancyGrid
        Shape ``ceil(bounds size / resolution)`` per axis, origin at the bounds' lower corner.
    """
    res = check_positive("resolution", resolution)
    radius = check_positive("radius", radius, allow_zero=True)
    shape = tuple(int(n) for n in np.ceil(world.bounds.size / res - 1e-9).astype(int))
    if np.prod(shape, dtype=float) > 2e9:
        raise InvalidInput(f"resolution: {res} m gives a grid of {shape} cells, too many")
    dim = world.dim
    origin = world.bounds.lower
    half_diag = 0.5 * res * np.sqrt(dim) if whole_cell else 0.0
    reach = radius + half_diag
    occupied = np.zeros(shape, bool)
    axes = [origin[i] + (np.arange(shape[i]) + 0.5) * res for i in range(dim)]
    _mark_bounds(occupied, axes, world.bounds, radius + (0.5 * res if whole_cell else 0.0))
    for box in world.boxes():
        _mark_shape(occupied, axes, box, reach)
    for poly in world.polytopes():
        _mark_shape(occupied, axes, poly, reach)
    return OccupancyGrid(occupied, res, origin)


def _mark_bounds(occupied, axes, bounds, reach):
    for i, centres in enumerate(axes):
        near = (centres - bounds.lower[i] < reach) | (bounds.upper[i] - centres < reach)
        index = [slice(None)] * occupied.ndim
        index[i] = near
        occupied[tuple(index)] = True


def _mark_shape(occupied, axes, shape: Box | Polytope, reach: float):
    lower, upper = shape.aabb()
    ranges = []
    for i, centres in enumerate(axes):
        first = np.searchsorted(centres, lower[i] - reach, side="left")
        last = np.searchsorted(centres, upper[i] + reach, side="right")
        if first >= last:
            return
        ranges.append(slice(first, last))
    mesh = np.meshgrid(*[axes[i][r] for i, r in enumerate(ranges)], indexing="ij")
    points = np.stack([m.ravel() for m in mesh], axis=1)
    hit = shape.distance(points) <= reach
    occupied[tuple(ranges)] |= hit.reshape(mesh[0].shape)
