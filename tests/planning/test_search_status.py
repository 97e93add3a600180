"""Failure statuses of grid search: never a path on failure, the right reason, clear errors."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.planning import GridGraph, PlanStatus, astar, dijkstra, jps
from flatpilot.world import OccupancyGrid

PLANNERS = [astar, dijkstra, jps]


def walled(shape=(10, 10)):
    occupied = np.zeros(shape, bool)
    occupied[5, :] = True  # a full wall: the right half is unreachable from the left
    return occupied


def assert_failure(result, status):
    assert result.status is status and not result
    assert result.cells.shape == (0, 2) and result.points.shape == (0, 2) and result.cost == np.inf


@pytest.mark.parametrize("planner", PLANNERS)
def test_unreachable_goal_is_no_path(planner):
    assert_failure(planner(walled(), (1, 1), (8, 8)), PlanStatus.NO_PATH)


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("start,goal,status", [
    ((5, 3), (1, 1), PlanStatus.INVALID_START), ((1, 1), (5, 3), PlanStatus.INVALID_GOAL),
    ((-1, 0), (1, 1), PlanStatus.INVALID_START), ((1, 1), (10, 0), PlanStatus.INVALID_GOAL),
])
def test_endpoints_in_obstacles_or_outside(planner, start, goal, status):
    result = planner(walled(), start, goal)
    assert_failure(result, status)
    assert ("outside" in result.message) == (min(start + goal) < 0 or max(start + goal) >= 10)


def test_budget_exhausted_and_enough_budget():
    free = np.zeros((50, 50), bool)
    assert_failure(astar(free, (0, 0), (49, 0), connectivity=4, max_expansions=10), PlanStatus.BUDGET_EXHAUSTED)
    assert astar(free, (0, 0), (49, 0), max_expansions=10_000)


def test_start_equals_goal_is_a_one_cell_path():
    result = astar(np.zeros((3, 3), bool), (1, 1), (1, 1))
    assert result and result.cost == 0 and result.cells.tolist() == [[1, 1]]


def test_world_coordinates_and_resolution():
    grid = OccupancyGrid(np.zeros((4, 4), bool), resolution=0.5, origin=[10.0, 20.0])
    result = astar(grid, (0, 0), (3, 0))
    assert result.cost == pytest.approx(1.5)
    assert result.points[0].tolist() == [10.25, 20.25] and result.points[-1].tolist() == [11.75, 20.25]


def test_corner_cutting_option():
    occupied = np.zeros((3, 3), bool)
    occupied[1, 0] = True
    assert astar(occupied, (0, 0), (2, 1)).cost == pytest.approx(3.0)  # up, then two straight steps
    assert astar(occupied, (0, 0), (1, 1), corner_cutting=True).cost == pytest.approx(np.sqrt(2))
    assert astar(occupied, (0, 0), (1, 1)).cost == pytest.approx(2.0)


def test_bad_arguments_raise():
    with pytest.raises(InvalidInput, match="connectivity"):
        GridGraph(np.zeros((3, 3), bool), 26)
    with pytest.raises(InvalidInput, match="weight"):
        astar(np.zeros((3, 3), bool), (0, 0), (1, 1), weight=0.5)
    with pytest.raises(InvalidInput, match="max_expansions"):
        astar(np.zeros((3, 3), bool), (0, 0), (1, 1), max_expansions=0)
    with pytest.raises(InvalidInput, match="start"):
        astar(np.zeros((3, 3), bool), (0.5, 0), (1, 1))
    with pytest.raises(InvalidInput, match="jps"):
        jps(np.zeros((3, 3, 3), bool), (0, 0, 0), (1, 1, 1))


def test_graph_is_reusable_between_queries():
    graph = GridGraph(walled())
    first = astar(graph, (1, 1), (1, 8))
    assert not astar(graph, (1, 1), (8, 8))
    again = astar(graph, (1, 1), (1, 8))
    assert again.cost == first.cost and np.array_equal(again.cells, first.cells)
