"""Grid search against the published MovingAI optima (Sturtevant 2012; Brewer & Sturtevant 2018).

Sample: every scenario of maps with at most 500 scenarios; otherwise 200 scenarios spread evenly
over the file (the ``sample`` fixture: the file is sorted by bucket, so this covers every length range).
Dijkstra runs on 20 per map. 3-D: 150 evenly spread scenarios of Simple and Complex; for A1
(89 M voxels) 20 scenarios of length <= 60, each searched in the crop
``(s + g) / 2 +- (L / 2 + 1)``, which contains every path of cost <= L (a path's cells satisfy
``|p - s| + |p - g| <= L``), so the crop does not change the optimum.
A cost matches when it is within one unit of the last printed digit (the 3-D files truncate).
"""

import numpy as np
import pytest

from flatpilot.planning import GridGraph, astar, dijkstra, jps
from flatpilot.world import OccupancyGrid, read_3dmap, read_3dscen, read_map, read_scen

MAPS_2D = ["arena", "den312d", "ht_chantry", "lak303d", "brc202d", "AR0011SR", "Aftershock", "8room_000",
           "maze512-1-0", "maze512-8-0", "random512-10-0", "random512-40-0"]


@pytest.fixture(scope="module", params=MAPS_2D)
def map2d(request, movingai_file):
    path = movingai_file(f"2d/{request.param}.map")
    grid = read_map(path)
    return grid, GridGraph(grid), read_scen(f"{path}.scen")


def test_astar_and_jps_match_scen_optima(map2d, sample, path_cost):
    grid, graph, scen = map2d
    for i in sample(len(scen), 200):
        a = astar(graph, scen.start[i], scen.goal[i])
        j = jps(graph, scen.start[i], scen.goal[i])
        assert a and j
        assert abs(a.cost - scen.optimal[i]) <= scen.tolerance[i], (i, a.cost, scen.optimal[i])
        assert abs(j.cost - scen.optimal[i]) <= scen.tolerance[i], (i, j.cost, scen.optimal[i])
        assert path_cost(grid.occupied, a.cells) == pytest.approx(a.cost)
        assert path_cost(grid.occupied, j.cells) == pytest.approx(j.cost)
        assert (a.cells[0] == scen.start[i]).all() and (a.cells[-1] == scen.goal[i]).all()


def test_dijkstra_agrees(map2d, sample):
    _, graph, scen = map2d
    for i in sample(len(scen), 20):
        d = dijkstra(graph, scen.start[i], scen.goal[i])
        assert abs(d.cost - scen.optimal[i]) <= scen.tolerance[i]


@pytest.mark.parametrize("name", ["Simple", "Complex"])
def test_3d_astar_matches_3dscen(movingai_file, name, sample, path_cost):
    path = movingai_file(f"3d/{name}.3dmap")
    grid, scen = read_3dmap(path), read_3dscen(f"{path}.3dscen")
    graph = GridGraph(grid, 26)
    for i in sample(len(scen), 150):
        result = astar(graph, scen.start[i], scen.goal[i])
        assert abs(result.cost - scen.optimal[i]) <= scen.tolerance[i], (i, result.cost, scen.optimal[i])
    assert path_cost(grid.occupied, result.cells) == pytest.approx(result.cost)


def test_3d_a1_in_exact_crops(movingai_file, sample):
    path = movingai_file("3d/A1.3dmap")
    grid, scen = read_3dmap(path), read_3dscen(f"{path}.3dscen")
    short = np.flatnonzero(scen.optimal <= 60)
    for i in short[sample(len(short), 20)]:
        s, g, length = scen.start[i], scen.goal[i], scen.optimal[i]
        centre, reach = (s + g) / 2, length / 2 + 1
        lo = np.maximum(np.floor(centre - reach).astype(int), 0)
        hi = np.minimum(np.ceil(centre + reach).astype(int) + 1, grid.shape)
        crop = OccupancyGrid(grid.occupied[tuple(slice(a, b) for a, b in zip(lo, hi))])
        result = astar(crop, s - lo, g - lo, connectivity=26)
        assert abs(result.cost - length) <= scen.tolerance[i], (i, result.cost, length)


def test_corner_cutting_changes_the_answer_on_3d(movingai_file, sample):
    """The 3dscen costs need the bounding-box rule: with corner cutting some paths get shorter."""
    path = movingai_file("3d/Simple.3dmap")
    grid, scen = read_3dmap(path), read_3dscen(f"{path}.3dscen")
    cut = GridGraph(grid, 26, corner_cutting=True)
    costs = np.array([astar(cut, scen.start[i], scen.goal[i]).cost for i in sample(len(scen), 100)])
    optimal = scen.optimal[sample(len(scen), 100)]
    assert np.all(costs <= optimal + 1e-6)
    assert np.any(costs < optimal - 1e-3)


@pytest.mark.parametrize("name", ["random512-40-0", "8room_000"])
def test_landmarks_keep_the_optima_and_cut_expansions(movingai_file, name, sample):
    """Maps where walls make paths much longer than the octile distance: 8 landmarks must keep
    every sampled optimum and at least halve A*'s expansions over the sample."""
    path = movingai_file(f"2d/{name}.map")
    grid, scen = read_map(path), read_scen(f"{path}.scen")
    plain, guided = GridGraph(grid), GridGraph(grid, landmarks=8)
    expansions = np.zeros(2)
    for i in sample(len(scen), 60):
        for k, graph in enumerate((plain, guided)):
            result = astar(graph, scen.start[i], scen.goal[i])
            assert abs(result.cost - scen.optimal[i]) <= scen.tolerance[i], (i, k, result.cost, scen.optimal[i])
            expansions[k] += result.expansions
    assert expansions[1] <= 0.5 * expansions[0], expansions
