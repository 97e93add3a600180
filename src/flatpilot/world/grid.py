"""Occupancy grids in 2-D and 3-D, and the mapping between cells and world coordinates.

A grid's array is indexed ``occupied[i, j(, k)]`` with axis ``a`` along world axis ``a``.
Cell ``c`` covers ``origin + c * resolution <= x < origin + (c + 1) * resolution`` and its centre
is ``origin + (c + 0.5) * resolution``. For MovingAI maps (``origin = 0``, ``resolution = 1``)
the index is ``(x, y(, z))`` exactly as the map and scenario files write it.

Examples
--------
>>> import numpy as np
>>> grid = OccupancyGrid(np.zeros((4, 3), bool), resolution=0.5, origin=[1.0, 2.0])
>>> grid.cell_to_world([[0, 0], [3, 2]]).tolist()
[[1.25, 2.25], [2.75, 3.25]]
>>> grid.world_to_cell([[2.9, 2.1]]).tolist()
[[3, 0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["OccupancyGrid"]


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """Boolean occupancy on a regular grid.

    Parameters
    ----------
    occupied : array_like of bool, shape (nx, ny) or (nx, ny, nz)
        True where a cell is blocked: booleans, or integers that are all 0 or 1 (anything else,
        such as strings, floats or NaN, is refused rather than guessed).
    resolution : float, optional
        Cell edge length (m), default 1.
    origin : array_like, shape (d,), optional
        World coordinates of the lower corner of cell ``(0, ..., 0)`` (m), default zeros.
    """

    occupied: np.ndarray
    resolution: float = 1.0
    origin: np.ndarray | None = None

    def __post_init__(self):
        occ = np.ascontiguousarray(_occupancy(self.occupied))
        if occ.ndim not in (2, 3) or min(occ.shape) < 1:
            raise InvalidInput(f"occupied: expected a non-empty 2-D or 3-D array, got shape {occ.shape}")
        res = check_positive("resolution", self.resolution)
        origin = np.zeros(occ.ndim) if self.origin is None else check_array("origin", self.origin, shape=(occ.ndim,))
        object.__setattr__(self, "occupied", occ)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "origin", origin)

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.occupied.ndim

    @property
    def shape(self) -> tuple:
        """Cells per axis."""
        return self.occupied.shape

    @property
    def free(self) -> np.ndarray:
        """True where a cell is free, same shape as ``occupied``."""
        return ~self.occupied

    def cell_to_world(self, cells) -> np.ndarray:
        """Centres (m) of cells (N, d) -> (N, d)."""
        c = check_array("cells", cells, dtype=float)
        return self.origin + (c + 0.5) * self.resolution

    def world_to_cell(self, points) -> np.ndarray:
        """Index (N, d) of the cell containing each point (N, d) (m); may lie outside the grid."""
        p = check_array("points", points)
        return np.floor((p - self.origin) / self.resolution).astype(np.int64)

    def in_bounds(self, cells) -> np.ndarray:
        """Whether each cell index (N, d) lies inside the grid -> (N,) bool."""
        c = np.atleast_2d(np.asarray(cells, dtype=np.int64))
        return np.all((c >= 0) & (c < np.array(self.shape)), axis=1)

    def is_free(self, cells) -> np.ndarray:
        """Whether each cell (N, d) is inside the grid and free -> (N,) bool."""
        c = np.atleast_2d(np.asarray(cells, dtype=np.int64))
        ok = self.in_bounds(c)
        out = np.zeros(len(c), bool)
        out[ok] = ~self.occupied[tuple(c[ok].T)]
        return out

    def clearance(self) -> np.ndarray:
        """Distance (m) from each free cell centre to the nearest occupied cell centre; 0 on obstacles.

        Computed with ``scipy.ndimage.distance_transform_edt``; cells outside the grid do not
        count as obstacles. A grid without obstacles gets ``inf`` everywhere.
        """
        from scipy.ndimage import distance_transform_edt

        if not self.occupied.any():
            return np.full(self.shape, np.inf)
        return distance_transform_edt(~self.occupied) * self.resolution


def _occupancy(occupied) -> np.ndarray:
    """``occupied`` as a bool array: booleans as they are, integers only when every value is 0 or 1."""
    arr = np.asarray(occupied)
    if arr.dtype == bool:
        return arr
    if np.issubdtype(arr.dtype, np.integer):
        bad = (arr != 0) & (arr != 1)
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            raise InvalidInput(f"occupied: integer occupancy must be 0 (free) or 1 (blocked), got {arr[where]} "
                               f"at {where}")
        return arr.astype(bool)
    raise InvalidInput(f"occupied: expected booleans or integers 0 / 1, got dtype {arr.dtype} "
                       "(floats, NaN and strings have no unambiguous occupancy)")
