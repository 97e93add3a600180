"""Grid search against an independent oracle: scipy.sparse.csgraph.dijkstra over the same move graph.

The oracle graph is built here with numpy from the move rules (king moves, cost = sqrt of the
number of axes changed; without corner cutting every cell of the move's bounding box free),
not from flatpilot's move tables.
"""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

from flatpilot.planning import GridGraph, PlanStatus, astar, dijkstra, jps

CASES = [(2, 4, False), (2, 8, False), (2, 8, True), (3, 6, False), (3, 18, False), (3, 18, True),
         (3, 26, False), (3, 26, True)]


def oracle_graph(occupied: np.ndarray, connectivity: int, corner_cutting: bool):
    dim = occupied.ndim
    max_axes = {4: 1, 8: 2, 6: 1, 18: 2, 26: 3}[connectivity]
    shape = np.array(occupied.shape)
    cells = np.argwhere(~occupied)
    index = np.full(occupied.shape, -1)
    index[tuple(cells.T)] = np.arange(len(cells))
    rows, cols, costs = [], [], []
    for step in itertools.product((-1, 0, 1), repeat=dim):
        step = np.array(step)
        axes = np.count_nonzero(step)
        if axes == 0 or axes > max_axes:
            continue
        target = cells + step
        ok = np.all((target >= 0) & (target < shape), axis=1)
        corners = [np.array(c) for c in itertools.product((0, 1), repeat=dim)] if not corner_cutting else [np.ones(dim, int)]
        for corner in corners:
            probe = np.clip(cells + step * corner, 0, shape - 1)
            ok &= ~occupied[tuple(probe.T)]
        rows.append(np.flatnonzero(ok))
        cols.append(index[tuple(target[ok].T)])
        costs.append(np.full(ok.sum(), np.sqrt(axes)))
    n = len(cells)
    graph = coo_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    return graph, cells, index


@pytest.mark.parametrize("dim,connectivity,corner_cutting", CASES)
def test_costs_and_unreachability_match_csgraph(dim, connectivity, corner_cutting):
    rng = np.random.default_rng(connectivity * 10 + corner_cutting)
    shape = (40, 30) if dim == 2 else (14, 12, 10)
    for density in (0.2, 0.35):
        occupied = rng.random(shape) < density
        graph, cells, index = oracle_graph(occupied, connectivity, corner_cutting)
        search = GridGraph(occupied, connectivity, corner_cutting)
        starts = rng.choice(len(cells), 3, replace=False)
        truth = csgraph_dijkstra(graph, indices=starts)
        for row, s in enumerate(starts):
            for g in rng.choice(len(cells), 15, replace=False):
                expected = truth[row, g]
                for planner in (astar, dijkstra):
                    result = planner(search, cells[s], cells[g])
                    if np.isfinite(expected):
                        assert result.status is PlanStatus.FOUND
                        assert result.cost == pytest.approx(expected, abs=1e-9)
                    else:
                        assert result.status is PlanStatus.NO_PATH and len(result.cells) == 0
                if (dim, connectivity, corner_cutting) == (2, 8, False):
                    result = jps(search, cells[s], cells[g])
                    assert (result.cost == pytest.approx(expected, abs=1e-9)) if np.isfinite(expected) else not result


def test_weighted_astar_is_bounded_suboptimal():
    rng = np.random.default_rng(7)
    occupied = rng.random((60, 60)) < 0.3
    graph, cells, _ = oracle_graph(occupied, 8, False)
    search = GridGraph(occupied)
    truth = csgraph_dijkstra(graph, indices=[0])[0]
    reachable = np.flatnonzero(np.isfinite(truth))
    fewer = 0
    for g in rng.choice(reachable, 30, replace=False):
        exact = astar(search, cells[0], cells[g])
        greedy = astar(search, cells[0], cells[g], weight=2.0)
        assert exact.cost <= greedy.cost + 1e-9 <= 2.0 * truth[g] + 1e-9
        fewer += greedy.expansions <= exact.expansions
    assert fewer >= 25


@settings(max_examples=60, deadline=None)
@given(case=st.sampled_from(CASES), density=st.floats(0.0, 0.45), seed=st.integers(0, 2**32 - 1))
def test_any_grid_optimal_paths_are_legal_and_cost_what_they_claim(case, density, seed, path_cost):
    """The bucket queue takes nodes up to 1/64 cell out of order and re-expands what improves;
    over random grids the costs still equal the oracle's and each path is a legal walk of that cost."""
    dim, connectivity, corner_cutting = case
    rng = np.random.default_rng(seed)
    occupied = rng.random((25, 20) if dim == 2 else (9, 8, 7)) < density
    oracle, cells, _ = oracle_graph(occupied, connectivity, corner_cutting)
    if len(cells) < 2:
        return
    s, g = rng.choice(len(cells), 2, replace=False)
    expected = csgraph_dijkstra(oracle, indices=[s])[0, g]
    search = GridGraph(occupied, connectivity, corner_cutting)
    for planner in (astar, dijkstra):
        result = planner(search, cells[s], cells[g])
        assert bool(result) == np.isfinite(expected)
        if result:
            assert result.cost == pytest.approx(expected, abs=1e-9)
            assert path_cost(occupied, result.cells, corner_cutting) == pytest.approx(result.cost, abs=1e-9)
