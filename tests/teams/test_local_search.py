"""Better incumbents for the team's program: the polish keeps the binaries and finds the best
trajectories for them, the pair local search stays feasible and reaches the optimum when a pair is
the whole team."""

from dataclasses import replace

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.teams import TeamProblem, TeamRobot, TeamStatus, separations
from flatpilot.teams.formulation import build_program, default_samples
from flatpilot.teams.planner import improve_start, plan_team, polish_start
from flatpilot.teams.solvers import solve_program
from flatpilot.world import Bounds, Box

BOUNDS = Bounds([0, 0, 0], [4, 2, 2])


def _line_swap():
    """Two robots trading places on one line: one must give way to the other."""
    robots = [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]), TeamRobot("b", [3.5, 1, 1], [0.5, 1, 1])]
    return TeamProblem(BOUNDS, [], robots, horizon=4.0, time_step=0.5)


def _three_around_a_block():
    robots = [TeamRobot("a", [0.5, 0.5, 1], [3.5, 1.5, 1]), TeamRobot("b", [3.5, 0.5, 1], [0.5, 1.5, 1]),
              TeamRobot("c", [2.0, 0.3, 1.7], [2.0, 1.7, 1.7])]
    return TeamProblem(BOUNDS, [Box([1.7, 0.7, 0], [2.3, 1.3, 1.3])], robots, horizon=4.0, time_step=0.5)


@pytest.fixture(scope="module")
def three():
    """The three robots' program and its proven optimum."""
    problem = _three_around_a_block()
    program = build_program(problem, default_samples(problem), "snap_l1")
    optimum = solve_program(program, "highs", 30, 1e-7)
    assert optimum.status is TeamStatus.OPTIMAL
    return program, optimum


def _any_feasible(program, binaries_from=None):
    """A feasible point with no regard for the cost (zero objective), its binaries optionally fixed."""
    lower, upper = program.lower.copy(), program.upper.copy()
    if binaries_from is not None:
        mask = program.integrality == 1
        lower[mask] = upper[mask] = np.round(binaries_from[mask])
    outcome = solve_program(replace(program, c=np.zeros_like(program.c), lower=lower, upper=upper), "highs", 30)
    assert outcome.x is not None
    return outcome.x


def _is_feasible(program, x, tol=1e-6):
    rows = program.A @ x
    binaries = x[program.integrality == 1]
    return bool(np.all(rows >= program.row_lower - tol) and np.all(rows <= program.row_upper + tol)
                and np.all(x >= program.lower - tol) and np.all(x <= program.upper + tol)
                and np.all(np.abs(binaries - np.round(binaries)) <= tol))


@pytest.mark.parametrize("make", [_line_swap, _three_around_a_block])
def test_switch_groups_partition_the_binaries(make):
    problem = make()
    program = build_program(problem, default_samples(problem), "snap_l1")
    owners = np.zeros(program.n_variables, dtype=int)
    for key, binaries, times in program.switch_groups:
        assert key[0] in ("robot", "pair") and binaries.shape == times.shape
        assert np.all((times >= 0) & (times < problem.horizon))
        np.add.at(owners, binaries, 1)
    assert np.array_equal(owners, program.integrality)        # every binary in exactly one group
    pairs = {key[1:] for key, _, _ in program.switch_groups if key[0] == "pair"}
    assert pairs <= {(i, j) for i in range(problem.n_robots) for j in range(i + 1, problem.n_robots)}


def test_polish_with_the_optimum_s_binaries_recovers_the_optimum(three):
    program, optimum = three
    detour = _any_feasible(program, binaries_from=optimum.x)      # the same sides and order, poor trajectories
    assert program.c @ detour > 1.05 * optimum.objective
    polished = polish_start(program, detour)
    assert _is_feasible(program, polished)
    mask = program.integrality == 1
    assert np.array_equal(np.round(polished[mask]), np.round(detour[mask]))
    assert program.c @ polished == pytest.approx(optimum.objective, rel=1e-6)


def test_polish_never_goes_below_the_optimum_nor_above_its_start(three):
    program, optimum = three[0], three[1].objective
    start = _any_feasible(program)
    polished = polish_start(program, start)
    assert _is_feasible(program, polished)
    assert optimum * (1 - 1e-6) <= program.c @ polished <= program.c @ start


def test_pair_local_search_on_a_pair_is_the_whole_search():
    problem = _line_swap()
    program = build_program(problem, default_samples(problem), "snap_l1")
    optimum = solve_program(program, "highs", 30, 1e-7).objective
    start = _any_feasible(program)
    improved = improve_start(program, start, time_limit=20, share=10)
    assert _is_feasible(program, improved)
    assert improved @ program.c == pytest.approx(optimum, rel=2e-3)      # the neighbourhood's 1e-3 gap
    assert program.c @ start > 1.5 * optimum


def test_pair_local_search_keeps_three_robots_feasible_and_does_not_lose_the_polish(three):
    program, optimum = three[0], three[1].objective
    start = _any_feasible(program)
    improved = improve_start(program, start, time_limit=1.5, share=0.5)
    assert _is_feasible(program, improved)
    assert optimum * (1 - 1e-6) <= program.c @ improved <= program.c @ polish_start(program, start) * (1 + 1e-9)


@pytest.mark.parametrize("argument", [{"time_limit": 0.0}, {"share": -1.0}])
def test_local_search_refuses_non_positive_times(argument):
    problem = _line_swap()
    program = build_program(problem, default_samples(problem), "snap_l1")
    with pytest.raises(InvalidInput):
        improve_start(program, _any_feasible(program), **argument)


def test_plan_with_local_search_warm_start_is_optimal_and_clear():
    problem = _line_swap()
    plain = plan_team(problem, solver="highs", time_limit=30, mip_gap=1e-6)
    searched = plan_team(problem, solver="highs", time_limit=30, mip_gap=1e-6, warm_start=True, local_search=True)
    assert plain.status is searched.status is TeamStatus.OPTIMAL
    assert searched.cost == pytest.approx(plain.cost, rel=1e-5)
    t = np.linspace(0.0, problem.horizon, 100 * problem.n_steps + 1)
    assert separations(problem, searched.positions(t))["robots"].min() > 0
