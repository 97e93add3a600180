"""A*, weighted A* and Dijkstra on 2-D and 3-D occupancy grids, compiled with numba.

With ``weight = 1`` the heuristic (see :mod:`flatpilot.planning.grid_graph`) is consistent, so
the search takes nodes in non-decreasing ``f`` and its open list is a bucket queue
(:mod:`flatpilot.planning._buckets`): O(1) per push and pop. Inside a bucket (1/64 cell of ``f``)
the order is last in, first out, which follows ties in ``f`` depth first, towards the goal; a
node reached again more cheaply is queued again, even if it was expanded; and once the goal is
reached the search finishes the goal's bucket, expanding only nodes with ``f`` below the goal's
cost. The returned cost is therefore the exact optimum (improvements below 1e-9 cell are
ignored, so that sums of 1, sqrt 2 and sqrt 3 taken in another order do not count as better).
Dijkstra is the same loop with a zero heuristic.

Every search first walks start and goal up their dead-end trees
(:mod:`flatpilot.planning.dead_ends`) and searches only the graph's core between the tops; a
:class:`GridGraph` built with ``landmarks`` raises A*'s heuristic with stored distances
(:mod:`flatpilot.planning.landmarks`), still consistent, so still exact.

``weight = w > 1`` makes the heuristic inconsistent; that search keeps a binary heap of
``(f, h)`` (ties to the deeper node), expands each node once and returns a path at most ``w``
times the optimum, usually after fewer expansions.

Examples
--------
>>> import numpy as np
>>> occupied = np.zeros((5, 5), bool)
>>> occupied[2, :4] = True                     # a wall at x = 2 with a gap at y = 4
>>> result = astar(occupied, (0, 0), (4, 0))
>>> result.status.name, round(result.cost, 4), len(result.cells)
('FOUND', 10.8284, 11)
>>> abs(dijkstra(occupied, (0, 0), (4, 0)).cost - result.cost) < 1e-9   # equal up to rounding
True
>>> astar(occupied, (0, 0), (2, 0)).status.name
'INVALID_GOAL'
"""

from __future__ import annotations

import operator

import numpy as np
from numba import njit

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.planning._buckets import (bucket_empty, bucket_of, queue_grown, queue_length, queue_new, queue_pop,
                                        queue_push, queue_room)
from flatpilot.planning._heap import heap_grow, heap_new, heap_pop, heap_push, priority
from flatpilot.planning.dead_ends import tree_walks
from flatpilot.planning.grid_graph import GridGraph, cell_of, walk_length
from flatpilot.planning.result import GridPath, PlanStatus

__all__ = ["astar", "dijkstra", "distances"]

_SQRT2, _SQRT3 = np.sqrt(2.0), np.sqrt(3.0)
_FOUND, _NO_PATH, _BUDGET = 0, 1, 2
_IMPROVEMENT = 1e-9  # cells: a smaller decrease of g is rounding, not a better path


def astar(grid, start, goal, *, connectivity=None, corner_cutting=False, weight=1.0, max_expansions=None) -> GridPath:
    """Shortest path between two cells with A* (exact for ``weight = 1``).

    Parameters
    ----------
    grid : GridGraph, OccupancyGrid or array_like of bool (nx, ny) or (nx, ny, nz)
        Arrays mean ``True`` = occupied. A :class:`GridGraph` is reused as is (fastest for
        many queries) and its connectivity wins over the keyword arguments.
    start, goal : sequence of int, length d
        Cell indices.
    connectivity : int, optional
        4/8 (2-D, default 8) or 6/18/26 (3-D, default 26).
    corner_cutting : bool, optional
        Allow moves that touch an occupied cell of their bounding box (default False).
    weight : float, optional
        Heuristic inflation ``w >= 1``; the cost is then at most ``w`` times the optimum.
    max_expansions : int, optional
        Give up with ``BUDGET_EXHAUSTED`` after this many expansions.

    Returns
    -------
    GridPath
        ``cells`` (K, d), ``points`` (K, d) cell centres (m), ``cost`` (m), ``expansions``.
    """
    weight = check_positive("weight", weight)
    if weight < 1.0:
        raise InvalidInput(f"weight: must be >= 1 (a smaller weight is not faster and still exact), got {weight}")
    graph = _as_graph(grid, connectivity, corner_cutting)
    return _search(graph, start, goal, graph.heuristic_kind, weight, max_expansions)


def dijkstra(grid, start, goal, *, connectivity=None, corner_cutting=False, max_expansions=None) -> GridPath:
    """Shortest path between two cells with Dijkstra's algorithm (A* with a zero heuristic).

    Parameters
    ----------
    grid : GridGraph, OccupancyGrid or array_like of bool (nx, ny) or (nx, ny, nz)
        As for :func:`astar`.
    start, goal : sequence of int, length d
        Cell indices.
    connectivity : int, optional
        4/8 (2-D, default 8) or 6/18/26 (3-D, default 26).
    corner_cutting : bool, optional
        Allow moves that touch an occupied cell of their bounding box (default False).
    max_expansions : int, optional
        Give up with ``BUDGET_EXHAUSTED`` after this many expansions.

    Returns
    -------
    GridPath
    """
    graph = _as_graph(grid, connectivity, corner_cutting)
    return _search(graph, start, goal, 0, 1.0, max_expansions)


def distances(grid, source, *, connectivity=None, corner_cutting=False) -> np.ndarray:
    """Shortest-path distance from one cell to every cell (Dijkstra over the whole graph).

    Parameters
    ----------
    grid : GridGraph, OccupancyGrid or array_like of bool (nx, ny) or (nx, ny, nz)
        As for :func:`astar`.
    source : sequence of int, length d
        A free cell.
    connectivity : int, optional
        4/8 (2-D, default 8) or 6/18/26 (3-D, default 26).
    corner_cutting : bool, optional
        Allow moves that touch an occupied cell of their bounding box (default False).

    Returns
    -------
    ndarray of float, shape of the grid
        Distances (m); ``inf`` for occupied and unreachable cells.

    Examples
    --------
    >>> import numpy as np
    >>> occupied = np.zeros((3, 4), bool)
    >>> occupied[1, :3] = True
    >>> distances(occupied, (0, 0), connectivity=4)
    array([[ 0.,  1.,  2.,  3.],
           [inf, inf, inf,  4.],
           [ 8.,  7.,  6.,  5.]])
    """
    graph = _as_graph(grid, connectivity, corner_cutting)
    flat, why = _free_cell(graph, "source", source)
    if why:
        raise InvalidInput(why)
    padded = flat_distances(graph, graph.move_mask, flat).reshape(tuple(s + 2 for s in graph.grid.shape))
    inner = padded[(slice(1, -1),) * graph.dim]
    return inner * graph.grid.resolution


def flat_distances(graph: GridGraph, moves: np.ndarray, source: int) -> np.ndarray:
    """Distances (cells) from flat cell ``source`` to every padded cell over ``moves`` (a move
    mask of ``graph``); ``inf`` where unreachable."""
    g, parent, state = graph.buffers()
    query = graph.next_query()
    _exact_kernel(moves, graph.strides, graph.offsets, graph.deltas, graph.costs, 0, graph.landmark_distances[:, :0],
                  source, -1, -1, g, parent, state, query)
    return np.where(state == 2 * query, g, np.inf)


def _as_graph(grid, connectivity, corner_cutting) -> GridGraph:
    return grid if isinstance(grid, GridGraph) else GridGraph(grid, connectivity, corner_cutting)


def validate_endpoints(graph: GridGraph, start, goal):
    """Flat indices of start and goal, or the failure result that explains why not."""
    cells = []
    for name, cell, status in (("start", start, PlanStatus.INVALID_START), ("goal", goal, PlanStatus.INVALID_GOAL)):
        flat, why = _free_cell(graph, name, cell)
        if why:
            return None, GridPath.failure(status, graph.dim, why)
        cells.append(flat)
    return cells, None


def _free_cell(graph: GridGraph, name: str, cell) -> tuple[int, str]:
    """The flat index of a cell and ``""``, or ``-1`` and why it is not a free cell of the grid."""
    index = _cell_index(name, cell, graph.dim)
    if not all(0 <= v < n for v, n in zip(index, graph.grid.shape)):
        return -1, f"{name} {list(index)} is outside the grid {graph.grid.shape}"
    if graph.grid.occupied[index]:
        return -1, f"{name} {list(index)} is an occupied cell"
    return graph.flat_index(index), ""


def _cell_index(name: str, cell, dim: int) -> tuple:
    """``cell`` as a tuple of ``dim`` Python ints; integers only (a float index is an error)."""
    try:
        index = tuple(operator.index(v) for v in cell)
    except TypeError:
        index = ()
    if len(index) != dim or isinstance(cell, (str, bytes)):
        raise InvalidInput(f"{name}: expected {dim} integer cell indices, got {cell!r}")
    return index


def max_expansions_value(max_expansions) -> int:
    if max_expansions is None:
        return -1
    if int(max_expansions) != max_expansions or max_expansions < 1:
        raise InvalidInput(f"max_expansions: expected a positive integer, got {max_expansions!r}")
    return int(max_expansions)


def finish(graph: GridGraph, code: int, expansions: int, cost: float, flat_path: np.ndarray, what: str) -> GridPath:
    """Turn a kernel's answer into a :class:`GridPath`."""
    if code == _NO_PATH:
        return GridPath.failure(PlanStatus.NO_PATH, graph.dim, f"{what}: the goal is not reachable", expansions)
    if code == _BUDGET:
        return GridPath.failure(PlanStatus.BUDGET_EXHAUSTED, graph.dim, f"{what}: stopped after {expansions} expansions", expansions)
    cells = graph.cells_from_flat(flat_path)
    grid = graph.grid
    points = grid.origin + (cells + 0.5) * grid.resolution
    return GridPath(PlanStatus.FOUND, cells, points, cost * grid.resolution, expansions, f"{what}: found")


def _search(graph: GridGraph, start, goal, heuristic_kind: int, weight: float, max_expansions) -> GridPath:
    budget = max_expansions_value(max_expansions)
    flat, failure = validate_endpoints(graph, start, goal)
    if failure is not None:
        return failure

    def core_search(top_start, top_goal):
        g, parent, state = graph.buffers()
        moves = (graph.core_moves, graph.strides, graph.offsets, graph.deltas, graph.costs, heuristic_kind)
        if weight == 1.0:
            landmarks = graph.landmark_distances if heuristic_kind else graph.landmark_distances[:, :0]
            code, expansions, _, path = _exact_kernel(*moves, landmarks, top_start, top_goal, budget, g, parent, state,
                                                      graph.next_query())
        else:
            code, expansions, _, path = _weighted_kernel(*moves, weight, top_start, top_goal, budget, g, parent, state,
                                                         graph.next_query())
        return code, expansions, path

    return search_through_core(graph, flat[0], flat[1], core_search, "dijkstra" if heuristic_kind == 0 else "A*")


def search_through_core(graph: GridGraph, start: int, goal: int, core_search, what: str) -> GridPath:
    """Walk start and goal up their dead-end trees and search the core between the tops.

    ``core_search(top_start, top_goal)`` returns ``(code, expansions, flat path)`` of a search
    on the graph's core; it is not called when the path lies within one tree or cannot exist.
    """
    up_start, up_goal, met = tree_walks(graph.exit, graph.depth, start, goal)
    if met:  # both in one dead-end tree: its path is the only simple one
        return _found(graph, np.concatenate((up_start, up_goal[-2::-1])), 0, what)
    top_start, top_goal = up_start[-1], up_goal[-1]
    if graph.core_moves[top_start] == 0 or graph.core_moves[top_goal] == 0:
        return finish(graph, _NO_PATH, 0, np.inf, np.empty(0, np.int64), what)  # a tree of its own
    code, expansions, core = core_search(top_start, top_goal)
    if code != _FOUND:
        return finish(graph, code, expansions, np.inf, core, what)
    return _found(graph, np.concatenate((up_start[:-1], core, up_goal[-2::-1])), expansions, what)


def _found(graph: GridGraph, flat_path: np.ndarray, expansions: int, what: str) -> GridPath:
    cost = walk_length(flat_path, graph.strides[0], graph.strides[1])
    return finish(graph, _FOUND, expansions, cost, flat_path, what)


@njit(cache=True)
def free_distance(kind, ax, ay, az):
    """Obstacle-free distance (cells) for absolute index differences; see ``grid_graph``."""
    if kind == 0:
        return 0.0
    if kind == 1:
        return float(ax + ay + az)
    d1 = max(ax, ay, az)  # sorted without branches: d1 >= d2 >= d3
    d3 = min(ax, ay, az)
    d2 = ax + ay + az - d1 - d3
    if kind == 2:
        return d1 + (_SQRT2 - 1.0) * d2 + (_SQRT3 - _SQRT2) * d3
    if d1 >= d2 + d3:
        return _SQRT2 * (d2 + d3) + (d1 - d2 - d3)
    total = d1 + d2 + d3
    return _SQRT2 * (total // 2) + total % 2


@njit(cache=True)
def landmark_columns(landmarks, goal):
    """The landmarks that reach ``goal`` (columns of ``landmarks``) and their distances to it."""
    columns, to_goal = np.empty(landmarks.shape[1], np.int64), np.empty(landmarks.shape[1])
    count = 0
    for k in range(landmarks.shape[1] if goal >= 0 else 0):
        if landmarks[goal, k] < np.inf:
            columns[count], to_goal[count] = k, landmarks[goal, k]
            count += 1
    return columns[:count], to_goal[:count]


@njit(cache=True, inline="always")
def heuristic(kind, ax, ay, az, landmarks, node, columns, to_goal):
    """Lower bound on the cost to the goal (cells): the obstacle-free distance for absolute index
    differences ``ax, ay, az``, raised by the landmarks' triangle inequality
    ``|d(L, goal) - d(L, node)|`` (consistent, as each term is)."""
    h = free_distance(kind, ax, ay, az)
    for k in range(columns.size):
        h = max(h, abs(to_goal[k] - landmarks[node, columns[k]]))
    return h


@njit(cache=True)
def trace_back(parent, start, goal):
    """Flat indices from start to goal following ``parent`` links."""
    count = 1
    node = goal
    while node != start:
        node = parent[node]
        count += 1
    path = np.empty(count, np.int64)
    node = goal
    for i in range(count - 1, -1, -1):
        path[i] = node
        node = parent[node]
    return path


@njit(cache=True)
def _exact_kernel(move_mask, strides, offsets, deltas, costs, kind, landmarks, start, goal, budget, g, parent, state,
                  query):
    s0, s1 = strides[0], strides[1]
    inv0, inv1 = 1.0 / s0, 1.0 / s1
    gx, gy, gz = cell_of(goal, s0, s1, inv0, inv1)
    columns, to_goal = landmark_columns(landmarks, goal)
    reached = 2 * query
    head, entries, entry_g, counters = queue_new(4096)
    g[start] = 0.0
    parent[start] = start
    state[start] = reached
    x0, y0, z0 = cell_of(start, s0, s1, inv0, inv1)
    h = heuristic(kind, abs(x0 - gx), abs(y0 - gy), abs(z0 - gz), landmarks, start, columns, to_goal)
    bucket = bucket_of(h)
    queue_push(head, entries, entry_g, counters, bucket, start, 0.0)
    best = np.inf  # the goal's cost once reached; the search then finishes the goal's bucket
    expansions = 0
    n_moves = offsets.size
    while queue_length(counters) > 0:
        if bucket_empty(head, bucket):
            if best < np.inf:
                break
            bucket += 1
            continue
        node, g_node = queue_pop(head, entries, entry_g, counters, bucket)
        if g_node != g[node]:
            continue  # reached again more cheaply since this entry was queued
        x0, y0, z0 = cell_of(node, s0, s1, inv0, inv1)
        if best < np.inf and g_node + heuristic(kind, abs(x0 - gx), abs(y0 - gy), abs(z0 - gz), landmarks, node,
                                                columns, to_goal) >= best - _IMPROVEMENT:
            continue
        if node == goal:
            best = g_node
            continue
        if expansions == budget:
            return _BUDGET, expansions, np.inf, np.empty(0, np.int64)
        expansions += 1
        if queue_room(entries, counters) < n_moves:
            entries, entry_g = queue_grown(entries, entry_g)
        bits = move_mask[node]
        for m in range(n_moves):
            if not (bits >> m) & 1:
                continue
            nb = node + offsets[m]
            g_new = g_node + costs[m]
            if state[nb] == reached and g_new >= g[nb] - _IMPROVEMENT:
                continue
            state[nb] = reached
            g[nb] = g_new
            parent[nb] = node
            f = g_new + heuristic(kind, abs(x0 + deltas[m, 0] - gx), abs(y0 + deltas[m, 1] - gy),
                                  abs(z0 + deltas[m, 2] - gz), landmarks, nb, columns, to_goal)
            # f >= the popped node's f in exact arithmetic; max() keeps rounding from wrapping the ring
            queue_push(head, entries, entry_g, counters, max(bucket_of(f), bucket), nb, g_new)
    if best < np.inf:
        return _FOUND, expansions, best, trace_back(parent, start, goal)
    return _NO_PATH, expansions, np.inf, np.empty(0, np.int64)


@njit(cache=True)
def _weighted_kernel(move_mask, strides, offsets, deltas, costs, kind, weight, start, goal, budget, g, parent, state,
                     query):
    s0, s1 = strides[0], strides[1]
    gx = goal // s0
    gy = (goal - gx * s0) // s1
    gz = goal - gx * s0 - gy * s1
    reached, expanded = 2 * query, 2 * query + 1
    heap = heap_new(4096)
    g[start] = 0.0
    parent[start] = start
    state[start] = reached
    size = heap_push(heap, 0, 0, start)
    expansions = 0
    n_moves = offsets.size
    while size > 0:
        node, size = heap_pop(heap, size)
        if state[node] == expanded:
            continue
        state[node] = expanded
        if node == goal:
            return _FOUND, expansions, g[goal], trace_back(parent, start, goal)
        if expansions == budget:
            return _BUDGET, expansions, np.inf, np.empty(0, np.int64)
        expansions += 1
        g_node = g[node]
        bits = move_mask[node]
        x0 = node // s0
        y0 = (node - x0 * s0) // s1
        z0 = node - x0 * s0 - y0 * s1
        for m in range(n_moves):
            if not (bits >> m) & 1:
                continue
            nb = node + offsets[m]
            nb_state = state[nb]
            if nb_state == expanded:
                continue
            g_new = g_node + costs[m]
            if nb_state == reached and g_new >= g[nb]:
                continue
            state[nb] = reached
            g[nb] = g_new
            parent[nb] = node
            h = weight * free_distance(kind, abs(x0 + deltas[m, 0] - gx), abs(y0 + deltas[m, 1] - gy),
                                       abs(z0 + deltas[m, 2] - gz))
            if size == heap.shape[0]:
                heap = heap_grow(heap)
            size = heap_push(heap, size, priority(g_new + h, h), nb)
    return _NO_PATH, expansions, np.inf, np.empty(0, np.int64)
