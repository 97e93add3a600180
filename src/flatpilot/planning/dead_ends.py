"""Dead ends of a grid graph: the trees hanging off its core, which no shortest path enters.

A free cell with at most one legal move is a dead end: a path through it would have to come back
the way it came. Removing dead ends repeatedly (Pochter et al., "Search-space reduction using
swamps", AAAI 2010, do this and more) leaves the *core*, in which every cell has at least two
neighbours, and a forest of removed cells: each removed cell had exactly one neighbour left
when it went (its *exit*, towards the core), or none if its whole component was a tree.

A shortest path between two cells therefore runs up the start's tree to the core, through the
core, and down the goal's tree; or, if both cells are in one tree, up to where their ways meet
and down, the only simple path there is. :func:`peel` finds the core once per graph, O(cells);
:func:`tree_walks` does the tree part of a query in time proportional to the walks. The search
proper runs on the core's moves only, which on a random map with 40 % obstacles removes a fifth
of the cells and in a perfect maze all of them.

Examples
--------
>>> import numpy as np
>>> from flatpilot.planning import GridGraph
>>> occupied = np.ones((5, 5), bool)
>>> occupied[1:4, 1:4] = False                 # a ring of 8 free cells around a wall ...
>>> occupied[2, 2] = True
>>> occupied[2, 4] = False                     # ... and a dead end off it
>>> graph = GridGraph(occupied, connectivity=4)
>>> int(np.count_nonzero(graph.core_moves)), int(graph.depth.max())   # core cells, longest tree walk
(8, 1)
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["peel", "tree_walks"]


@njit(cache=True)
def peel(move_mask, offsets, exit):
    """Remove dead ends until none is left.

    Parameters
    ----------
    move_mask : ndarray of uint, shape (cells,)
        Bit ``m`` set when move ``m`` (``offsets[m]`` flat steps) from the cell is legal; the
        move graph must be symmetric (a legal move is legal backwards), as grid moves are.
    offsets : ndarray of int64, shape (moves,)
    exit : ndarray of int32 or int64, shape (cells,)
        Filled: for a removed cell the neighbour it leaves its tree by, -1 for a tree's root
        and for core and blocked cells. Its type also serves for the cell lists used meanwhile
        (int32 halves the memory of large 3-D grids).

    Returns
    -------
    core_moves : ndarray like ``move_mask``
        The legal moves between core cells, 0 for every other cell; ``move_mask`` itself when
        there is no dead end.
    exit : the argument
    depth : ndarray of int32, shape (cells,)
        Steps along exits to the tree's top (a core cell or a root); 0 off the trees.
    """
    n, n_moves = move_mask.size, offsets.size
    degree = np.zeros(n, np.uint8)
    alive = np.zeros(n, np.bool_)
    for c in range(n):  # element loops throughout: array expressions take long to compile
        for m in range(n_moves):
            degree[c] += (move_mask[c] >> m) & 1
        alive[c] = move_mask[c] != 0
        exit[c] = -1
    order = np.empty_like(exit)  # removed cells, in removal order (a stack of dead ends first)
    removed = 0
    stack = np.empty_like(exit)
    top = 0
    for c in range(n):
        if alive[c] and degree[c] <= 1:
            stack[top] = c
            top += 1
    while top > 0:
        top -= 1
        c = stack[top]
        if not alive[c]:
            continue
        alive[c] = False
        order[removed] = c
        removed += 1
        for m in range(n_moves):
            nb = c + offsets[m]
            if (move_mask[c] >> m) & 1 and alive[nb]:
                exit[c] = nb
                degree[nb] -= 1
                if degree[nb] == 1:
                    stack[top] = nb
                    top += 1
    depth = np.zeros(n, np.int32)
    if removed == 0:
        return move_mask, exit, depth
    for k in range(removed - 1, -1, -1):  # a cell's exit was removed after it, or is in the core
        c = order[k]
        if exit[c] >= 0:
            depth[c] = depth[exit[c]] + 1
    core_moves = np.empty_like(move_mask)
    for c in range(n):
        core_moves[c] = 0
        if alive[c]:
            bits = 0
            for m in range(n_moves):
                if (move_mask[c] >> m) & 1 and alive[c + offsets[m]]:
                    bits |= 1 << m
            core_moves[c] = bits
    return core_moves, exit, depth


@njit(cache=True)
def tree_walks(exit, depth, start, goal):
    """Walk start and goal up their trees until the walks meet or both reach their tops.

    Returns
    -------
    up_start, up_goal : ndarray of int64
        Flat cells from the start (goal) upwards. If the walks met, both end at the meeting cell
        and the path is ``up_start`` followed by ``up_goal`` reversed without its last cell;
        otherwise each ends at its tree's top (the cell itself for a core cell).
    met : bool
    """
    up_start = np.empty(depth[start] + 1, np.int64)
    up_goal = np.empty(depth[goal] + 1, np.int64)
    a, b = start, goal
    i = j = 0
    up_start[0], up_goal[0] = a, b
    while depth[a] > depth[b]:
        a = exit[a]
        i += 1
        up_start[i] = a
    while depth[b] > depth[a]:
        b = exit[b]
        j += 1
        up_goal[j] = b
    while a != b and depth[a] > 0:
        a, b = exit[a], exit[b]
        i += 1
        j += 1
        up_start[i], up_goal[j] = a, b
    return up_start[: i + 1], up_goal[: j + 1], a == b
