"""Jump Point Search on uniform-cost 8-connected 2-D grids without corner cutting.

JPS (Harabor & Grastien, AAAI 2011) returns the same optimal lengths as A* while expanding only
*jump points*: cells where an optimal path may have to turn. This is the variant for MovingAI's
no-corner-cutting rule: a diagonal step needs both side cells free, diagonal scans have no forced
neighbours, and a straight scan stops at a cell whose side neighbour is free while the cell behind
that neighbour is blocked. Between jump points the path is one straight or diagonal run, so its
cost is the octile distance.

Scans are answered in O(1) from tables built once per graph (:func:`jump_tables`, O(cells)), as
in JPS+ (Harabor & Grastien, ICAPS 2014): for each cell and straight direction, the distance to
the next cell with a forced neighbour or the length of the free run; for each cell and diagonal
direction, the distance to the next diagonal cell whose straight scans find such a cell, or the
length of the diagonal run. The goal is checked against the runs at query time: it can only lie
on a straight run from the one diagonal cell in its row or the one in its column.

Examples
--------
>>> import numpy as np
>>> from flatpilot.planning import astar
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
from flatpilot.planning.astar import max_expansions_value, search_through_core, validate_endpoints
from flatpilot.planning.grid_graph import GridGraph, cell_of

__all__ = ["jps"]

_SQRT2 = np.sqrt(2.0)
_FOUND, _NO_PATH, _BUDGET = 0, 1, 2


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

    Notes
    -----
    Like :func:`astar`, JPS walks the graph's dead-end trees and searches only its core: the
    jump tables are those of the grid whose free cells are the core's. In 2-D without corner
    cutting that grid has the same moves between core cells (a free side cell of a diagonal
    move between two core cells has two neighbours that stay, so it is in the core too).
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
    if graph.jump_tables is None:
        core_free = (graph.core_moves != 0).view(np.uint8)
        graph.jump_tables = (core_free, *jump_tables(core_free, graph.strides[0]))

    def core_search(top_start, top_goal):
        g, parent, state = graph.buffers()
        code, expansions, _, path = _jps_kernel(*graph.jump_tables, graph.strides[0], top_start, top_goal, budget, g,
                                                parent, state, graph.next_query())
        return code, expansions, path

    return search_through_core(graph, flat[0], flat[1], core_search, "JPS")


def jump_tables(free, sx):
    """The straight and diagonal scan tables of a padded 2-D grid (``free`` flattened with row
    stride ``sx``), each of shape (cells, 4); see :func:`straight_table`, :func:`diagonal_table`."""
    straight = straight_table(free, sx)
    return straight, diagonal_table(free, straight, sx)


@njit(cache=True)
def straight_table(free, sx):
    """Where straight scans stop, per cell and direction ``k`` (+x, -x, +y, -y), shape (cells, 4).

    ``table[c, k] = f > 0`` when the first cell ahead with a forced neighbour is ``f`` steps away;
    otherwise ``-r``, with ``r`` the number of free cells ahead before a blocked one. Built by one
    reverse sweep per direction, O(cells); one row holds a cell's four directions.
    """
    n = free.size
    table = np.zeros((n, 4), np.int32)
    steps = np.array([sx, -sx, 1, -1])
    sides = np.array([1, 1, sx, sx])
    for k in range(4):
        step, side = steps[k], sides[k]
        first, last, inc = (n - 1, -1, -1) if step > 0 else (0, n, 1)
        for c in range(first, last, inc):
            ahead = c + step
            if ahead < 0 or ahead >= n or free[ahead] == 0:
                continue
            forced = (free[ahead + side] and not free[c + side]) or (free[ahead - side] and not free[c - side])
            table[c, k] = _one_step_back(table[ahead, k], forced)
    return table


@njit(cache=True)
def diagonal_table(free, straight, sx):
    """Where diagonal scans stop, per cell and direction ``k`` ((+x, +y), (+x, -y), (-x, +y),
    (-x, -y)), shape (cells, 4).

    ``table[c, k] = f > 0`` when the ``f``-th cell along the diagonal is the first whose straight
    scans (along the diagonal's two components) meet a forced neighbour; otherwise ``-r``, with
    ``r`` the number of diagonal steps possible (each needs its two side cells free, MovingAI's
    rule). Built like :func:`straight_table`, one reverse sweep per direction; a free cell's
    neighbours are inside the padded grid, so only free cells are looked at.
    """
    n = free.size
    table = np.zeros((n, 4), np.int32)
    for dx, dy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        k = _diagonal_index(dx, dy)
        kx, ky = _straight_index(dx, 0), _straight_index(0, dy)
        step = dx * sx + dy
        first, last, inc = (n - 1, -1, -1) if step > 0 else (0, n, 1)
        for c in range(first, last, inc):
            ahead = c + step
            if free[c] == 0 or free[ahead] == 0 or free[c + dx * sx] == 0 or free[c + dy] == 0:
                continue
            table[c, k] = _one_step_back(table[ahead, k], straight[ahead, kx] > 0 or straight[ahead, ky] > 0)
    return table


@njit(cache=True, inline="always")
def _one_step_back(ahead_value, stop_ahead):
    """A scan table's value one step before a cell with value ``ahead_value``: 1 if the scan
    stops at that cell, else one step more to the same stop (``f + 1``) or run (``-(r + 1)``)."""
    if stop_ahead:
        return 1
    return ahead_value + 1 if ahead_value > 0 else ahead_value - 1


@njit(cache=True, inline="always")
def _straight_index(dx, dy):
    """Column of direction ``(dx, dy)`` (one of them 0) in the straight table."""
    if dy == 0:
        return 0 if dx > 0 else 1
    return 2 if dy > 0 else 3


@njit(cache=True, inline="always")
def _diagonal_index(dx, dy):
    """Column of diagonal direction ``(dx, dy)`` in the diagonal table."""
    return (0 if dy > 0 else 1) if dx > 0 else (2 if dy > 0 else 3)


@njit(cache=True)
def _jump_straight(table, node, x, y, dx, dy, gx, gy):
    """Steps from ``node`` (cell ``x, y``) along ``(dx, dy)``, one of them 0, to the first jump
    point, or 0 for none: the goal ``(gx, gy)`` if it lies on the free run before any forced
    cell, else the first forced cell."""
    if dy == 0:
        value = table[node, 0 if dx > 0 else 1]
        ahead = (gx - x) * dx if y == gy else 0
    else:
        value = table[node, 2 if dy > 0 else 3]
        ahead = (gy - y) * dy if x == gx else 0
    reach = value if value > 0 else -value
    if 1 <= ahead <= reach:
        return ahead
    return value if value > 0 else 0


@njit(cache=True)
def _jump_diagonal(straight, diagonal, node, x, y, dx, dy, gx, gy, sx):
    """Diagonal steps from ``node`` (cell ``x, y``) along ``(dx, dy)`` to the first jump point, or
    0 for none: the earliest of the table's stop, the goal on the diagonal, and the diagonal cell in the
    goal's column (row) if the goal lies on its straight run along y (x) before a forced cell."""
    value = diagonal[node, _diagonal_index(dx, dy)]
    run = value if value > 0 else -value
    stop = value if value > 0 else run + 1  # run + 1: no stop
    step = dx * sx + dy
    to_column, to_row = (gx - x) * dx, (gy - y) * dy  # diagonal steps to the goal's column / row
    if 1 <= to_column < stop:
        if to_column == to_row:
            stop = to_column  # the goal itself
        else:
            cell = node + to_column * step
            reach = straight[cell, _straight_index(0, dy)]
            if 1 <= to_row - to_column <= (reach if reach > 0 else -reach):
                stop = to_column
    if 1 <= to_row < stop and to_row != to_column:
        cell = node + to_row * step
        reach = straight[cell, _straight_index(dx, 0)]
        if 1 <= to_column - to_row <= (reach if reach > 0 else -reach):
            stop = to_row
    return stop if stop <= run else 0


@njit(cache=True)
def _jump(straight, diagonal, node, x, y, dx, dy, gx, gy, sx):
    """Steps to the first jump point from ``node`` (cell ``x, y``) along ``(dx, dy)``; 0: none."""
    if dx != 0 and dy != 0:
        return _jump_diagonal(straight, diagonal, node, x, y, dx, dy, gx, gy, sx)
    return _jump_straight(straight, node, x, y, dx, dy, gx, gy)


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
def _jps_kernel(free, straight, diagonal, sx, start, goal, budget, g, parent, state, query):
    reached, expanded = 2 * query, 2 * query + 1
    inv = 1.0 / sx
    gx, gy, _ = cell_of(goal, sx, 1, inv, 1.0)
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
        x, y, _ = cell_of(node, sx, 1, inv, 1.0)
        px, py, _ = cell_of(parent[node], sx, 1, inv, 1.0)
        count = _successor_directions(free, node, np.sign(x - px), np.sign(y - py), sx, directions)
        for k in range(count):
            dx, dy = directions[k, 0], directions[k, 1]
            steps = _jump(straight, diagonal, node, x, y, dx, dy, gx, gy, sx)
            if steps == 0:
                continue
            jp = node + steps * (dx * sx + dy)
            if state[jp] == expanded:
                continue
            g_new = g[node] + steps * (_SQRT2 if dx != 0 and dy != 0 else 1.0)
            if state[jp] == reached and g_new >= g[jp]:
                continue
            state[jp] = reached
            g[jp] = g_new
            parent[jp] = node
            ax, ay = abs(x + steps * dx - gx), abs(y + steps * dy - gy)
            h = max(ax, ay) + (_SQRT2 - 1.0) * min(ax, ay)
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
