"""Mixed-integer team plans: detours, lower bounds, separation at and between samples, both solvers, infeasibility."""

import numpy as np
import pytest

from flatpilot.teams import TeamProblem, TeamRobot, TeamStatus, plan_team, separations
from flatpilot.teams.formulation import build_program, default_samples
from flatpilot.teams.solvers import solve_program
from flatpilot.trajectory import min_derivative_segment
from flatpilot.world import Bounds, Box

BOUNDS = Bounds([0, 0, 0], [4, 2, 2])
ROOM_HIGH_BOX = Box([1.8, 0.5, 0], [2.2, 1.5, 2])          # between start and goal, floor to ceiling


def _one_robot(obstacles, time_step=0.5):
    return TeamProblem(BOUNDS, obstacles, [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=time_step)


def _line_swap(time_step=0.5):
    robots = [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]), TeamRobot("b", [3.5, 1, 1], [0.5, 1, 1], half_size=[0.15, 0.12, 0.1])]
    return TeamProblem(BOUNDS, [], robots, horizon=4.0, time_step=time_step)


def _dense_gaps(plan, per_step=200):
    t = np.linspace(0.0, plan.problem.horizon, per_step * plan.problem.n_steps + 1)
    return separations(plan.problem, plan.positions(t))


def _assert_clear_everywhere(plan):
    gaps = _dense_gaps(plan)
    assert gaps["obstacles"].size == 0 or gaps["obstacles"].min() > 0
    assert gaps["robots"].size == 0 or gaps["robots"].min() > 0
    assert gaps["bounds"].min() > 0


def test_miqp_goes_around_a_box_and_costs_no_less_than_free_min_snap():
    problem = _one_robot([ROOM_HIGH_BOX])
    plan = plan_team(problem, solver="scip", time_limit=30)
    assert plan.status is TeamStatus.OPTIMAL and plan
    # Around, not through: where the path crosses the box's x range it is beside the box.
    t = np.linspace(0, 4, 2001)
    p = plan.positions(t)[0]
    beside = (p[:, 0] > 1.8 - 0.1) & (p[:, 0] < 2.2 + 0.1)
    assert beside.any() and np.all((p[beside, 1] >= 1.5 + 0.1) | (p[beside, 1] <= 0.5 - 0.1))
    _assert_clear_everywhere(plan)
    # The same start, goal and time without the box: the continuous minimum-snap polynomial.
    free = min_derivative_segment([[0.5, 1, 1]], [[3.5, 1, 1]], 4.0, order=4)
    assert plan.snap_cost >= free.cost
    # ... and the program without the box (a subset of those trajectories) lies in between.
    free_plan = plan_team(_one_robot([]), solver="scip", time_limit=30)
    assert free.cost <= free_plan.snap_cost <= plan.snap_cost
    assert plan.trajectories[0].cost == pytest.approx(plan.snap_cost)


def test_trajectories_follow_the_reference_protocol_from_start_to_goal_at_rest():
    plan = plan_team(_one_robot([ROOM_HIGH_BOX]), solver="highs", time_limit=30)
    traj = plan.trajectories[0]
    assert traj.duration == pytest.approx(4.0)
    out = traj.flat_outputs(np.array([0.0, 4.0]))
    assert out.shape == (2, 18)
    assert np.allclose(out[0, :3], [0.5, 1, 1]) and np.allclose(out[1, :3], [3.5, 1, 1])
    assert np.allclose(out[:, 3:12], 0.0, atol=1e-6)          # velocity, acceleration, jerk at rest
    # Knot states are the polynomial's values and derivatives there.
    k = plan.problem.knot_times
    for m in range(4):
        assert np.allclose(traj.evaluate(k, m), plan.states[0][:, 3 * m:3 * m + 3], atol=1e-7)


def test_line_swap_separates_at_every_sample_and_after_refinement_between_samples():
    problem = _line_swap()
    at_knots = plan_team(problem, solver="scip", chords=False, max_refinements=0, time_limit=30)
    # At every knot the boxes (of different sizes) are apart by the clearance.
    gaps = separations(problem, at_knots.states[:, :, :3])
    assert gaps["robots"].min() >= problem.clearance - 1e-6
    refined = plan_team(problem, solver="scip", chords=False, time_limit=60)
    assert refined and not refined.violations
    _assert_clear_everywhere(refined)


def test_refinement_adds_samples_where_a_corner_is_cut_until_clear():
    problem = _one_robot([Box([1.9, 0.6, 0], [2.1, 1.4, 2])])
    at_knots = plan_team(problem, solver="highs", chords=False, max_refinements=0, time_limit=30)
    assert at_knots.violations and not at_knots                    # the knots are clear, a corner is cut
    assert all(v.kind == "obstacle" and v.separation <= problem.clearance / 2 for v in at_knots.violations)
    refined = plan_team(problem, solver="highs", chords=False, time_limit=60)
    assert refined and refined.rounds > 1 and not refined.violations
    _assert_clear_everywhere(refined)
    assert refined.snap_cost >= at_knots.snap_cost * (1 - 1e-6)    # added samples only remove trajectories


def test_line_swap_with_chords_is_clear_at_once():
    plan = plan_team(_line_swap(), solver="scip", time_limit=30)
    assert plan and plan.rounds == 1
    _assert_clear_everywhere(plan)


@pytest.mark.parametrize("solver", ["scip", "highs"])
def test_miqp_and_milp_plans_are_collision_free(solver):
    problem = TeamProblem(BOUNDS, [Box([1.7, 0.7, 0], [2.3, 1.3, 1.3])],
                          [TeamRobot("a", [0.5, 0.6, 1], [3.5, 1.4, 1]), TeamRobot("b", [3.5, 0.6, 1], [0.5, 1.4, 1])],
                          horizon=4.0, time_step=0.5)
    plan = plan_team(problem, solver=solver, time_limit=40, mip_gap=0.05)
    assert plan.status in (TeamStatus.OPTIMAL, TeamStatus.FEASIBLE_WITH_GAP) and plan
    _assert_clear_everywhere(plan)
    assert plan.cost > 0 and plan.snap_cost > 0


def _cage(centre, inner, wall):
    """Six boxes enclosing an empty cube of side ``inner`` (m) with walls ``wall`` thick."""
    c, h, w = np.asarray(centre, float), inner / 2, wall
    boxes = []
    for axis in range(3):
        for side in (-1, 1):
            lo, hi = c - h - w, c + h + w
            if side < 0:
                hi = hi.copy()
                hi[axis] = c[axis] - h
            else:
                lo = lo.copy()
                lo[axis] = c[axis] + h
            boxes.append(Box(lo, hi))
    return boxes


@pytest.mark.parametrize("solver", ["scip", "highs"])
def test_goal_inside_a_closed_obstacle_is_infeasible(solver):
    problem = TeamProblem(Bounds([0, 0, 0], [6, 4, 4]), _cage([4, 2, 2], inner=0.8, wall=0.3),
                          [TeamRobot("a", [0.8, 2, 2], [4, 2, 2])], horizon=4.0, time_step=0.5)
    plan = plan_team(problem, solver=solver, time_limit=30)
    assert plan.status is TeamStatus.INFEASIBLE
    assert plan.trajectories is None and not plan and not plan.status
    with pytest.raises(Exception, match="no trajectories"):
        plan.positions([0.0])


def test_a_time_limit_returns_the_incumbent_or_nothing_with_timed_out():
    problem = _line_swap()
    program = build_program(problem, default_samples(problem))
    outcome = solve_program(program, "scip", time_limit=0.01)
    assert outcome.status in (TeamStatus.TIMED_OUT, TeamStatus.OPTIMAL)
    if outcome.status is TeamStatus.TIMED_OUT:
        assert (outcome.x is None) == (outcome.objective == np.inf)


def test_big_m_is_the_smallest_that_switches_a_face_off():
    problem = _one_robot([ROOM_HIGH_BOX])
    program = build_program(problem, default_samples(problem), cost="snap_l1")
    binaries = np.flatnonzero(program.integrality)
    A = program.A.tocsc()
    lo, hi = problem.position_box(0)
    span = hi - lo
    for col in binaries:
        m = A[:, col].data.max()
        # Never more than the position box's extent plus the offsets; never a magic constant.
        assert 0 < m <= span.max() + 0.4 + 0.15
