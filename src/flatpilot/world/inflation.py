"""Configuration space and clearance on 2-D occupancy grids: inflation by a disc, exact distances.

:func:`inflate` blocks every cell whose centre is within a radius of an obstacle (the C-space of a
disc robot); :func:`obstacle_distance` gives the exact distance from points to the nearest occupied
cell's square, up to a reach; :class:`DistanceField` answers repeated queries on one map. Units: m.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import OccupancyGrid
>>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
>>> DistanceField(OccupancyGrid(occ), border_is_wall=False).query(np.array([[0.5, 2.5], [4.5, 4.5]]), 3.0)
array([1.5       , 2.12132034])
"""

from __future__ import annotations

import math

import numpy as np
import scipy.ndimage

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.world.grid import OccupancyGrid

__all__ = ["inflate", "obstacle_distance", "DistanceField", "check_planar_grid"]


def inflate(grid: OccupancyGrid, radius: float, *, border_is_wall: bool = True) -> OccupancyGrid:
    """Configuration space of a disc robot: block every cell whose centre is within ``radius`` of an obstacle.

    Distances are exact from the cell centre to the occupied cells' squares (a binary dilation
    with the matching disc of cell offsets).

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map.
    radius : float
        Footprint radius (m), ``>= 0``.
    border_is_wall : bool, optional
        Treat everything outside the map as occupied (default True).

    Returns
    -------
    OccupancyGrid
        Same shape, resolution and origin.

    Examples
    --------
    >>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
    >>> int(inflate(OccupancyGrid(occ), 0.6, border_is_wall=False).occupied.sum())   # and its 4 side neighbours
    5
    """
    check_planar_grid(grid)
    radius = check_positive("radius", radius, allow_zero=True)
    reach = int(math.ceil(radius / grid.resolution + 0.5))
    offsets = np.arange(-reach, reach + 1)
    di, dj = np.meshgrid(offsets, offsets, indexing="ij")
    gap = grid.resolution * np.hypot(np.maximum(np.abs(di) - 0.5, 0.0), np.maximum(np.abs(dj) - 0.5, 0.0))
    disc = gap < radius
    disc[reach, reach] = True
    occupied = np.pad(grid.occupied, reach, constant_values=border_is_wall)
    inflated = scipy.ndimage.binary_dilation(occupied, structure=disc)[reach:-reach, reach:-reach]
    return OccupancyGrid(inflated, grid.resolution, grid.origin)


def obstacle_distance(grid: OccupancyGrid, points, *, reach: float, border_is_wall: bool = True) -> np.ndarray:
    """Distance from each point to the nearest occupied cell (its square), up to ``reach``.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map.
    points : array_like, shape (N, 2)
        Positions (m).
    reach : float
        Search radius (m); farther obstacles are not seen and the distance is capped at ``reach``.
    border_is_wall : bool, optional
        Count the map's outside as an obstacle (default True).

    Returns
    -------
    numpy.ndarray, shape (N,)
        Distances (m), 0 inside an occupied cell.

    Examples
    --------
    >>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
    >>> obstacle_distance(OccupancyGrid(occ), [[0.5, 2.5], [2.5, 2.5]], reach=3.0, border_is_wall=False)
    array([1.5, 0. ])
    """
    check_planar_grid(grid)
    return DistanceField(grid, border_is_wall).query(check_array("points", points, shape=(None, 2)),
                                                      check_positive("reach", reach))


class DistanceField:
    """Exact point-to-cell distances, with a Euclidean distance transform to skip far points.

    For a point in a cell whose centre is ``d`` from the nearest occupied centre, every obstacle
    square is at least ``d - sqrt(2) resolution`` away; only points where that bound is below
    ``reach`` need the exact search over the cells around them.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map.
    border_is_wall : bool
        Count the map's outside as an obstacle.
    """

    def __init__(self, grid: OccupancyGrid, border_is_wall: bool):
        self.grid, self.border_is_wall = grid, border_is_wall
        occupied = np.pad(grid.occupied, 1, constant_values=border_is_wall)
        if occupied.any():
            centre_distance = scipy.ndimage.distance_transform_edt(~occupied)[1:-1, 1:-1] * grid.resolution
            self.lower_bound = centre_distance - math.sqrt(2.0) * grid.resolution
        else:
            self.lower_bound = np.full(grid.shape, np.inf)

    def query(self, points: np.ndarray, reach: float) -> np.ndarray:
        """Distances (m, shape (N,)) from ``points`` (N, 2) to the nearest occupied square, capped at ``reach``."""
        cells = self.grid.world_to_cell(points)
        inside = self.grid.in_bounds(cells)
        near = ~inside
        near[inside] = self.lower_bound[cells[inside, 0], cells[inside, 1]] < reach
        out = np.full(len(points), reach)
        out[near] = self._search(points[near], cells[near], reach)
        return out

    def _search(self, points, cells, reach):
        grid = self.grid
        span = int(math.ceil(reach / grid.resolution)) + 1
        steps = np.arange(-span, span + 1)
        offsets = np.stack(np.meshgrid(steps, steps, indexing="ij"), -1).reshape(-1, 2)
        near = cells[:, None, :] + offsets[None, :, :]
        inside = np.all((near >= 0) & (near < np.array(grid.shape)), axis=2)
        blocked = np.full(inside.shape, self.border_is_wall)
        blocked[inside] = grid.occupied[near[inside][:, 0], near[inside][:, 1]]
        lower = grid.origin + near * grid.resolution
        gap = np.maximum(np.maximum(lower - points[:, None, :], points[:, None, :] - lower - grid.resolution), 0.0)
        dist = np.where(blocked, np.hypot(gap[..., 0], gap[..., 1]), np.inf).min(axis=1, initial=np.inf)
        return np.minimum(dist, reach)


def check_planar_grid(grid):
    """Raise :class:`~flatpilot.errors.InvalidInput` unless ``grid`` is a 2-D :class:`OccupancyGrid`.

    Parameters
    ----------
    grid : object
        What a caller passed as the map.
    """
    if not isinstance(grid, OccupancyGrid) or grid.dim != 2:
        raise InvalidInput(f"grid: expected a 2-D OccupancyGrid, got {type(grid).__name__}"
                           + (f" of dimension {grid.dim}" if isinstance(grid, OccupancyGrid) else ""))
