"""What makes flatpilot safe to point at a user's folders: checks run before any work, reports
replace only reports, gains know their vehicle, and files from the ecosystem read."""

import json

import numpy as np
import pytest

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.scenario import builtin_scenario, builtin_scenario_names, parse_scenario
from flatpilot.scenario.builtin import builtin_scenario_text
from flatpilot.scenario import checks, pipeline
from flatpilot.output import MARKER, owned_files


class Searched(Exception):
    """Raised by the patched search: the pipeline got past its checks."""


@pytest.fixture
def no_search(monkeypatch):
    def refuse(*args, **kwargs):
        raise Searched("the search ran")

    monkeypatch.setattr(pipeline, "_search", refuse)


def _scenario(tmp_path, extra_controller="", extra_mission="", simulation=""):
    text = builtin_scenario_text("window").replace('kind = "se3"', 'kind = "se3"\n' + extra_controller)
    text = text.replace("landing_tolerance = 0.10", "landing_tolerance = 0.10\n" + extra_mission)
    text += simulation
    path = tmp_path / "s.toml"
    path.write_text(text)
    from flatpilot.scenario import load_scenario

    return load_scenario(path)


@pytest.mark.parametrize("controller, error", [
    ('gains_file = "corrupt.toml"', FileFormatError),
    ('gains_file = "absent.toml"', FileFormatError),
    ("[controller.gains]\nk_x = [1.0, 2.0]", InvalidInput),
    ("[controller.gains]\nk_q = 1.0", InvalidInput),
])
def test_gains_are_checked_before_the_search(tmp_path, no_search, controller, error):
    (tmp_path / "corrupt.toml").write_text("format = \n")
    with pytest.raises(error):
        pipeline.fly(_scenario(tmp_path, extra_controller=controller))


def test_a_valid_scenario_reaches_the_search(tmp_path, no_search):
    """The patched search is reached when nothing is wrong (so the tests above prove an order)."""
    with pytest.raises(Searched):
        pipeline.fly(_scenario(tmp_path))


def test_the_output_folder_is_checked_before_the_flight(tmp_path, monkeypatch, capsys):
    from flatpilot.cli import main

    monkeypatch.setattr(pipeline, "fly", lambda *a, **k: pytest.fail("flew before checking --out"))
    (tmp_path / "taken").write_text("a file")
    assert main(["fly", "window", "--out", str(tmp_path / "taken" / "r")]) == 2
    assert "--out" in capsys.readouterr().err


def test_the_memory_limit_can_be_raised(tmp_path, monkeypatch):
    scenario = _scenario(tmp_path, simulation="\n[simulation]\ndt = 1e-7\n")
    report = pipeline.FlightReport(scenario)
    monkeypatch.setenv("FLATPILOT_MEMORY_LIMIT", "4GiB")
    with pytest.raises(InvalidInput, match=r"\[simulation\] dt: the flight history needs about .* 4.0 GiB"):
        pipeline._validate(report)
    monkeypatch.setenv("FLATPILOT_MEMORY_LIMIT", "1TiB")
    params, radius = pipeline._validate(report)
    assert radius == pytest.approx(0.1)


def test_the_endpoint_check_agrees_with_the_grid_search():
    """Every start the up-front check passes, the search's grid has free; every start it refuses,
    the grid has occupied (random points near the window wall, three resolutions)."""
    from flatpilot.world import builtin_world, rasterize

    world = builtin_world("window")
    rng = np.random.default_rng(3)
    verdicts = set()
    for resolution in (0.05, 0.1, 0.2):
        planner = parse_scenario(f"[planner]\nresolution = {resolution}\n[mission]\nstart = [1, 1, 1]\ngoal = [2, 2, 2]").planner
        grid = rasterize(world, resolution, 0.1 + planner.safety_margin)
        points = np.column_stack([rng.uniform(4.3, 5.7, 300), rng.uniform(0.01, 5.99, 300), rng.uniform(0.01, 3.99, 300)])
        for p in points[world.distance(points) > 0]:
            try:
                checks.check_clearance(world, "mission.start", p, 0.1, planner)
                accepted = True
            except InvalidInput:
                accepted = False
            free = not grid.occupied[tuple(grid.world_to_cell(p[None])[0])]
            assert accepted == free, (p, resolution)
            verdicts.add(accepted)
    assert verdicts == {True, False}


def test_a_report_folder_is_replaced_only_by_a_report(tmp_path, enclosed_goal_toml):
    from flatpilot.scenario.report import write_report

    report = pipeline.fly(parse_scenario(enclosed_goal_toml, source="closed.toml"))
    out = write_report(report, tmp_path / "r")
    written = owned_files(out)
    assert written == {p.name for p in out.iterdir()} - {MARKER} and "summary.json" in written
    (out / "summary.json").write_text("{}")                       # a flatpilot file, changed: still ours
    write_report(report, out)
    assert json.loads((out / "summary.json").read_text())["status"] == "NO_PATH"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]      # no temporary or old folders left
    (out / "notes.md").write_text("mine")
    with pytest.raises(InvalidInput, match="notes.md"):
        write_report(report, out)
    assert (out / "notes.md").read_text() == "mine"


def test_gains_identity_refuses_the_wrong_vehicle_unless_allowed(tmp_path):
    from flatpilot.control import SE3Controller
    from flatpilot.scenario.schema import ControllerSpec
    from flatpilot.tuning.gains import save_gains
    from flatpilot.vehicles import preset

    cf, hb = preset("crazyflie"), preset("hummingbird")
    tuned = SE3Controller(cf).with_gains_vector(1.2 * SE3Controller(cf).gains_vector())
    path = save_gains(tmp_path / "gains.toml", tuned, vehicle="crazyflie")
    with pytest.raises(InvalidInput, match="tuned for crazyflie .* not for this vehicle, hummingbird"):
        pipeline.build_controller(ControllerSpec(gains_file=str(path)), hb)
    loose = pipeline.build_controller(ControllerSpec(gains_file=str(path), allow_vehicle_mismatch=True), hb)
    assert np.allclose(loose.gains_vector()[:3], tuned.gains_vector()[:3])
    heavier = cf.replace(mass=cf.mass * 1.01)
    with pytest.raises(InvalidInput, match="mass"):
        pipeline.build_controller(ControllerSpec(gains_file=str(path)), heavier)


@pytest.mark.parametrize("name", [n for n in builtin_scenario_names()
                                  if builtin_scenario(n).robot == "quadrotor" and builtin_scenario(n).payload is None])
def test_every_template_shows_the_gains_file_line(tmp_path, name):
    from flatpilot.control import SE3Controller
    from flatpilot.tuning.gains import save_gains
    from flatpilot.vehicles import preset

    text = builtin_scenario_text(name)
    assert "\n# gains_file = " in text and "\n# allow_vehicle_mismatch = " in text
    scenario = builtin_scenario(name)
    save_gains(tmp_path / "gains.toml", SE3Controller(preset(scenario.vehicle.preset)))
    uncommented = text.replace("# gains_file = ", "gains_file = ").replace("# allow_vehicle_mismatch = ", "allow_vehicle_mismatch = ")
    parsed = parse_scenario(uncommented, source=f"{name}.toml", base_dir=tmp_path)
    assert parsed.controller.gains_file == str(tmp_path / "gains.toml") and parsed.controller.allow_vehicle_mismatch is False


def test_a_rotorpy_course_world_gives_start_and_goal(tmp_path):
    """A RotorPy world with start, goal and planning hints; the scenario names neither point."""
    world = {"bounds": {"extents": [0, 10, 0, 6, 0, 4]}, "blocks": [{"extents": [4, 5, 0, 4, 0, 4], "color": [1, 0, 0]}],
             "start": [1.0, 1.0, 1.0], "goal": [8.0, 1.0, 1.0], "resolution": [0.25, 0.25, 0.25], "margin": 0.3,
             "expected_path_length": 9.5}
    (tmp_path / "course.json").write_text(json.dumps(world))
    (tmp_path / "s.toml").write_text('[world]\nfile = "course.json"\n[vehicle]\nradius = 0.1\n[planner]\nresolution = 0.1\n')
    from flatpilot.scenario import load_scenario

    report = pipeline.plan(load_scenario(tmp_path / "s.toml"))
    assert report.scenario.mission.start == (1.0, 1.0, 1.0) and report.scenario.mission.goal == (8.0, 1.0, 1.0)
    assert report.trajectory is not None
    assert np.allclose(report.trajectory.flat_outputs(np.array([report.trajectory.duration]))[0, :3], [8, 1, 1])
    given = load_scenario(tmp_path / "s.toml")
    mission = parse_scenario('[mission]\nstart = [1, 5, 1]\ngoal = [8, 5, 1]').mission
    assert checks.mission_from_world(given.replace(mission=mission), report.world).mission is mission


def test_crazyswarm_csv_as_its_tools_write_it_reads_exactly(tmp_path):
    """Trailing commas, a blank line, CRLF ends and spaces: the same trajectory as the plain file."""
    from flatpilot.trajectory import min_snap_trajectory
    from flatpilot.trajectory.export import from_crazyflie_csv, to_crazyflie_csv

    traj = min_snap_trajectory([[0, 0, 1], [1, 0.5, 1.2], [2, 1, 1], [2.5, 2, 1.5]], [1.0, 1.5, 1.2], yaw=0.3)
    lines = to_crazyflie_csv(traj).splitlines()
    swarm = "\r\n".join([lines[0] + ","] + [" , ".join(line.split(",")) + "," for line in lines[1:2]] + [""] +
                        [line + "," for line in lines[2:]]) + "\r\n\r\n"
    path = tmp_path / "swarm.csv"
    path.write_bytes(swarm.encode())
    t = np.linspace(0.0, traj.duration, 50)
    for source in (path, swarm):
        back = from_crazyflie_csv(source)
        assert np.allclose(back.flat_outputs(t), traj.flat_outputs(t), rtol=0, atol=1e-12)
