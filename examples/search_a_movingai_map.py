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
for start, goal, optimal in zip(queries.start[-20:], queries.goal[-20:], queries.optimal[-20:]):
    path = astar(grid, start, goal, connectivity=8)
    jumped = jps(grid, start, goal)
    worst = max(worst, abs(path.cost - optimal), abs(jumped.cost - optimal))
print(f"A* and JPS on the 20 longest queries: largest difference from the published optimum {worst:.2g} cells")
assert worst < 1e-6 * max(queries.optimal)
print("last path:", len(path.cells), "cells,", path.expansions, "A* expansions,", jumped.expansions, "JPS jump points")
