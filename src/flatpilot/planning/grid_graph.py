"""The graph a grid search runs on: free cells, the legal moves and their costs.

Moves go from a cell to a neighbour whose index differs by at most 1 on each axis:

====================  ===================================  ===============================
connectivity          moves                                costs (cells)
====================  ===================================  ===============================
4 (2-D), 6 (3-D)      along one axis                       1
8 (2-D), 18 (3-D)     along one or two axes                1, sqrt 2
26 (3-D)              along one, two or three axes         1, sqrt 2, sqrt 3
====================  ===================================  ===============================

Without corner cutting (the default, MovingAI's rule) a move is legal only if every cell of its
bounding box is free: a 2-D diagonal needs both side cells, a 3-D corner move the 6 cells between.
With ``corner_cutting=True`` a move only needs its target free. Cells outside the grid are
blocked. The heuristics are the obstacle-free distances of the same move set (octile and its
3-D analogue), hence consistent: A* returns exact optima (improvements below 1e-9 cell are
ignored, see :mod:`flatpilot.planning.astar`).

Examples
--------
>>> import numpy as np
>>> graph = GridGraph(np.zeros((5, 5), bool))
>>> graph.connectivity, graph.move_count
(8, 8)
>>> round(float(graph.heuristic_distance((0, 0), (4, 2))), 6)
4.828427
"""

from __future__ import annotations

import itertools

import numpy as np
from numba import njit

from flatpilot.errors import InvalidInput
from flatpilot.planning.dead_ends import peel
from flatpilot.world.grid import OccupancyGrid

__all__ = ["GridGraph"]

_HEURISTIC_ZERO, _HEURISTIC_MANHATTAN, _HEURISTIC_OCTILE, _HEURISTIC_18 = 0, 1, 2, 3
_CONNECTIVITY = {2: {4: 1, 8: 2}, 3: {6: 1, 18: 2, 26: 3}}


class GridGraph:
    """Free cells of an occupancy grid as a search graph, with reusable search buffers.

    Parameters
    ----------
    grid : OccupancyGrid or array_like of bool, shape (nx, ny) or (nx, ny, nz)
        An array means ``True`` = occupied, resolution 1, origin 0.
    connectivity : int, optional
        4 or 8 in 2-D (default 8); 6, 18 or 26 in 3-D (default 26).
    corner_cutting : bool, optional
        Allow moves whose bounding box touches an occupied cell (default False).
    prune_dead_ends : bool, optional
        Find the dead-end trees once (:mod:`flatpilot.planning.dead_ends`) so that searches
        walk them instead of expanding them (default True). Costs are the same either way; set
        False to see textbook expansion counts.
    landmarks : int, optional
        Number of landmarks for A*'s heuristic (default 0: the obstacle-free distance alone).
        Each costs one Dijkstra over the map when the graph is built and 8 bytes per cell; on
        maps where obstacles make paths much longer than the obstacle-free distance, 8
        landmarks cut A*'s expansions several times (see :mod:`flatpilot.planning.landmarks`).

    Attributes
    ----------
    move_mask : ndarray of uint, shape (padded cells,)
        Bit ``m`` set when move ``m`` is legal from the cell.
    core_moves, exit, depth : ndarray, shape (padded cells,)
        The moves searched and the dead-end trees (see :func:`~flatpilot.planning.dead_ends.peel`);
        without pruning ``core_moves`` is ``move_mask`` and there are no trees.
    landmark_distances : ndarray of float, shape (padded cells, landmarks)
        Distance (cells) from each landmark to each core cell, ``inf`` where unreachable.

    Notes
    -----
    The buffers make repeated queries cheap; one graph must not serve two searches at once.
    """

    def __init__(self, grid, connectivity: int | None = None, corner_cutting: bool = False,
                 prune_dead_ends: bool = True, landmarks: int = 0):
        self.grid = grid if isinstance(grid, OccupancyGrid) else OccupancyGrid(grid)
        dim = self.grid.dim
        connectivity = (8 if dim == 2 else 26) if connectivity is None else int(connectivity)
        if connectivity not in _CONNECTIVITY[dim]:
            raise InvalidInput(f"connectivity: {dim}-D grids allow {sorted(_CONNECTIVITY[dim])}, got {connectivity}")
        self.connectivity = connectivity
        self.corner_cutting = bool(corner_cutting)
        self.dim = dim
        padded = _padded_free(self.grid.occupied)
        shape = padded.shape
        self.free = padded.ravel()
        self.strides = np.array([shape[1] * shape[2], shape[2], 1], np.int64)
        self._build_moves(_CONNECTIVITY[dim][connectivity])
        mask_type = np.uint8 if self.move_count <= 8 else np.uint32
        self.move_mask = _legal_move_masks(self.free, self.offsets, self.required, self.required_count,
                                           np.zeros(self.free.size, mask_type))
        index_type = np.int32 if self.free.size < 2**31 else np.int64
        self.exit = np.full(self.free.size, -1, index_type)
        if prune_dead_ends:
            self.core_moves, self.exit, self.depth = peel(self.move_mask, self.offsets, self.exit)
        else:
            self.core_moves, self.depth = self.move_mask, np.zeros(self.free.size, np.int32)
        self._g = np.empty(self.free.size)
        self._parent = np.empty(self.free.size, index_type)
        self._state = np.zeros(self.free.size, np.int32)
        self._query = 0
        self.jump_tables = None  # built by the first Jump Point Search on this graph
        self.landmark_distances = np.zeros((self.free.size, 0))
        if landmarks:
            from flatpilot.planning.landmarks import farthest_landmarks  # it searches this graph

            self.landmark_distances = farthest_landmarks(self, landmarks)

    @property
    def move_count(self) -> int:
        """Number of move directions (the connectivity)."""
        return len(self.offsets)

    def _build_moves(self, max_axes: int) -> None:
        steps = [d for d in itertools.product((-1, 0, 1), repeat=self.dim) if 0 < np.count_nonzero(d) <= max_axes]
        offsets, costs, required = [], [], []
        self.deltas = np.zeros((len(steps), 3), np.int64)
        for m, d in enumerate(steps):
            d3 = np.array(d + (0,) * (3 - self.dim))
            self.deltas[m] = d3
            offsets.append(int(d3 @ self.strides))
            costs.append(float(np.sqrt(np.count_nonzero(d3))))
            box = [] if self.corner_cutting else [
                int(np.array(e) @ self.strides)
                for e in itertools.product(*[(0, s) if s else (0,) for s in d3])
                if any(e) and tuple(e) != tuple(d3)
            ]
            required.append(box)
        width = max(1, max(len(r) for r in required))
        self.offsets = np.array(offsets, np.int64)
        self.costs = np.array(costs)
        self.required = np.zeros((len(offsets), width), np.int64)
        self.required_count = np.array([len(r) for r in required], np.int64)
        for m, r in enumerate(required):
            self.required[m, : len(r)] = r
        self.heuristic_kind = {1: _HEURISTIC_MANHATTAN, 2: _HEURISTIC_OCTILE if self.dim == 2 else _HEURISTIC_18,
                               3: _HEURISTIC_OCTILE}[max_axes]

    def heuristic_distance(self, a, b) -> float:
        """Obstacle-free shortest distance (cells) between two cells under this move set."""
        d = sorted(np.abs(np.subtract(a, b)).tolist() + [0] * (3 - self.dim), reverse=True)
        return _free_distance(self.heuristic_kind, *d)

    def flat_index(self, cell) -> int:
        """Index of a cell in the padded, flattened arrays."""
        return sum((int(v) + 1) * int(s) for v, s in zip(cell, self.strides))

    def cells_from_flat(self, flat: np.ndarray) -> np.ndarray:
        """Cell indices (K, d) of flat indices (K,)."""
        return _cells_of(flat, self.strides[0], self.strides[1], self.dim)

    def next_query(self) -> int:
        """A fresh stamp for the search buffers: during query ``q`` a cell's state is ``2 q`` once
        reached (its ``g`` and parent valid) and ``2 q + 1`` once expanded; older values mean
        untouched. Resets the states when the counter would overflow."""
        self._query += 1
        if 2 * self._query + 1 >= np.iinfo(np.int32).max:
            self._state[:] = 0
            self._query = 1
        return self._query

    def buffers(self):
        """Reusable ``g`` (cells), ``parent`` (flat index) and ``state`` arrays, one entry per padded cell."""
        return self._g, self._parent, self._state


@njit(cache=True)
def _legal_move_masks(free, offsets, required, required_count, mask):
    """Fill ``mask`` (zeros, one entry per cell): bit ``m`` of ``mask[n]`` set when move ``m``
    from free cell ``n`` is legal; returns it."""
    for node in range(free.size):
        if free[node] == 0:
            continue
        bits = 0
        for m in range(offsets.size):
            nb = node + offsets[m]
            if nb < 0 or nb >= free.size or free[nb] == 0:
                continue
            legal = True
            for k in range(required_count[m]):
                if free[node + required[m, k]] == 0:
                    legal = False
                    break
            if legal:
                bits |= 1 << m
        mask[node] = bits
    return mask


@njit(cache=True, inline="always")
def cell_of(node, s0, s1, inv0, inv1):
    """Cell indices ``(x, y, z)`` of a flat index, for strides ``s0, s1`` (and ``inv = 1 / s``):
    a multiplication instead of two integer divisions; exact while ``node < 2**50``."""
    x = np.int64((node + 0.5) * inv0)
    rest = node - x * s0
    y = np.int64((rest + 0.5) * inv1)
    return x, y, rest - y * s1


@njit(cache=True)
def _cells_of(flat, s0, s1, dim):
    """Unpadded cell indices (K, dim) of padded flat indices (K,) with strides ``s0, s1, 1``."""
    cells = np.empty((flat.size, dim), np.int64)
    inv0, inv1 = 1.0 / s0, 1.0 / s1
    for k in range(flat.size):
        x, y, z = cell_of(flat[k], s0, s1, inv0, inv1)
        cells[k, 0], cells[k, 1] = x - 1, y - 1
        if dim == 3:
            cells[k, 2] = z - 1
    return cells


@njit(cache=True)
def walk_length(flat, s0, s1):
    """Length (cells) of a walk of neighbouring flat cells, strides ``s0, s1, 1``: each step
    costs the square root of the number of axes it changes."""
    inv0, inv1 = 1.0 / s0, 1.0 / s1
    total = 0.0
    for k in range(1, flat.size):
        ax, ay, az = cell_of(flat[k - 1], s0, s1, inv0, inv1)
        bx, by, bz = cell_of(flat[k], s0, s1, inv0, inv1)
        total += np.sqrt((ax != bx) + (ay != by) + (az != bz))
    return total


def _padded_free(occupied: np.ndarray) -> np.ndarray:
    if occupied.ndim == 2:
        free = np.zeros((occupied.shape[0] + 2, occupied.shape[1] + 2, 1), np.uint8)
        free[1:-1, 1:-1, 0] = ~occupied
    else:
        free = np.zeros(tuple(s + 2 for s in occupied.shape), np.uint8)
        free[1:-1, 1:-1, 1:-1] = ~occupied
    return free


def _free_distance(kind: int, d1: int, d2: int, d3: int) -> float:
    """Python twin of the compiled heuristic, for documentation and tests."""
    if kind == _HEURISTIC_ZERO:
        return 0.0
    if kind == _HEURISTIC_MANHATTAN:
        return float(d1 + d2 + d3)
    if kind == _HEURISTIC_OCTILE:
        return d1 + (np.sqrt(2) - 1) * d2 + (np.sqrt(3) - np.sqrt(2)) * d3
    if d1 >= d2 + d3:
        return np.sqrt(2) * (d2 + d3) + (d1 - d2 - d3)
    total = d1 + d2 + d3
    return np.sqrt(2) * (total // 2) + total % 2
