"""Jump Point Search on uniform-cost 8-connected 2-D grids without corner cutting.

JPS (Harabor & Grastien, AAAI 2011) returns the same optimal lengths as A* while expanding only
*jump points*: cells where an optimal path may have to turn. This is the variant for MovingAI's
no-corner-cutting rule: a diagonal step needs both side cells free, diagonal scans have no forced
neighbours, and a straight scan stops at a cell whose side neighbour is free while the cell behind
that neighbour is blocked. Between jump points the path is one straight or diagonal run, so its
cost is the octile distance.

Examples
--------
>>> import numpy as np
>>> occupied = np.zeros((64, 64), bool)
>>> occupied[30, 5:] = True
>>> a, j = astar(occupied, (2, 60), (60, 60)), jps(occupied, (2, 60), (60, 60))
>>> abs(a.cost - j.cost) < 1e-9, j.expansions < a.expansions
(True, True)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flatpilot.errors import InvalidInput
from flatpilot.planning._heap import heap_grow, heap_new, heap_pop, heap_push, priority
from flatpilot.planning.astar import astar, finish, max_expansions_value, validate_endpoints
from flatpilot.planning.grid_graph import GridGraph

__all__ = ["jps"]

_SQRT2 = np.sqrt(2.0)
_FOUND, _NO_PATH, _BUDGET = 0, 1, 2
_NONE = -1


def jps(grid, start, goal, *, max_expansions=None):
    """Shortest path on a uniform-cost 8-connected 2-D grid, without corner cutting.

    Parameters
    ----------
    grid : GridGraph, OccupancyGrid or array_like of bool (nx, ny)
        Arrays mean ``True`` = occupied. A :class:`GridGraph` must be 8-connected without
        corner cutting.
    start, goal : sequence of int, length 2
    max_expansions : int, optional
        Give up after this many jump-point expansions.

    Returns
    -------
    GridPath
        Same cost as :func:`astar`; ``cells`` is the full cell path, ``expansions`` counts jump
        points.
    """
    if not isinstance(grid, GridGraph) and np.ndim(getattr(grid, "occupied", grid)) != 2:
        raise InvalidInput("jps: needs an 8-connected 2-D grid without corner cutting")
    graph = grid if isinstance(grid, GridGraph) else GridGraph(grid, 8, False)
    if graph.dim != 2 or graph.connectivity != 8 or graph.corner_cutting:
        raise InvalidInput("jps: needs an 8-connected 2-D grid without corner cutting")
    budget = max_expansions_value(max_expansions)
    flat, failure = validate_endpoints(graph, start, goal)
    if failure is not None:
        return failure
    g, parent, state = graph.buffers()
    code, expansions, cost, path = _jps_kernel(graph.free, graph.strides[0], flat[0], flat[1], budget,
                                               g, parent, state, graph.next_query())
    return finish(graph, code, expansions, cost, path, "JPS")


@njit(cache=True)
def _octile(a, b, sx):
    ax, ay = a // sx, a % sx
    bx, by = b // sx, b % sx
    dx, dy = abs(ax - bx), abs(ay - by)
    return max(dx, dy) + (_SQRT2 - 1.0) * min(dx, dy)


@njit(cache=True)
def _jump_straight(free, node, step, side, goal):
    """Scan from ``node`` along ``step``; the first jump point, or -1."""
    while True:
        node += step
        if free[node] == 0:
            return _NONE
        if node == goal:
            return node
        if (free[node + side] and not free[node - step + side]) or (free[node - side] and not free[node - step - side]):
            return node


@njit(cache=True)
def _jump_diagonal(free, node, step_x, step_y, goal):
    """Scan diagonally; stops where a straight scan finds a jump point. The first jump point, or -1."""
    while True:
        if free[node + step_x] == 0 or free[node + step_y] == 0:
            return _NONE
        node += step_x + step_y
        if free[node] == 0:
            return _NONE
        if node == goal:
            return node
        if _jump_straight(free, node, step_x, step_y, goal) != _NONE or _jump_straight(free, node, step_y, step_x, goal) != _NONE:
            return node


@njit(cache=True)
def _jump(free, node, dx, dy, sx, goal):
    if dx != 0 and dy != 0:
        return _jump_diagonal(free, node, dx * sx, dy, goal)
    if dx != 0:
        return _jump_straight(free, node, dx * sx, 1, goal)
    return _jump_straight(free, node, dy, sx, goal)


@njit(cache=True)
def _successor_directions(free, node, px, py, sx, out):
    """Directions to scan from ``node`` reached moving ``(px, py)`` (0, 0 for the start); count."""
    count = 0
    if px == 0 and py == 0:
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx != 0 or dy != 0:
                    out[count, 0], out[count, 1] = dx, dy
                    count += 1
        return count
    if px != 0 and py != 0:
        out[0, 0], out[0, 1] = px, 0
        out[1, 0], out[1, 1] = 0, py
        out[2, 0], out[2, 1] = px, py
        return 3
    # Straight arrival: ahead, and on each side with a blocked cell behind it, the side cell
    # and the forward diagonal (the forced neighbours).
    out[0, 0], out[0, 1] = px, py
    count = 1
    side = 1 if px != 0 else sx
    step = px * sx + py
    for sign in (1, -1):
        if free[node + sign * side] and not free[node - step + sign * side]:
            bx, by = (0, sign) if px != 0 else (sign, 0)
            out[count, 0], out[count, 1] = bx, by
            out[count + 1, 0], out[count + 1, 1] = px + bx, py + by
            count += 2
    return count


@njit(cache=True)
def _jps_kernel(free, sx, start, goal, budget, g, parent, state, query):
    reached, expanded = 2 * query, 2 * query + 1
    heap = heap_new(1024)
    directions = np.empty((8, 2), np.int64)
    g[start] = 0.0
    parent[start] = start
    state[start] = reached
    size = heap_push(heap, 0, 0, start)
    expansions = 0
    while size > 0:
        node, size = heap_pop(heap, size)
        if state[node] == expanded:
            continue
        state[node] = expanded
        if node == goal:
            return _FOUND, expansions, g[goal], _expand_path(parent, start, goal, sx)
        if expansions == budget:
            return _BUDGET, expansions, np.inf, np.empty(0, np.int64)
        expansions += 1
        px = py = 0
        if node != start:
            delta_x = node // sx - parent[node] // sx
            delta_y = node % sx - parent[node] % sx
            px, py = np.sign(delta_x), np.sign(delta_y)
        count = _successor_directions(free, node, px, py, sx, directions)
        for k in range(count):
            jp = _jump(free, node, directions[k, 0], directions[k, 1], sx, goal)
            if jp == _NONE or state[jp] == expanded:
                continue
            g_new = g[node] + _octile(node, jp, sx)
            if state[jp] == reached and g_new >= g[jp]:
                continue
            state[jp] = reached
            g[jp] = g_new
            parent[jp] = node
            h = _octile(jp, goal, sx)
            if size == heap.shape[0]:
                heap = heap_grow(heap)
            size = heap_push(heap, size, priority(g_new + h, h), jp)
    return _NO_PATH, expansions, np.inf, np.empty(0, np.int64)


@njit(cache=True)
def _expand_path(parent, start, goal, sx):
    """Every cell from start to goal, filling the straight and diagonal runs between jump points."""
    count = 1
    node = goal
    while node != start:
        prev = parent[node]
        count += max(abs(node // sx - prev // sx), abs(node % sx - prev % sx))
        node = prev
    path = np.empty(count, np.int64)
    i = count - 1
    node = goal
    path[i] = node
    while node != start:
        prev = parent[node]
        step = np.sign(prev // sx - node // sx) * sx + np.sign(prev % sx - node % sx)
        while node != prev:
            node += step
            i -= 1
            path[i] = node
    return path
