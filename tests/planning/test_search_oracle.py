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

from flatpilot.errors import InvalidInput
from flatpilot.planning import GridGraph, PlanStatus, astar, dijkstra, distances, jps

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


@settings(max_examples=80, deadline=None)
@given(case=st.sampled_from(CASES), density=st.floats(0.0, 0.45), seed=st.integers(0, 2**32 - 1),
       prune=st.booleans(), landmarks=st.sampled_from([0, 3]))
def test_any_grid_optimal_paths_are_legal_and_cost_what_they_claim(case, density, seed, prune, landmarks, path_cost):
    """The bucket queue takes nodes up to 1/64 cell out of order and re-expands what improves;
    dead ends are walked, not searched (by JPS too); landmarks raise the heuristic. Over random
    grids the costs still equal the oracle's and each path is a legal walk of that cost."""
    dim, connectivity, corner_cutting = case
    rng = np.random.default_rng(seed)
    occupied = rng.random((25, 20) if dim == 2 else (9, 8, 7)) < density
    oracle, cells, _ = oracle_graph(occupied, connectivity, corner_cutting)
    if len(cells) < 2:
        return
    search = GridGraph(occupied, connectivity, corner_cutting, prune_dead_ends=prune, landmarks=landmarks)
    starts = rng.choice(len(cells), 2, replace=False)
    truth = csgraph_dijkstra(oracle, indices=starts)
    for row, s in enumerate(starts):
        for g in rng.choice(len(cells), 4):
            expected = truth[row, g]
            for planner in (astar, dijkstra, jps) if case == (2, 8, False) else (astar, dijkstra):
                result = planner(search, cells[s], cells[g])
                assert bool(result) == np.isfinite(expected)
                if result:
                    assert result.cost == pytest.approx(expected, abs=1e-9)
                    assert path_cost(occupied, result.cells, corner_cutting) == pytest.approx(result.cost, abs=1e-9)
                    assert (result.cells[0] == cells[s]).all() and (result.cells[-1] == cells[g]).all()


@pytest.mark.parametrize("dim,connectivity,corner_cutting", [(2, 8, False), (3, 26, False)])
def test_distances_match_csgraph(dim, connectivity, corner_cutting):
    rng = np.random.default_rng(dim)
    occupied = rng.random((30, 25) if dim == 2 else (10, 9, 8)) < 0.3
    oracle, cells, index = oracle_graph(occupied, connectivity, corner_cutting)
    source = cells[len(cells) // 2]
    expected = np.full(occupied.shape, np.inf)
    expected[tuple(cells.T)] = csgraph_dijkstra(oracle, indices=index[tuple(source)])
    found = distances(occupied, source, connectivity=connectivity, corner_cutting=corner_cutting)
    assert np.array_equal(np.isinf(found), np.isinf(expected))
    assert np.allclose(found[np.isfinite(found)], expected[np.isfinite(expected)], atol=1e-9)


def test_landmark_tables_are_exact_distances_placed_farthest_first():
    rng = np.random.default_rng(3)
    occupied = rng.random((40, 40)) < 0.25
    graph = GridGraph(occupied, landmarks=4)
    oracle, cells, index = oracle_graph(occupied, 8, False)
    core = graph.cells_from_flat(np.flatnonzero(graph.core_moves))
    table = graph.landmark_distances[np.flatnonzero(graph.core_moves)]  # (core cells, 4)
    landmarks = [core[np.flatnonzero(table[:, k] == 0)[0]] for k in range(4)]
    truth = csgraph_dijkstra(oracle, indices=[index[tuple(c)] for c in landmarks])[:, index[tuple(core.T)]]
    assert np.allclose(table.T, truth, atol=1e-9)
    for k in range(1, 4):  # each landmark is a core cell farthest from the ones before it
        nearest = np.min(np.where(np.isfinite(truth[:k]), truth[:k], -1.0), axis=0)
        assert nearest[np.flatnonzero(table[:, k] == 0)[0]] == pytest.approx(nearest.max())


def test_dead_end_trees_are_walked_not_searched():
    occupied = np.ones((7, 9), bool)
    occupied[1:6, 1] = False                       # a corridor (a tree) ...
    occupied[3, 1:8] = False                       # ... crossing another: no cycle anywhere
    graph = GridGraph(occupied, connectivity=4)
    assert not graph.core_moves.any()
    result = astar(graph, (1, 1), (3, 7))
    assert result.expansions == 0 and result.cost == pytest.approx(2 + 6)
    plain = astar(GridGraph(occupied, connectivity=4, prune_dead_ends=False), (1, 1), (3, 7))
    assert plain.cost == result.cost and plain.expansions > 0


def test_bad_landmarks_and_sources_raise():
    with pytest.raises(InvalidInput, match="landmarks"):
        GridGraph(np.zeros((5, 5), bool), landmarks=-1)
    with pytest.raises(InvalidInput, match="landmarks"):
        GridGraph(np.zeros((5, 5), bool), landmarks=1.5)
    occupied = np.zeros((5, 5), bool)
    occupied[2, 2] = True
    with pytest.raises(InvalidInput, match="source .* occupied"):
        distances(occupied, (2, 2))
    with pytest.raises(InvalidInput, match="outside"):
        distances(occupied, (5, 0))
