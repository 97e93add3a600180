"""Landmarks for A*: a heuristic from stored shortest-path distances (differential heuristic).

For a landmark cell ``L`` with exact distances ``d(L, .)``, the triangle inequality gives
``|d(L, goal) - d(L, n)| <= d(n, goal)`` for every cell ``n``: a consistent lower bound that,
unlike the obstacle-free distance, knows about walls. A* takes the largest of these bounds and
the obstacle-free one (Goldberg & Harrelson, SODA 2005, "ALT"; Sturtevant et al., IJCAI 2009,
"differential heuristics"), so its paths stay exact while it expands fewer cells wherever the
obstacles make paths much longer than straight lines.

The landmarks are placed farthest first: the first is the core cell farthest from the first core
cell (in index order), each next the cell farthest from all chosen so far. They all lie in that
first cell's component; in others the heuristic stays the obstacle-free distance. Distances are
computed on the graph's core (:mod:`flatpilot.planning.dead_ends`), the only cells a search
expands.

Examples
--------
>>> import numpy as np
>>> from flatpilot.planning import GridGraph, astar
>>> occupied = np.zeros((60, 60), bool)
>>> occupied[5:55, 30] = True                    # a wall the obstacle-free distance ignores
>>> plain, guided = GridGraph(occupied), GridGraph(occupied, landmarks=4)
>>> a, b = astar(plain, (30, 20), (30, 40)), astar(guided, (30, 20), (30, 40))
>>> abs(a.cost - b.cost) < 1e-9, b.expansions < a.expansions
(True, True)
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.planning.astar import flat_distances

__all__ = ["farthest_landmarks"]


def farthest_landmarks(graph, count: int) -> np.ndarray:
    """Distances from ``count`` landmarks placed farthest first on ``graph``'s core.

    Parameters
    ----------
    graph : GridGraph
    count : int
        Number of landmarks, >= 0; at most one per core cell is placed. A graph whose core is
        empty (every cell in a dead-end tree, as in a perfect maze) needs none and gets none.

    Returns
    -------
    ndarray of float, shape (padded cells, min(count, core cells))
        ``d(L_k, cell)`` in cells, ``inf`` where unreachable.
    """
    if isinstance(count, bool) or int(count) != count or count < 0:
        raise InvalidInput(f"landmarks: expected a non-negative integer, got {count!r}")
    core = np.flatnonzero(graph.core_moves)
    table = np.empty((graph.free.size, min(int(count), core.size)))
    nearest = flat_distances(graph, graph.core_moves, core[0]) if core.size else None
    for k in range(table.shape[1]):
        landmark = int(np.argmax(np.where(np.isfinite(nearest), nearest, -1.0)))
        table[:, k] = flat_distances(graph, graph.core_moves, landmark)
        nearest = table[:, k].copy() if k == 0 else np.minimum(nearest, table[:, k])
    return table
