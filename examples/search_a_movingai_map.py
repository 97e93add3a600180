"""Shortest paths on a MovingAI benchmark map, checked against the published optimal lengths.

Run: ``python examples/search_a_movingai_map.py`` (uses the subset vendored in ``tests/data``).
"""

from pathlib import Path

import numpy as np

from flatpilot.planning import astar, jps
from flatpilot.world import read_map, read_scen

data = Path(__file__).resolve().parents[1] / "tests" / "data" / "movingai" / "2d"
grid = read_map(data / "arena.map")
queries = read_scen(data / "arena.map.scen")
print(f"arena: {grid.shape[0]} x {grid.shape[1]} cells, {len(queries)} benchmark queries")

worst = 0.0
for i in range(len(queries) - 20, len(queries)):
    path = astar(grid, queries.start[i], queries.goal[i], connectivity=8)
    jumped = jps(grid, queries.start[i], queries.goal[i])
    for found in (path, jumped):
        assert abs(found.cost - queries.optimal[i]) <= queries.tolerance[i]   # the file prints rounded lengths
        worst = max(worst, abs(found.cost - queries.optimal[i]))
print(f"A* and JPS on the 20 longest queries: optimal, within the printed digits (largest gap {worst:.2g} cells)")
print("last path:", len(path.cells), "cells,", path.expansions, "A* expansions,", jumped.expansions, "JPS jump points")
