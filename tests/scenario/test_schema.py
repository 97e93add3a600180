"""Scenario files: every built-in parses; bad files fail with file, table, key and expectation."""

import pytest

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.scenario import builtin_scenario, builtin_scenario_names, load_scenario, parse_scenario
from flatpilot.scenario.builtin import builtin_scenario_text

MINIMAL = "[mission]\nstart = [1.0, 1.0, 1.0]\ngoal = [2.0, 2.0, 1.0]\n"


def test_every_builtin_parses_and_has_a_description():
    names = builtin_scenario_names()
    assert {"rubble", "window", "forest", "maze"} <= set(names)
    for name, text in names.items():
        assert text and builtin_scenario(name).name == name


def test_defaults_fill_what_a_file_leaves_out():
    s = parse_scenario(MINIMAL)
    assert s.world.builtin == "rubble" and s.trajectory.order == 4 and s.simulation.dt == 0.002
    assert s.mission.start == (1.0, 1.0, 1.0) and not s.mission.land


@pytest.mark.parametrize(
    "extra, message",
    [
        ("[planner]\nresolution = -0.1\n", r"x.toml: \[planner\] resolution: expected a positive number, got -0.1"),
        ("[planner]\nalgorithm = 'bfs'\n", r"\[planner\] algorithm: expected one of astar, dijkstra, jps, rrtstar, prm"),
        ("[trajectory]\nv_max = 'fast'\n", r"\[trajectory\] v_max: expected a number"),
        ("[controller]\nkind = 'lqr'\n", r"\[controller\] kind: expected one of se3, so3, pd"),
        ("[simulation]\nsteps = 3\n", r"\[simulation\] unknown key 'steps'"),
        ("[wheather]\nwind = 1\n", r"unknown key 'wheather'"),
        ("[world]\nbuiltin = 'window'\nfile = 'w.json'\n", r"\[world\] give one of builtin, file"),
        ("[world]\nboxes = [[0, 1, 0, 1, 0, 1]]\nbuiltin = 'x'\n", r"\[world\] bounds: inline obstacles need bounds"),
        ("[disturbances]\nwind = [1, 2]\n", r"\[disturbances\] wind: expected a list of 3 numbers"),
        ("[vehicle]\nmotor_dynamics = 1\n", r"\[vehicle\] motor_dynamics: expected true or false"),
    ],
)
def test_bad_values_name_file_table_and_key(extra, message):
    with pytest.raises(InvalidInput, match=message):
        parse_scenario(MINIMAL + extra, source="x.toml")


def test_missing_mission_and_broken_toml():
    with pytest.raises(InvalidInput, match=r"\[mission\] start: missing"):
        parse_scenario("[planner]\nresolution = 0.1\n", source="y.toml")
    with pytest.raises(InvalidInput, match=r"\[mission\] goal: missing"):
        parse_scenario("[mission]\nstart = [0, 0, 1]\n", source="y.toml")
    with pytest.raises(FileFormatError, match="y.toml"):
        parse_scenario("[mission\nstart = 1", source="y.toml")


def test_files_resolve_relative_paths_and_missing_files_are_named(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(builtin_scenario_text("window").replace('builtin = "window"', 'file = "room.json"'))
    assert load_scenario(path).world.file == str(tmp_path / "room.json")
    with pytest.raises(FileFormatError, match="nope.toml: no such scenario file"):
        load_scenario(tmp_path / "nope.toml")
