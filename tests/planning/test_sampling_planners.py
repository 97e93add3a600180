"""PRM, RRT and RRT* with fixed seeds: statistical bounds on a fixed map, as OMPL's planner tests do.

Map: the 10 m x 10 m square with three boxes below; start (1, 1), goal (9, 9), robot radius 0.2 m.
The reference optimum is A* on a 0.05 m grid of the same world (26-/8-connected paths are at
most ~8 % longer than the Euclidean optimum, so ``grid_optimum / 1.09`` is a lower bound).
"""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.planning import PlanStatus, plan_path, prm, rrt, rrt_star, world_validators
from flatpilot.world import Bounds, Box, World, segments_collide

WORLD = World(Bounds([0, 0], [10, 10]), [Box([2, 0], [3, 7]), Box([5, 3], [6, 10]), Box([7.5, 0], [8.5, 6])])
START, GOAL, RADIUS = np.array([1.0, 1.0]), np.array([9.0, 9.0]), 0.2
VALID, MOTION = world_validators(WORLD, RADIUS)


@pytest.fixture(scope="module")
def grid_optimum():
    return plan_path(WORLD, START, GOAL, radius=RADIUS, resolution=0.05).cost


def assert_valid_path(result):
    assert result and np.allclose(result.points[0], START) and np.allclose(result.points[-1], GOAL)
    assert not segments_collide(WORLD, result.points[:-1], result.points[1:], RADIUS).any()
    assert result.cost == pytest.approx(np.sum(np.linalg.norm(np.diff(result.points, axis=0), axis=1)))


def run(planner, seeds, **kwargs):
    return [planner(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, seed=s, **kwargs) for s in seeds]


def test_rrt_success_rate_and_length(grid_optimum):
    results = run(rrt, range(20), step=0.7, goal_bias=0.1, max_iterations=3000)
    found = [r for r in results if r]
    assert len(found) >= 19
    for r in found:
        assert_valid_path(r)
        assert r.cost >= grid_optimum / 1.09
    assert np.mean([r.cost for r in found]) < 1.6 * grid_optimum


def test_rrt_star_is_near_optimal_and_beats_rrt(grid_optimum):
    stars = run(rrt_star, range(6), step=1.0, goal_bias=0.05, max_iterations=1200)
    assert all(stars)
    for r in stars:
        assert_valid_path(r)
    mean_star = np.mean([r.cost for r in stars])
    mean_rrt = np.mean([r.cost for r in run(rrt, range(6), step=1.0, goal_bias=0.05, max_iterations=1200) if r])
    assert grid_optimum / 1.09 <= mean_star < 1.12 * grid_optimum
    assert mean_star < mean_rrt


def test_rrt_star_cost_never_increases_with_iterations():
    costs = [run(rrt_star, [3], step=1.0, max_iterations=n)[0].cost for n in (400, 800, 1600)]
    assert costs[0] >= costs[1] >= costs[2] and costs[0] > costs[2]


def test_prm_success_rate_and_length(grid_optimum):
    results = run(prm, range(10), samples=600, neighbors=12)
    found = [r for r in results if r]
    assert len(found) >= 9
    for r in found:
        assert_valid_path(r)
    assert np.mean([r.cost for r in found]) < 1.25 * grid_optimum


def test_same_seed_same_path_and_generators_accepted():
    a = run(rrt, [5], max_iterations=2000)[0]
    b = rrt(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, max_iterations=2000, seed=np.random.default_rng(5))
    assert np.array_equal(a.points, b.points)


def test_default_motion_validator_catches_thin_walls():
    thin = World(Bounds([0, 0], [10, 10]), [Box([4.95, 0], [5.05, 9.5])])
    valid = lambda p: thin.is_free(p, 0.0)
    result = rrt_star(valid, [0, 0], [10, 10], [1, 5], [9, 5], resolution=0.02, step=1.0, max_iterations=2000, seed=0)
    assert result and not segments_collide(thin, result.points[:-1], result.points[1:]).any()
    assert result.points[:, 1].max() > 9.5  # went around the top of the wall


@pytest.mark.parametrize("planner", [prm, rrt, rrt_star])
def test_invalid_endpoints_and_exhausted_budgets(planner):
    inside = planner(VALID, [0, 0], [10, 10], [2.5, 1.0], GOAL, motion_valid=MOTION, seed=0)
    assert inside.status is PlanStatus.INVALID_START and inside.points.shape == (0, 2)
    outside = planner(VALID, [0, 0], [10, 10], START, [11.0, 9.0], motion_valid=MOTION, seed=0)
    assert outside.status is PlanStatus.INVALID_GOAL and not outside
    boxed = World(Bounds([0, 0], [10, 10]), [Box([6, 6], [10, 7]), Box([6, 6], [7, 10])])
    valid, motion = world_validators(boxed, 0.1)
    kwargs = {"samples": 300} if planner is prm else {"max_iterations": 300}
    sealed = planner(valid, [0, 0], [10, 10], START, GOAL, motion_valid=motion, seed=0, **kwargs)
    expected = PlanStatus.NO_PATH if planner is prm else PlanStatus.BUDGET_EXHAUSTED
    assert sealed.status is expected and sealed.cost == np.inf and len(sealed.points) == 0


def test_bad_arguments():
    with pytest.raises(InvalidInput, match="resolution"):
        rrt(VALID, [0, 0], [10, 10], START, GOAL)
    with pytest.raises(InvalidInput, match="goal_bias"):
        rrt(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, goal_bias=2.0)
    with pytest.raises(InvalidInput, match="upper"):
        prm(VALID, [0, 0], [0, 10], START, GOAL, motion_valid=MOTION)


def test_ompl_adapter_agrees_with_the_contract(grid_optimum):
    pytest.importorskip("ompl", reason="OMPL's Python bindings are not installed (pip install ompl)")
    from flatpilot.planning import plan_with_ompl

    result = plan_with_ompl(VALID, [0, 0], [10, 10], START, GOAL, resolution=0.02, planner="RRTConnect", time_limit=2.0, seed=1)
    assert_valid_path(result)
    assert grid_optimum / 1.09 <= result.cost < 2.0 * grid_optimum
    assert plan_with_ompl(VALID, [0, 0], [10, 10], [2.5, 1.0], GOAL, resolution=0.02).status is PlanStatus.INVALID_START


@pytest.mark.parametrize("planner,kwargs", [(rrt, {"step": 0.8, "goal_bias": 0.1, "max_iterations": 4000}),
                                            (prm, {"samples": 2500, "neighbors": 15})])
def test_3d_planners_fly_through_the_window(planner, kwargs):
    from flatpilot.world import builtin_world

    world = builtin_world("window")
    valid, motion = world_validators(world, 0.2)
    start, goal = world.landmarks["start"], world.landmarks["goal"]
    results = [planner(valid, world.bounds.lower, world.bounds.upper, start, goal, motion_valid=motion, seed=s, **kwargs)
               for s in range(4)]
    found = [r for r in results if r]
    assert len(found) >= 3
    for r in found:
        assert not segments_collide(world, r.points[:-1], r.points[1:], 0.2).any()
        wall = np.flatnonzero(np.diff(np.sign(r.points[:, 0] - 5.0)) != 0)[0]  # the segment crossing x = 5
        a, b = r.points[wall], r.points[wall + 1]
        crossing = a + (5.0 - a[0]) / (b[0] - a[0]) * (b - a)
        assert 2.55 < crossing[1] < 3.45 and 1.55 < crossing[2] < 2.45  # through the window


def test_time_budgets_stop_the_planners():
    quick = rrt_star(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, max_iterations=10**6, time_limit=0.05, seed=0)
    assert quick.iterations < 10**6
    assert quick or quick.status is PlanStatus.BUDGET_EXHAUSTED
    none = rrt(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, time_limit=1e-9, seed=0)
    assert none.status is PlanStatus.BUDGET_EXHAUSTED and none.iterations == 0
    roadmap = prm(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, samples=10**6, time_limit=0.05, seed=0)
    assert roadmap.nodes < 10**6


@pytest.mark.parametrize("planner", [rrt, rrt_star])
def test_tree_planners_try_the_straight_line_first(planner):
    # start == goal: the path is the point itself, cost 0 (no detour through a random sample)
    same = planner(VALID, [0, 0], [10, 10], START, START, motion_valid=MOTION, seed=0)
    assert same and same.cost == 0.0 and np.allclose(same.points, [START, START])
    # a visible goal is reached by the straight segment, the optimum
    goal = np.array([1.5, 6.0])
    direct = planner(VALID, [0, 0], [10, 10], START, goal, motion_valid=MOTION, seed=0)
    assert direct.cost == pytest.approx(np.linalg.norm(goal - START), rel=1e-15)


WRONG_ANSWERS = {
    "scalar": lambda p: True,
    "column": lambda p: np.ones((len(p), 1), bool),
    "one for all": lambda p: np.ones(1, bool),
    "floats": lambda p: np.ones(len(p)),
    "too long": lambda p: np.ones(len(p) + 1, bool),
}


@pytest.mark.parametrize("planner", [prm, rrt, rrt_star])
@pytest.mark.parametrize("kind", list(WRONG_ANSWERS))
def test_wrong_shaped_validity_answers_are_bad_input(planner, kind):
    bad = WRONG_ANSWERS[kind]
    with pytest.raises(InvalidInput, match="is_valid"):
        planner(bad, [0, 0], [10, 10], START, GOAL, resolution=0.1, seed=0, max_iterations=50) if planner is not prm \
            else planner(bad, [0, 0], [10, 10], START, GOAL, resolution=0.1, seed=0, samples=50)
    if kind == "one for all" and planner is not prm:
        return                      # RRT asks about one motion at a time: (1,) is then the right shape
    with pytest.raises(InvalidInput, match="motion_valid"):
        kwargs = dict(max_iterations=50) if planner is not prm else dict(samples=50)
        planner(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=lambda a, b: bad(a), seed=0, **kwargs)


def test_integer_validity_answers_are_accepted():
    as_int = lambda p: VALID(p).astype(np.int8)                       # noqa: E731
    a = rrt(as_int, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, seed=3, max_iterations=3000, step=0.7)
    b = rrt(VALID, [0, 0], [10, 10], START, GOAL, motion_valid=MOTION, seed=3, max_iterations=3000, step=0.7)
    assert a and np.array_equal(a.points, b.points)
