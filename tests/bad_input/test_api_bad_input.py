"""The library on bad input: a flatpilot exception of the documented type naming the file, table,
key or argument, before any work, and no file written."""

from __future__ import annotations

import numpy as np
import pytest

from cases import BASE, GROUND, GROUND_SCENARIOS, PAYLOAD, PAYLOAD_SCENARIOS, RAW_SCENARIOS, SCENARIOS, SENTINEL, scenario_text
from conftest import snapshot
from flatpilot.errors import FileFormatError, FlatpilotError, InvalidInput


def _raises(error, fragment, call, *args, **kwargs):
    with pytest.raises(FlatpilotError) as info:
        call(*args, **kwargs)
    assert type(info.value) is error, (type(info.value), info.value)
    message = str(info.value)
    assert fragment in message and "\n" not in message, (fragment, message)


@pytest.mark.parametrize("case, changes, fragment, error", SCENARIOS + GROUND_SCENARIOS + PAYLOAD_SCENARIOS,
                         ids=[c[0] for c in SCENARIOS + GROUND_SCENARIOS + PAYLOAD_SCENARIOS])
def test_load_and_fly_raise_before_any_work(in_workspace, case, changes, fragment, error):
    from flatpilot.scenario import load_scenario
    from flatpilot.scenario.pipeline import fly

    path = in_workspace / f"api-{case}.toml"
    base = GROUND if case.startswith("ground-") else PAYLOAD if case.startswith("payload-") else BASE
    path.write_text(scenario_text(changes, base), encoding="utf-8")
    before = snapshot(in_workspace)
    _raises(error, fragment, lambda: fly(load_scenario(path)))
    assert snapshot(in_workspace) == before


@pytest.mark.parametrize("case, data, fragment, error", RAW_SCENARIOS, ids=[c[0] for c in RAW_SCENARIOS])
def test_load_scenario_names_a_file_that_is_no_scenario(in_workspace, case, data, fragment, error):
    from flatpilot.scenario import load_scenario

    path = in_workspace / f"raw-{case.removeprefix('scenario-')}.toml"
    path.write_bytes(data)
    _raises(error, fragment, load_scenario, path)


WORLD_FILES = [
    ("missing.json", "missing.json: no such world file"),
    ("folder.json", "folder.json: is a folder, expected a world file"),
    ("latin1.json", "latin1.json:1: not UTF-8 text (byte 0xe9)"),
    ("binary.json", "binary.json:2: not UTF-8"),
    ("broken.json", "broken.json:2: expected valid JSON"),
    ("list.json", "list.json:1: expected a JSON object"),
    ("empty.json", "empty.json: expected RotorPy keys"),
    ("inverted.json", "inverted.json: blocks[0]"),
    ("broken.toml", "broken.toml: expected valid TOML"),
    ("latin1.toml", "latin1.toml:2: not UTF-8"),
    ("nowhere/deeper.toml", "nowhere/deeper.toml: no such world file"),
]


@pytest.mark.parametrize("name, fragment", WORLD_FILES, ids=[n for n, _ in WORLD_FILES])
def test_read_world_names_the_file(in_workspace, name, fragment):
    from flatpilot.world import read_world

    _raises(FileFormatError, fragment, read_world, name)


ROTORPY_DATA = [
    ({"bounds": {"extents": [0, 5, 0, 5, 0]}}, "bounds.extents: expected 6 numbers"),
    ({"bounds": {"size": [5, 5, 5]}}, "bounds: expected {\"extents\""),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": 3}, "blocks: expected a list"),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": [{"color": [1, 0, 0]}]}, "blocks[0]: expected an object with 'extents'"),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": [{"extents": [0, 1, 0, 1, 0, "a"]}]}, "blocks[0].extents: expected a list of numbers"),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": [{"extents": [0, 1, 0, 1, 0, 1], "color": [1]}]}, "blocks[0].color: expected 3 or 4"),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "start": [1, 1]}, "start: expected 3 numbers"),
    ({"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "goal": "there"}, "goal: expected a list of numbers"),
    ({"bounds": {"extents": [5, 0, 0, 5, 0, 3]}}, "bounds.extents"),
    ({"format": "flatpilot-world", "version": 2, "bounds": [0, 1, 0, 1]}, "version: expected 1, got 2"),
    ({"format": "flatpilot-world", "version": 1, "bounds": [0, 1, 0, 1], "obstacles": [{"cone": 1}]}, "obstacles[0]: expected one of"),
    ({"format": "flatpilot-world", "version": 1, "bounds": [0, 1, 0, 1], "landmarks": {"pad": [1, 2, 3]}}, "landmarks.pad: expected 2 numbers"),
]


@pytest.mark.parametrize("data, fragment", ROTORPY_DATA, ids=[f for _, f in ROTORPY_DATA])
def test_world_from_dict_names_the_location(data, fragment):
    from flatpilot.world import world_from_dict

    _raises(FileFormatError, fragment, world_from_dict, data, source="w.json")


GAINS = [
    ("none.toml", FileFormatError, "none.toml: no such gains file"),
    ("folder.json", FileFormatError, "folder.json: is a folder, expected a gains file"),
    ("corrupt_gains.toml", FileFormatError, "corrupt_gains.toml: not valid TOML"),
    ("latin1_gains.toml", FileFormatError, "latin1_gains.toml:1: not UTF-8"),
    ("other_format.toml", FileFormatError, "other_format.toml: format: expected 'flatpilot-gains-2'"),
    ("unknown_gain.toml", FileFormatError, "unknown_gain.toml: gains: unknown gain 'kq'"),
    ("no_mass_gains.toml", FileFormatError, "no_mass_gains.toml: [vehicle]: missing 'mass'"),
    ("v1_gains.toml", InvalidInput, "v1_gains.toml: does not record the vehicle"),
    ("hummingbird_gains.toml", InvalidInput, "hummingbird_gains.toml: tuned for hummingbird (mass"),
]


@pytest.mark.parametrize("name, error, fragment", GAINS, ids=[g[0] for g in GAINS])
def test_load_gains_names_the_file(in_workspace, name, error, fragment):
    from flatpilot.tuning.gains import load_gains
    from flatpilot.vehicles import preset

    _raises(error, fragment, load_gains, name, preset("crazyflie"))


@pytest.mark.parametrize("name", ["hector", "lee2010", "nanoplus", "hummingbird"])
def test_crazyflie_gains_are_refused_for_every_other_preset(in_workspace, name):
    from flatpilot.tuning.gains import load_gains
    from flatpilot.vehicles import preset

    _raises(InvalidInput, f"not for this vehicle, {name}", load_gains, "crazyflie_gains.toml", preset(name))
    assert load_gains("crazyflie_gains.toml", preset(name), allow_vehicle_mismatch=True) is not None


def test_gains_for_the_same_vehicle_load(in_workspace):
    from flatpilot.control import SE3Controller
    from flatpilot.tuning.gains import load_gains
    from flatpilot.vehicles import preset

    assert isinstance(load_gains("crazyflie_gains.toml", preset("crazyflie")), SE3Controller)


CSV_ROW = ",".join(["1.0"] + ["0.0"] * 32)
CSV = [
    ("Duration,x^0\n" + ",".join(["1.0"] * 20) + "\n", "<csv text>:2: expected 33 finite numbers"),
    ("Duration\n" + CSV_ROW.replace("1.0", "-1.0", 1) + "\n", "<csv text>:2: expected 33 finite numbers with a positive duration"),
    ("Duration\n" + CSV_ROW.replace("1.0", "0", 1) + "\n", "<csv text>:2:"),
    ("Duration\n" + CSV_ROW + ",7\n", "<csv text>:2: expected 33 finite numbers"),
    ("Duration\n" + CSV_ROW.replace("0.0", "nan", 1) + "\n", "<csv text>:2: expected 33 finite numbers"),
    ("Duration\n" + CSV_ROW.replace("0.0", "x", 1) + "\n", "<csv text>:2: expected comma-separated numbers"),
    ("Duration\n\n\n", "<csv text>: no polynomial pieces"),
    (CSV_ROW + "\nDuration,x^0\n", "<csv text>:2: expected comma-separated numbers"),
]


@pytest.mark.parametrize("text, fragment", CSV, ids=[f"csv{i}" for i in range(len(CSV))])
def test_from_crazyflie_csv_names_the_line(text, fragment):
    from flatpilot.trajectory.export import from_crazyflie_csv

    _raises(FileFormatError, fragment, from_crazyflie_csv, text)


@pytest.mark.parametrize("name, fragment", [("missing.csv", "missing.csv: no such Crazyswarm trajectory CSV"),
                                            ("folder.json", "folder.json: is a folder"),
                                            ("latin1.json", "latin1.json:1: not UTF-8")])
def test_from_crazyflie_csv_names_the_file(in_workspace, name, fragment):
    from flatpilot.trajectory.export import from_crazyflie_csv

    _raises(FileFormatError, fragment, from_crazyflie_csv, name)


NAMES = ["", ".", "..", "../x", "/abs", "a/b", "a\\b", ".hidden", " x", "x ", "a:b", "a*b", "a?b", 'a"b', "a<b",
         "a>b", "a|b", "a\x00b", "x" * 101, 7]


@pytest.mark.parametrize("name", NAMES, ids=[repr(n) for n in NAMES])
def test_check_name_refuses_what_is_not_one_folder_name(name):
    from flatpilot.output import check_name

    _raises(InvalidInput, "report name: ", check_name, name, "report name")


@pytest.mark.parametrize("name", ["rubble", "window-2", "run_3.1", "Ünïcode", "x" * 100])
def test_check_name_accepts_plain_folder_names(name):
    from flatpilot.output import check_name

    assert check_name(name) == name


OUT = [
    (SENTINEL, "x: ", "exists and is not a folder"),
    (f"{SENTINEL}/sub", "x: ", "is a file, not a folder"),
    (f"{SENTINEL}/a/b/c", "x: ", "is a file, not a folder"),
]


@pytest.mark.parametrize("target, option, fragment", OUT, ids=[o[0] for o in OUT])
def test_output_folder_checks(in_workspace, target, option, fragment):
    from flatpilot.output import check_output_folder, claim_output_folder

    for call in (check_output_folder, claim_output_folder):
        before = snapshot(in_workspace)
        _raises(InvalidInput, fragment, call, target, "x")
        assert snapshot(in_workspace) == before


def test_a_user_folder_is_never_claimed(in_workspace):
    from flatpilot.output import claim_output_folder

    folder = in_workspace / "user-folder"
    folder.mkdir(exist_ok=True)
    (folder / "keep.txt").write_text("mine")
    _raises(InvalidInput, "has no flatpilot marker (keep.txt)", claim_output_folder, folder)
    assert sorted(p.name for p in folder.iterdir()) == ["keep.txt"]


def test_a_garbled_marker_does_not_make_a_folder_flatpilots(in_workspace):
    from flatpilot.output import MARKER, check_output_folder

    folder = in_workspace / "garbled"
    folder.mkdir(exist_ok=True)
    (folder / MARKER).write_text("not json")
    (folder / "data.bin").write_bytes(b"\x00")
    _raises(InvalidInput, "has no flatpilot marker (data.bin)", check_output_folder, folder)


@pytest.mark.parametrize("text", ["", "lots", "-1", "0", "1.5XB", "GiB", "1e", "1 2"])
def test_parse_memory_size_refuses(text):
    from flatpilot.scenario.memory import parse_memory_size

    with pytest.raises(ValueError, match="memory size"):
        parse_memory_size(text)


def test_a_bad_memory_limit_variable_is_named(monkeypatch):
    from flatpilot.scenario.memory import memory_limit

    monkeypatch.setenv("FLATPILOT_MEMORY_LIMIT", "plenty")
    _raises(InvalidInput, "FLATPILOT_MEMORY_LIMIT: expected a memory size", memory_limit)


def test_check_memory_names_the_key_the_estimate_and_the_knob():
    from flatpilot.scenario.memory import check_memory

    _raises(InvalidInput, "[simulation] dt: the flight history needs about 2.0 GiB, above the memory limit of 1.0 GiB",
            check_memory, "the flight history", 2 * 2**30, "[simulation] dt", limit=2**30)
    check_memory("the flight history", 2**29, "[simulation] dt", limit=2**30)  # below: nothing raised


def test_builtin_and_resolve_name_the_scenario(in_workspace):
    from flatpilot.scenario import builtin_scenario, resolve_scenario

    _raises(InvalidInput, "unknown built-in 'atlantis'", builtin_scenario, "atlantis")
    _raises(InvalidInput, "no such file 'absent.toml'", resolve_scenario, "absent.toml")
    _raises(FileFormatError, "folder.json: is a folder", resolve_scenario, "folder.json")


def test_build_vehicle_and_controller_name_the_key():
    from flatpilot.scenario.pipeline import build_controller, build_vehicle
    from flatpilot.scenario.schema import ControllerSpec, VehicleSpec
    from flatpilot.vehicles import preset

    _raises(InvalidInput, "vehicle.overrides: ", build_vehicle, VehicleSpec(overrides={"mass": -1.0}))
    _raises(InvalidInput, "controller.gains: unknown gain 'kq'", build_controller, ControllerSpec(gains={"kq": 1.0}),
            preset("crazyflie"))
    _raises(InvalidInput, "controller.gains: ", build_controller, ControllerSpec(gains={"k_x": np.array([-1.0])}),
            preset("crazyflie"))


def test_write_report_refuses_a_user_folder(in_workspace):
    """The library's report writer obeys the same rule as the command line."""
    from flatpilot.scenario import builtin_scenario
    from flatpilot.scenario.pipeline import FlightReport
    from flatpilot.scenario.report import write_report

    folder = in_workspace / "results"
    folder.mkdir(exist_ok=True)
    (folder / "summary.json").write_text("{}")
    (folder / SENTINEL).write_text("work")
    before = snapshot(in_workspace)
    _raises(InvalidInput, "has no flatpilot marker", write_report, FlightReport(builtin_scenario("window")), folder)
    assert snapshot(in_workspace) == before
