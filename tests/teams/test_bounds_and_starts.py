"""Lower bounds and starts of the team's mixed-integer program: cost floors keep the optimum, HiGHS keeps its start."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from flatpilot.errors import InvalidInput
from flatpilot.teams import TeamProblem, TeamRobot, TeamStatus, plan_team, separations
from flatpilot.teams.formulation import build_program, default_samples
from flatpilot.teams.planner import robot_cost_floors
from flatpilot.teams.formulation import MixedIntegerProgram
from flatpilot.teams.solvers import solve_program
from flatpilot.world import Bounds, Box

BOUNDS = Bounds([0, 0, 0], [4, 2, 2])


def _line_swap():
    """Two robots trading places on one line: each alone flies straight, together one must give way."""
    robots = [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]), TeamRobot("b", [3.5, 1, 1], [0.5, 1, 1], half_size=[0.15, 0.12, 0.1])]
    return TeamProblem(BOUNDS, [], robots, horizon=4.0, time_step=0.5)


def _around_a_block():
    """Two robots that must each go around a block (their own detour is most of their cost)."""
    robots = [TeamRobot("a", [0.5, 0.6, 1], [3.5, 1.4, 1]), TeamRobot("b", [3.5, 0.6, 1], [0.5, 1.4, 1])]
    return TeamProblem(BOUNDS, [Box([1.7, 0.7, 0], [2.3, 1.3, 1.3])], robots, horizon=4.0, time_step=0.5)


def _relaxation_bound(program):
    """The optimum of the program with every binary relaxed to [0, 1] (a linear program)."""
    return solve_program(replace(program, integrality=np.zeros_like(program.integrality)), "highs", 30).objective


def _robot_l1_costs(problem, program, x):
    """Each robot's share ``h sum |s_k|_1`` of the MILP's cost at solution ``x``."""
    per_robot = 3 * (problem.n_steps - 1)
    first = program.n_variables - problem.n_robots * per_robot
    return problem.time_step * x[first:].reshape(problem.n_robots, per_robot).sum(axis=1)


@pytest.mark.parametrize("make", [_line_swap, _around_a_block])
def test_cost_floors_keep_the_team_optimum(make):
    problem = make()
    floors = robot_cost_floors(problem, "highs", time_limit=20)
    assert np.all(np.isfinite(floors))
    plain = solve_program(build_program(problem, default_samples(problem), "snap_l1"), "highs", 30, 1e-7)
    floored_program = build_program(problem, default_samples(problem), "snap_l1", floors)
    floored = solve_program(floored_program, "highs", 30, 1e-7)
    assert plain.status is floored.status is TeamStatus.OPTIMAL
    assert floored.objective == pytest.approx(plain.objective, rel=1e-6)
    # Each robot's own cost in the team's optimum is at least its floor (what makes the floor valid).
    assert np.all(_robot_l1_costs(problem, floored_program, plain.x) >= floors - 1e-7 * np.abs(floors))


def test_conflict_cuts_keep_the_optimum():
    problem = _around_a_block()
    plain_program = build_program(problem, default_samples(problem), "snap_l1")
    linked_program = build_program(problem, default_samples(problem), "snap_l1", linking=True)
    assert linked_program.A.shape[0] > plain_program.A.shape[0]
    assert linked_program.n_variables == plain_program.n_variables
    plain = solve_program(plain_program, "highs", 30, 1e-7)
    linked = solve_program(linked_program, "highs", 30, 1e-7)
    assert plain.status is linked.status is TeamStatus.OPTIMAL
    assert linked.objective == pytest.approx(plain.objective, rel=1e-6)
    # The plain optimum's binaries satisfy every cut (no integer solution is removed).
    A = linked_program.A
    on_binaries = np.array([np.all(linked_program.integrality[A.indices[A.indptr[r]:A.indptr[r + 1]]] == 1)
                            for r in range(A.shape[0])])
    cuts = np.flatnonzero(on_binaries & (linked_program.row_lower == 1.0))
    assert cuts.size == linked_program.A.shape[0] - plain_program.A.shape[0]
    assert np.all(A[cuts] @ plain.x >= 1 - 1e-6)


def test_cost_floors_lift_the_relaxation_from_the_obstacle_free_cost():
    problem = _around_a_block()
    floors = robot_cost_floors(problem, "highs", time_limit=20)
    plain = _relaxation_bound(build_program(problem, default_samples(problem), "snap_l1"))
    floored = _relaxation_bound(build_program(problem, default_samples(problem), "snap_l1", floors))
    open_room = replace(problem, obstacles=())
    free = _relaxation_bound(build_program(open_room, default_samples(open_room), "snap_l1"))
    assert plain == pytest.approx(free, rel=1e-6)          # big-M: the relaxation flies through the block
    assert floored >= floors.sum() * (1 - 1e-6) > 1.5 * plain


def test_scip_enforces_a_floor_on_one_group_of_quadratic_terms():
    # min x0^2 + x1^2 with x0 + x1 >= 1: 1/2 at x = (1/2, 1/2). With x0^2's epigraph held at 0.64 or
    # more, x0 = 0.8 costs nothing extra and x1 = 0.2: 0.64 + 0.04.
    def program(floors):
        return MixedIntegerProgram(c=np.zeros(3), quadratic=((np.array([0]), np.eye(1)), (np.array([1]), np.eye(1))),
                                   A=sp.csr_matrix([[1.0, 1.0, 0.0]]), row_lower=np.array([1.0]),
                                   row_upper=np.array([np.inf]), lower=np.zeros(3), upper=np.ones(3),
                                   integrality=np.array([0, 0, 1]), n_states=2, cost_floors=floors)

    assert solve_program(program(()), "scip", 10, 1e-6).objective == pytest.approx(0.5, abs=1e-5)
    floored = solve_program(program(((np.array([0]), 0.64),)), "scip", 10, 1e-6)
    assert floored.objective == pytest.approx(0.68, abs=1e-5)
    assert floored.x[0] == pytest.approx(0.8, abs=1e-3) and floored.x[1] == pytest.approx(0.2, abs=1e-3)


def test_a_robot_without_a_plan_alone_makes_the_team_infeasible_before_its_search():
    # Six steps leave one free crackle per axis: 3 m in 4 s then breaks the acceleration bound.
    robots = [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]), TeamRobot("b", [3.5, 0.5, 1], [3.5, 1.5, 1])]
    problem = TeamProblem(BOUNDS, [], robots, horizon=4.0, time_step=4.0 / 6)
    floors = robot_cost_floors(problem, "highs", time_limit=10)
    assert floors[0] == np.inf and np.isfinite(floors[1])
    plan = plan_team(problem, solver="highs", time_limit=10, floors=True)
    assert plan.status is TeamStatus.INFEASIBLE and plan.rounds == 0 and plan.trajectories is None


@pytest.mark.parametrize("floors", [[1.0], [1.0, np.nan], [1.0, np.inf]])
def test_bad_cost_floors_are_refused(floors):
    problem = _line_swap()
    with pytest.raises(InvalidInput, match="cost_floors"):
        build_program(problem, default_samples(problem), "snap_l1", floors)


def test_highs_returns_its_start_when_stopped_at_once():
    problem = _line_swap()
    program = build_program(problem, default_samples(problem), "snap_l1")
    feasible = solve_program(program, "highs", 30, 0.5)
    assert feasible.x is not None
    cold = solve_program(program, "highs", time_limit=1e-3)
    progress = []
    warm = solve_program(program, "highs", time_limit=1e-3, start=feasible.x, progress=progress)
    assert cold.x is None and cold.status is TeamStatus.TIMED_OUT
    assert warm.x is not None and warm.objective <= feasible.objective * (1 + 1e-9)
    assert progress and all(bound <= incumbent * (1 + 1e-9) for _, incumbent, bound in progress)


def test_floored_warm_started_highs_plan_is_clear_in_continuous_time():
    problem = _around_a_block()
    plan = plan_team(problem, solver="highs", time_limit=30, mip_gap=0.01, floors=True, warm_start=True)
    assert plan and plan.status in (TeamStatus.OPTIMAL, TeamStatus.FEASIBLE_WITH_GAP)
    t = np.linspace(0.0, problem.horizon, 200 * problem.n_steps + 1)
    gaps = separations(problem, plan.positions(t))
    assert gaps["obstacles"].min() > 0 and gaps["robots"].min() > 0 and gaps["bounds"].min() > 0
