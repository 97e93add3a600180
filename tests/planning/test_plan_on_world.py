"""Planning on worlds: the rasterized path keeps the robot clear, pruning keeps it clear and shorter."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.planning import PlanStatus, plan_path, prune_path, shortcut
from flatpilot.world import Bounds, Box, World, builtin_world, segments_collide


def test_grid_path_is_clear_for_the_whole_robot_and_pruning_helps():
    world = builtin_world("forest", seed=4)
    start, goal = world.landmarks["start"], world.landmarks["goal"]
    raw = plan_path(world, start, goal, radius=0.2, resolution=0.1)
    assert raw and not segments_collide(world, raw.points[:-1], raw.points[1:], 0.2).any()
    pruned = plan_path(world, start, goal, radius=0.2, resolution=0.1, prune=True)
    assert len(pruned.points) < len(raw.points) / 5 and pruned.cost <= raw.cost + 1e-9
    assert not segments_collide(world, pruned.points[:-1], pruned.points[1:], 0.2).any()
    assert pruned.cost >= np.linalg.norm(goal - start)


@settings(max_examples=25)
@given(st.integers(0, 10_000))
def test_random_2d_worlds_paths_are_clear(seed):
    rng = np.random.default_rng(seed)
    boxes = [Box(c - h, c + h) for c, h in zip(rng.uniform(1, 9, (8, 2)), rng.uniform(0.2, 1.0, (8, 2)))]
    world = World(Bounds([0, 0], [10, 10]), boxes)
    start, goal = np.array([0.5, 0.5]), np.array([9.5, 9.5])
    for method in ("astar", "jps"):
        result = plan_path(world, start, goal, radius=0.15, resolution=0.1, method=method, prune=True)
        if result:
            assert not segments_collide(world, result.points[:-1], result.points[1:], 0.15).any()
        else:
            assert result.status in (PlanStatus.NO_PATH, PlanStatus.INVALID_START, PlanStatus.INVALID_GOAL)


def test_statuses_on_worlds():
    world = builtin_world("window")
    assert plan_path(world, [5.0, 1.0, 1.0], [8.5, 3, 1], radius=0.2, resolution=0.1).status is PlanStatus.INVALID_START
    assert plan_path(world, [1.5, 3, 1], [8.5, 3, 9.0], radius=0.2, resolution=0.1).status is PlanStatus.INVALID_GOAL
    too_big = plan_path(world, [1.5, 3, 2], [8.5, 3, 2], radius=0.5, resolution=0.1)
    assert too_big.status is PlanStatus.NO_PATH and too_big.points.shape == (0, 3)  # the window is 0.9 m wide


def test_shortcut_keeps_endpoints_and_respects_the_test():
    pts = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1.0]])
    assert shortcut(pts, lambda a, b: np.ones(len(a), bool)).tolist() == [[0, 0], [3, 1]]
    never = shortcut(pts, lambda a, b: np.zeros(len(a), bool))
    assert np.array_equal(never, pts)
    world = World(Bounds([-1, -1], [5, 5]), [Box([1.2, 0.2], [5, 5])])
    assert prune_path(world, pts, 0.1).tolist() == [[0, 0], [3, 0], [3, 1]]
