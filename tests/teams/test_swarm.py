"""The scalable team planner: ECBS on the grid, corridors, the exact ellipsoid check, flight, CLI and bad input."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.teams.corridors import safe_corridors, separating_halfspaces, waypoints_of
from flatpilot.teams.mapf import MOVES, WAIT, conflict_table, find_conflicts, plan_paths
from flatpilot.teams.separation import bernstein_points, min_pair_distance, segment_distances
from flatpilot.teams.swarm import SwarmProblem, swarm_problem
from flatpilot.teams.swarm_planner import SwarmStatus, plan_swarm
from flatpilot.trajectory import PiecewisePolynomial


# ---- exact distances ------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=12, max_size=12))
def test_segment_distance_matches_dense_sampling(xs):
    p0, p1, q0, q1 = (np.array(xs[3 * i:3 * i + 3])[None] for i in range(4))
    s = np.linspace(0, 1, 401)
    P = p0 + s[:, None] * (p1 - p0)
    Q = q0 + s[:, None] * (q1 - q0)
    dense = np.min(np.linalg.norm(P[:, None] - Q[None], axis=2))
    exact = segment_distances(p0, p1, q0, q1)[0]
    assert exact <= dense + 1e-12                              # a true minimum is never above a sample
    assert exact >= dense - 2 * np.linalg.norm(np.r_[p1 - p0, q1 - q0]) / 400 - 1e-12


def test_min_pair_distance_finds_the_closest_pass_between_samples():
    # two robots cross at right angles; the closest time is not a breakpoint or sample
    T = np.array([2.0])
    a = np.zeros((1, 2, 3)); a[0, 0] = [-1, 0, 1]; a[0, 1] = [2, 0, 0]           # x = -1 + 2 s
    b = np.zeros((1, 2, 3)); b[0, 0] = [0, -0.7, 1.3]; b[0, 1] = [0, 1, 0]       # y = -0.7 + s, z 0.3 above
    result = min_pair_distance([PiecewisePolynomial(T, a), PiecewisePolynomial(T, b)], [0.1, 0.1, 0.25])
    # scaled difference: ((-1 + 2s)/0.1, (0.7 - s)/0.1, -0.3/0.25); minimize the square in closed form
    s = (2 * 1 + 0.7) / (4 + 1)
    expected = np.sqrt(((-1 + 2 * s) / 0.1) ** 2 + ((0.7 - s) / 0.1) ** 2 + (0.3 / 0.25) ** 2)
    assert result.distance == pytest.approx(expected, rel=1e-9)
    assert result.time == pytest.approx(2.0 * s, rel=1e-9)


def test_bernstein_points_reproduce_the_polynomial_ends():
    rng = np.random.default_rng(1)
    c = rng.normal(size=(3, 10, 3))
    points = bernstein_points(c)
    pp = PiecewisePolynomial(np.ones(3), c)
    assert np.allclose(points[:, 0], pp.evaluate(np.arange(3.0)))
    assert np.allclose(points[:, -1], c.sum(axis=1))


# ---- grid search ----------------------------------------------------------------------------
def test_conflict_table_is_symmetric_and_holds_vertex_swap_and_downwash_conflicts():
    table = conflict_table([2.3, 2.3, 1.07])
    L = table.shape[2] // 2
    assert table[WAIT, WAIT, L, L, L]                                   # same cell
    assert table[WAIT, WAIT, L, L, L + 1]                               # right below: downwash
    assert not table[WAIT, WAIT, L + 1, L, L]                           # side by side is fine
    assert table[0, 1, L + 1, L, L]                                     # head-on swap along x
    assert table[0, 0, L + 1, L, L]                                     # following
    for m1 in range(7):
        for m2 in range(7):
            assert np.array_equal(table[m1, m2], table[m2, m1][::-1, ::-1, ::-1])


def test_ecbs_corridor_swap_needs_a_detour_and_respects_its_bound():
    free = np.zeros((7, 3, 1), bool)
    free[:, 1, 0] = True
    free[3, 0, 0] = True                                                # one siding off a corridor
    result = plan_paths(free, [[0, 1, 0], [6, 1, 0]], [[6, 1, 0], [0, 1, 0]], [2.5, 2.5, 1.0], suboptimality=1.0)
    assert result.status == "solved"
    assert find_conflicts(result.paths, conflict_table([2.5, 2.5, 1.0]))[0] == 0
    assert result.cost == result.lower_bound                            # w = 1: CBS, proven optimal
    assert result.cost > 6 + 6                                          # head-on: someone must give way
    assert np.any(np.all(result.paths == [3, 0, 0], axis=2))           # ... in the siding
    assert np.all(np.abs(np.diff(result.paths, axis=1)).sum(axis=2) <= 1)


def test_ecbs_reports_an_unreachable_goal():
    free = np.ones((5, 1, 1), bool)
    free[2] = False
    result = plan_paths(free, [[0, 0, 0]], [[4, 0, 0]], [3.0, 3.0, 1.0])
    assert result.status == "no_path" and result.paths is None


@pytest.mark.parametrize("pattern", ["swap", "random", "circle"])
def test_plan_swarm_is_clear_in_continuous_time(pattern):
    problem = swarm_problem("swarm", 6, pattern=pattern, seed=2)
    plan = plan_swarm(problem, time_limit=60)
    assert plan.status is SwarmStatus.PLANNED
    assert plan.sum_of_costs <= 1.5 * plan.lower_bound
    # every control point inside its corridor box, every corridor box clear for the planning ball
    corridors = safe_corridors(problem, plan.paths)
    for r, traj in enumerate(plan.trajectories):
        points = bernstein_points(traj.position.coefficients)
        assert np.all(points >= corridors[r, :, None, 0] - 1e-6) and np.all(points <= corridors[r, :, None, 1] + 1e-6)
        assert np.allclose(traj.position.evaluate([0.0, plan.makespan]), [problem.starts[r], problem.goals[r]])
    # the exact check agrees with dense sampling from above
    t = np.linspace(0, plan.makespan, 4001)
    P = np.stack([traj.position.evaluate(t) for traj in plan.trajectories]) / problem.semi_axes
    dense = min(np.linalg.norm(P[i] - P[j], axis=1).min() for i in range(6) for j in range(i + 1, 6))
    assert 2.0 <= plan.min_pair_scaled <= dense + 1e-9
    assert plan.min_clearance >= problem.margin - 1e-6


def test_separating_halfspaces_hold_for_the_waypoints():
    problem = swarm_problem("swarm", 6)
    plan = plan_swarm(problem)
    W = waypoints_of(problem, plan.paths)
    planes = separating_halfspaces(problem, W, safe_corridors(problem, plan.paths))
    assert any(planes[r][k] for r in range(6) for k in range(len(planes[0])))
    for r in range(6):
        for k, step in enumerate(planes[r]):
            for a, b in step:
                assert a @ W[r, k] <= b + 1e-9 and a @ W[r, k + 1] <= b + 1e-9


def test_a_swarm_flies_without_overlap():
    from flatpilot.teams.flight import fly_swarm

    plan = plan_swarm(swarm_problem("swarm", 4))
    flight = fly_swarm(plan, dt=0.004, record_every=5)
    assert flight.completed and flight.min_pair_scaled >= 2.0 and flight.min_clearance > 0
    assert flight.rmse.shape == (4,) and np.all(flight.rmse < 0.05)
    assert bool(flight)


# ---- bad input: exit 2 before any search ----------------------------------------------------
def _world():
    from flatpilot.world import builtin_world

    return builtin_world("swarm")


@pytest.mark.parametrize("starts, goals, message", [
    ([[0.75, 4.05, 1.35], [0.75, 4.05, 1.5]], [[7.2, 4, 1.4], [7.2, 5, 1.4]], "overlap"),
    ([[0.75, 4.05, 1.35], [0.75, 5.05, 1.35]], [[7.2, 4, 1.4], [7.2, 4.1, 1.4]], "overlap"),
    ([[0.75, 4.05, 1.35]], [[2.0, 0.7, 1.4]], "inside an obstacle"),
    ([[0.75, 4.05, 1.35]], [[9.0, 4.0, 1.4]], "outside the bounds"),
])
def test_bad_starts_and_goals_are_refused(starts, goals, message):
    with pytest.raises(InvalidInput, match=message):
        SwarmProblem(_world(), starts, goals)


def test_more_robots_than_free_cells_is_refused():
    from flatpilot.world import Bounds, World

    world = World(Bounds([0, 0, 0], [1.2, 1.2, 1.2]), [])
    starts = np.stack(np.meshgrid(*[np.linspace(0.2, 1.0, 3)] * 3), -1).reshape(-1, 3)[:14]
    with pytest.raises(InvalidInput, match="free cells"):
        SwarmProblem(world, starts, starts[::-1], semi_axes=[0.05, 0.05, 0.05], radius=0.05, resolution=0.3)


def test_cli_corridor_report_and_bad_input(tmp_path, capsys):
    from flatpilot.cli import main

    out = tmp_path / "team"
    assert main(["team", "--robots", "5", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {"min_pair_distance", "min_clearance", "makespan", "rmse"} <= set(summary)
    assert len(summary["rmse"]) == 5 and summary["min_pair_scaled"] >= 2
    assert (out / "crazyswarm" / "crazyflies.yaml").read_text().count("initialPosition") == 5
    scene = json.loads((out / "scene.json").read_text())
    assert [m["robot"] for m in scene["markers"]] == list(range(5))
    bad = tmp_path / "bad.toml"
    bad.write_text('[team]\nworld = "swarm"\nstarts = [[0.75, 4.05, 1.35], [0.75, 4.05, 1.45]]\n'
                   'goals = [[7.2, 4, 1.4], [7.2, 5, 1.4]]\n')
    assert main(["team", str(bad), "--out", str(tmp_path / "never")]) == 2
    assert "overlap" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


# ---- the mixed-integer program's warm start -------------------------------------------------
def test_prioritized_start_is_feasible_and_scip_keeps_it():
    from flatpilot.teams import team_scenario
    from flatpilot.teams.formulation import build_program, default_samples
    from flatpilot.teams.planner import complete_start, prioritized_start
    from flatpilot.teams.solvers import solve_program

    problem = team_scenario("window_swap", n_robots=2, n_steps=10)
    states = prioritized_start(problem, time_limit=40)
    assert states is not None
    program = build_program(problem, default_samples(problem), "snap_squared")
    x = complete_start(program, states)
    assert x is not None and np.allclose(x[:program.n_states], states)
    rows = program.A @ x
    assert np.all(rows >= program.row_lower - 1e-6) and np.all(rows <= program.row_upper + 1e-6)
    binary = program.integrality == 1
    assert np.allclose(x[binary], np.round(x[binary]), atol=1e-6)
    start_cost = sum(x[cols] @ weight @ x[cols] for cols, weight in program.quadratic)
    progress = []
    outcome = solve_program(program, "scip", time_limit=3.0, start=x, progress=progress)
    assert outcome.x is not None and outcome.objective <= start_cost * (1 + 1e-6)      # never worse than its start
    assert progress and all(t2 >= t1 for (t1, _, _), (t2, _, _) in zip(progress, progress[1:]))
    assert all(bound <= incumbent * (1 + 1e-9) for _, incumbent, bound in progress)


def test_goal_markers_name_their_robot_and_the_scene_checks_it():
    from flatpilot.teams import swarm_scene
    from flatpilot.viz.scene import validate_scene

    plan = plan_swarm(swarm_problem("swarm", 3))
    scene = swarm_scene(plan)
    checked = validate_scene(scene)
    assert [m["robot"] for m in checked["markers"]] == [0, 1, 2]
    assert [m["position"].tolist() for m in checked["markers"]] == plan.problem.goals.tolist()
    scene["markers"][0]["robot"] = -1
    with pytest.raises(InvalidInput, match=r'scene\["markers"\]\[0\]\["robot"\]'):
        validate_scene(scene)
