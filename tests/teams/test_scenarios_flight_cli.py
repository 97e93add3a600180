"""Built-in team scenarios, flying a plan in one batched simulation, the scene, and ``flatpilot team``."""

import argparse
import dataclasses
import json

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.teams import fly_team, plan_team, team_scenario, team_scenario_names, team_scene
from flatpilot.world import Box


@pytest.fixture(scope="module")
def window_plan():
    return plan_team(team_scenario("window_swap", n_robots=2, n_steps=8), solver="highs", time_limit=30)


@pytest.mark.parametrize("name", sorted(team_scenario_names()))
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_every_scenario_size_is_a_valid_problem(name, n):
    problem = team_scenario(name, n_robots=n)
    assert problem.n_robots == n and problem.n_steps == 20
    assert {tuple(r.goal) for r in problem.robots} != {tuple(r.start) for r in problem.robots} or name == "window_swap"


def test_window_swap_robots_trade_places():
    problem = team_scenario("window_swap", n_robots=4)
    starts = {tuple(r.start) for r in problem.robots}
    assert all(tuple(r.goal) in starts for r in problem.robots)
    assert all((r.start[0] - 3) * (r.goal[0] - 3) < 0 for r in problem.robots)      # across the wall


@pytest.mark.parametrize("kwargs, message", [({"n_robots": 7}, "n_robots"), ({"n_robots": 2, "n_steps": 1}, "n_steps")])
def test_bad_scenario_arguments_raise(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        team_scenario("window_swap", **kwargs)
    with pytest.raises(InvalidInput, match="unknown name"):
        team_scenario("window", 2)


def test_fly_team_flies_every_robot_in_one_simulation_without_contact(window_plan):
    assert window_plan
    flight = fly_team(window_plan)
    assert flight and flight.completed and not flight.contacts
    assert flight.result.positions.shape[1:] == (2, 3)
    assert flight.controller == "SE3Controller"
    assert flight.min_obstacle_gap > 0 and flight.min_robot_gap > 0
    # the SE(3) law does not model the Crazyflie's rotor drag: at the plan's speeds it lags by up to 7 cm
    assert flight.max_tracking_error < 2 * window_plan.problem.clearance


def test_fly_team_reports_a_box_meeting_an_obstacle(window_plan):
    problem = window_plan.problem
    t = np.linspace(0, problem.horizon, 801)
    path = window_plan.positions(t)[0]
    in_window = path[np.argmin(np.abs(path[:, 0] - 3.0))]         # robot 0 in the window, far from every start
    blocked = dataclasses.replace(problem, obstacles=problem.obstacles + (Box(in_window - 0.02, in_window + 0.02),))
    flight = fly_team(dataclasses.replace(window_plan, problem=blocked))
    assert not flight and any("meets obstacle 4" in c for c in flight.contacts)


def test_scene_has_every_robot_planned_and_flown(window_plan):
    from flatpilot.viz.scene import validate_scene

    scene = validate_scene(team_scene(window_plan, fly_team(window_plan)))
    assert len(scene["robots"]) == 2 and len(scene["boxes"]) == 4
    assert all("planned" in r and "flown" in r and "path" in r for r in scene["robots"])


def _run(argv):
    from flatpilot.cli.team import add_team_parser, run_team

    sub = argparse.ArgumentParser(prog="flatpilot").add_subparsers(dest="command")
    return run_team(add_team_parser(sub).parse_args(argv))


def test_cli_plans_flies_and_writes_the_report(tmp_path, capsys):
    code = _run(["window_swap", "--robots", "2", "--steps", "8", "--solver", "highs", "--out", str(tmp_path), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["ok"] and summary["plan"]["clear"]
    assert {"plan.json", "scene.json", "index.html", "scene.png"} <= {p.name for p in tmp_path.iterdir()}
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert len(plan["trajectories"]) == 2


@pytest.mark.parametrize("argv", [["window_swap", "--robots", "9"], ["nowhere"], ["window_swap", "--steps", "1"]])
def test_cli_bad_input_is_one_line_and_exit_code_2(argv, capsys):
    assert _run(argv + ["--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flatpilot team: error:") and "\n" not in err


def test_cli_mission_failure_is_exit_code_1(tmp_path, capsys):
    code = _run(["window_swap", "--robots", "2", "--steps", "8", "--solver", "highs", "--time-limit", "0.001",
                 "--out", str(tmp_path), "--quiet"])
    assert code == 1                                                 # no solution within a millisecond
    assert json.loads((tmp_path / "plan.json").read_text())["summary"]["status"] == "timed_out"
