"""The payload missions end to end: the built-ins from the command line, the summary against the flown
states recomputed independently, the report's plots and viewer, the window mission's verdicts, and
the report folder's ownership rules."""

import json
import re

import numpy as np
import pytest

from flatpilot.cli import main
from flatpilot.scenario import builtin_scenario, parse_scenario
from flatpilot.scenario.builtin import builtin_scenario_text


def _point_box(p, lo, hi):
    """Distance (m) of points (..., 3) to boxes (B, 3): (..., B)."""
    return np.linalg.norm(p[..., None, :] - np.clip(p[..., None, :], lo, hi), axis=-1)


def _brute_clearances(bounds, lo, hi, xq, xl, rq, rl, n=401):
    """Clearances of the two spheres and the cable, the cable sampled at ``n`` points (an upper bound)."""
    blo, bhi = bounds[[0, 2, 4]], bounds[[1, 3, 5]]
    inside = lambda p: np.minimum((p - blo).min(-1), (bhi - p).min(-1))  # noqa: E731
    dist = lambda p: np.minimum(_point_box(p, lo, hi).min(-1), inside(p))  # noqa: E731
    s = np.linspace(0.0, 1.0, n)[:, None, None]
    cable = dist((1 - s) * xq[None] + s * xl[None]).min(axis=0)
    return np.array([dist(xq) - rq, dist(xl) - rl, cable])


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """``flatpilot fly payload`` (no animation) in a fresh folder: (exit code, report folder, stdout)."""
    folder = tmp_path_factory.mktemp("payload")
    out = folder / "report"
    code = main(["fly", "payload", "--out", str(out), "--quiet", "--no-animation"])
    return code, out


def test_the_payload_builtin_delivers_the_load_from_the_command_line(flown):
    code, out = flown
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0 and summary["status"] == "SUCCESS", summary["message"]
    m = summary["metrics"]
    assert m["payload_goal_error"] <= 0.05 and m["slack_time"] == 0.0 and m["taut_at_end"]
    assert set(m["clearance"]) == {"quadrotor", "load", "cable"} and min(m["clearance"].values()) > 0
    assert m["min_tension"] > 0 and 0 < m["max_cable_angle"] < np.pi / 2 and m["collision_time"] is None
    for name in ("summary.json", "scenario.toml", "load_trajectory.json", "flight.npz", "flight.csv", "world.png",
                 "views.png", "tracking.png", "index.html"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "flight.gif").exists()


def test_the_summary_agrees_with_the_flown_states_recomputed_independently(flown):
    _, out = flown
    m = json.loads((out / "summary.json").read_text())["metrics"]
    s = builtin_scenario("payload")
    data = np.load(out / "flight.npz")
    x = data["states"]
    L = float(data["cable_length"])
    assert L == s.payload.cable_length
    q = x[:, 6:9]
    assert m["payload_goal_error"] == pytest.approx(np.linalg.norm(x[-1, :3] - s.mission.goal), abs=1e-12)
    assert m["min_tension"] == pytest.approx(data["tension"][:-1].min(), abs=1e-12)
    angle = np.arccos(np.clip(-q[:, 2] / np.linalg.norm(q, axis=1), -1, 1))
    assert m["max_cable_angle"] == pytest.approx(angle.max(), abs=1e-12)
    assert m["slack_time"] == pytest.approx(s.simulation.dt * np.count_nonzero(np.linalg.norm(q, axis=1)[:-1] < 1 - 1e-9))
    # clearances: the quadrotor from the state (x_L - L q), brute force against the scenario's boxes
    bounds = np.array(s.world.bounds)
    boxes = np.array(s.world.boxes)
    lo, hi = boxes[:, [0, 2, 4]], boxes[:, [1, 3, 5]]
    every = slice(None, None, 7)
    xl, xq = x[every, :3], x[every, :3] - L * q[every]
    brute = _brute_clearances(bounds, lo, hi, xq, xl, s.vehicle.radius, s.payload.load_radius)
    recorded = data["clearance"][:, every]
    assert np.allclose(recorded[:2], brute[:2], atol=1e-9)
    assert np.all(recorded[2] <= brute[2] + 1e-12) and np.allclose(recorded[2], brute[2], atol=L / 400)
    for k, body in enumerate(("quadrotor", "load", "cable")):
        assert m["clearance"][body] == pytest.approx(data["clearance"][k].min(), abs=1e-12)
        assert m["clearance"][body] <= brute[k].min() + 1e-12


def test_the_plots_and_the_viewer_show_the_cable_and_the_load(flown):
    _, out = flown
    page = (out / "index.html").read_text(encoding="utf-8")
    scene = json.loads(re.search(r'<script id="flatpilot-scene" type="application/json">(.*?)</script>', page, re.S).group(1))
    robot = scene["robots"][0]
    assert robot["load_radius"] == pytest.approx(builtin_scenario("payload").payload.load_radius)
    assert len(robot["load"]["p"]) == len(robot["flown"]["p"]) == len(robot["load"]["t"])
    cable = np.linalg.norm(np.array(robot["flown"]["p"]) - np.array(robot["load"]["p"]), axis=1)
    assert np.allclose(cable, builtin_scenario("payload").payload.cable_length, atol=1e-3)   # taut all along
    assert "loadPosition" in page and "drawLoad" in page
    csv = (out / "flight.csv").read_text().splitlines()
    assert csv[0].startswith("t,x_L,y_L,z_L") and "tension" in csv[0] and "cable_angle" in csv[0]


def test_the_scene_without_a_load_is_written_as_before():
    """A robot without a load keeps its JSON: no new key appears in the viewer's page."""
    from flatpilot.viz.scene import build_scene, robot
    from flatpilot.viz.viewer import _jsonable
    from flatpilot.viz.scene import validate_scene

    plain = build_scene("x", [0, 1, 0, 1, 0, 1], robots=[robot("r", 0.1, "x", path=[[0.1, 0.1, 0.1]])])
    assert set(_jsonable(validate_scene(plain))["robots"][0]) == {"name", "arm_length", "frame", "path", "planned", "flown"}


# ---------------------------------------------------------------------------------------------
def _window_toml(**window):
    """The built-in payload-window scenario with ``[payload.window]`` keys changed (the table's first)."""
    text = builtin_scenario_text("payload-window")
    for key, value in window.items():
        text, count = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert count == 1, key
    return text


def test_the_builtin_window_is_lower_than_the_cable():
    s = builtin_scenario("payload-window")
    height = s.payload.window.opening_upper[1] - s.payload.window.opening_lower[1]
    assert height < s.payload.cable_length
    assert height < s.payload.cable_length + s.vehicle.radius + s.payload.load_radius   # the hanging pair cannot pass


def test_a_window_no_planner_can_pass_is_exit_1_with_the_reason_and_a_report(tmp_path, capsys):
    """4.4 m in 0.4 s from rest to rest is beyond the rotors: the mission fails honestly, status 1."""
    scenario = tmp_path / "hurried.toml"
    scenario.write_text(_window_toml(duration=0.4, max_iter=3, steps=0, start_top="2.1", dt=0.05))
    out = tmp_path / "report"
    assert main(["fly", str(scenario), "--out", str(out), "--no-animation"]) == 1
    stdout = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "INFEASIBLE" and "window planner" in summary["message"]
    reason = summary["metrics"]["window_planner"]["reason"]
    assert reason and reason in summary["message"] and "mission failed" in stdout
    assert (out / "index.html").exists() and (out / "world.png").exists() and not (out / "flight.npz").exists()
    # the folder is flatpilot's: flying again replaces it; a folder with a user's file is refused untouched
    assert main(["fly", str(scenario), "--out", str(out), "--quiet", "--no-animation"]) == 1
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert main(["fly", str(scenario), "--out", str(mine), "--quiet"]) == 2
    assert [p.name for p in mine.iterdir()] == ["notes.txt"] and (mine / "notes.txt").read_text() == "mine"


TALL = """
name = "tall-window"
[world]
bounds = [-2.0, 3.0, -1.5, 1.5, 0.0, 3.0]
[vehicle]
preset = "hummingbird"
radius = 0.2
[payload]
mass = 0.1
cable_length = 0.6
[payload.window]
opening_lower = [-0.8, LOWER]
opening_upper = [0.8, 2.8]
[mission]
start = [-1.2, 0.0, 1.0]
goal = [2.0, 0.0, 1.0]
landing_tolerance = 0.05
[simulation]
settle_time = 1.5
"""


def _straight_plan(params, window, start, goal, quad_radius, room):
    """A stand-in planner: the rest-to-rest straight line, certified by nothing but the judge."""
    from flatpilot.trajectory.payload_flatness import load_reference
    from flatpilot.trajectory.payload_window import WindowPlan, WindowStatus

    ref = load_reference(np.vstack([start, goal]), [4.0], order=7)
    return WindowPlan(WindowStatus.SOLVED, "", ref, {}, vias=np.zeros((0, 3)), segment_times=np.array([4.0]))


@pytest.mark.parametrize("lower, status, body", [(0.3, "SUCCESS", None), (1.2, "COLLIDED", "load")])
def test_a_window_plan_is_flown_and_judged_on_the_flown_states(monkeypatch, lower, status, body):
    """The window mission flies what the planner gives and judges it: a line through a tall opening
    succeeds; the same line into the wall below a raised opening is a collision of the load."""
    from flatpilot.scenario import payload_mission
    from flatpilot.scenario.pipeline import fly

    monkeypatch.setattr(payload_mission, "plan_window", _straight_plan)
    report = fly(parse_scenario(TALL.replace("LOWER", str(lower)), source="tall.toml"))
    assert report.status.name == status, report.message
    m = report.metrics
    assert m["window_planner"]["solved"] and m["slack_time"] == 0.0
    if body is None:
        assert m["payload_goal_error"] < 0.05 and min(m["clearance"].values()) > 0
    else:
        assert f"the {body}" in report.message and m["clearance"][body] <= 0 and m["collision_time"] > 0


def test_body_clearances_match_brute_force():
    from flatpilot.trajectory.payload_clearance import body_clearances
    from flatpilot.world import Bounds, Box, World

    rng = np.random.default_rng(7)
    lo = rng.uniform(0, 4, (6, 3))
    hi = lo + rng.uniform(0.2, 1.0, (6, 3))
    world = World(Bounds([0, 0, 0], [5, 5, 5]), [Box(a, b) for a, b in zip(lo, hi)])
    xq = rng.uniform(0.2, 4.8, (300, 3))
    d = rng.normal(size=(300, 3))
    xl = np.clip(xq + 0.8 * d / np.linalg.norm(d, axis=1, keepdims=True), 0.05, 4.95)
    got = body_clearances(world, xq, xl, 0.2, 0.05)
    ref = _brute_clearances(np.array([0, 5, 0, 5, 0, 5.0]), lo, hi, xq, xl, 0.2, 0.05, n=801)
    assert np.allclose(got[:2], ref[:2], atol=1e-12)
    assert np.all(got[2] <= ref[2] + 1e-12) and np.allclose(got[2], ref[2], atol=1e-3)


def test_the_hanging_pair_world_is_clear_exactly_where_the_hanging_stack_is():
    """A load position is clear of the search world by ``r`` iff the vertical segment up to the
    quadrotor is clear of the real boxes by ``r`` (brute force on random points)."""
    from flatpilot.scenario.payload_mission import _hanging_world
    from flatpilot.vehicles import preset
    from flatpilot.vehicles.payload import PayloadParams
    from flatpilot.world import Bounds, Box, World

    from flatpilot.scenario.payload_mission import PayloadOutcome, _search_reach

    world = World(Bounds([0, 0, 0], [6, 6, 4]), [Box([1, 1, 0], [2, 3, 1.5]), Box([3, 2, 2.5], [5, 3, 3])])
    params = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=0.7)
    s = parse_scenario("[mission]\nstart = [1, 1, 1]\ngoal = [2, 2, 1]\n[planner]\nsafety_margin = 0.0\n"
                       "[trajectory]\na_max = 0.0001\n")
    outcome = PayloadOutcome(params, 0.3, np.zeros(3))
    assert _search_reach(s, outcome) == pytest.approx(0.3, abs=1e-4)
    search = _hanging_world(s, world, outcome)
    rng = np.random.default_rng(3)
    p = rng.uniform([0.5, 0.5, 0.4], [5.5, 5.5, 2.9], (2000, 3))
    lo, hi = world.box_arrays()
    s = np.linspace(0, 0.7, 141)[:, None, None]
    stack = _point_box(p[None] + s * np.array([0, 0, 1.0]), lo, hi).min(axis=(0, 2))
    away = np.abs(stack - 0.3) > 0.01                     # off the boundary, where sampling decides
    assert np.array_equal((search.distance(p) > 0.3)[away], (stack > 0.3)[away])
    assert search.bounds.upper[2] == pytest.approx(4 - 0.7)


def test_a_payload_scenario_refuses_a_given_trajectory_before_any_work():
    from flatpilot.errors import InvalidInput
    from flatpilot.scenario.pipeline import fly

    with pytest.raises(InvalidInput, match="--trajectory: a payload scenario flies the load trajectory it plans"):
        fly(builtin_scenario("payload"), trajectory=object())


def test_the_plan_check_sees_the_quadrotor_and_the_cable_above_a_clear_load():
    """A load path clear of a ledge, but the quadrotor (0.6 m above) and the cable pass through it:
    the certified check names the leg; lowered by the hanging pair's height, the same path is clear."""
    from flatpilot.scenario.payload_mission import PayloadOutcome, _first_close_segment
    from flatpilot.trajectory.payload_flatness import load_reference
    from flatpilot.vehicles import preset
    from flatpilot.vehicles.payload import PayloadParams
    from flatpilot.world import Bounds, Box, World

    params = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=0.6, load_radius=0.05)
    world = World(Bounds([0, 0, 0], [6, 4, 4]), [Box([2.5, 0, 2.0], [3.5, 4, 2.2])])     # a ledge at 2 m
    outcome = PayloadOutcome(params, 0.2, np.zeros(3))
    legs = np.array([[1.0, 2.0, 1.0], [1.0, 2.0, 1.6], [5.0, 2.0, 1.6]])
    ref = load_reference(legs, [2.0, 5.0], order=7)
    assert _first_close_segment(world, ref, outcome) == 1                # the load is 0.35 m below the ledge
    lower = load_reference(legs - [0, 0, 0.5], [2.0, 5.0], order=7)
    assert _first_close_segment(world, lower, outcome) is None


def test_the_builtin_window_mission_swings_the_load_through_with_the_planners_certified_plan(monkeypatch):
    """``payload-window`` as built in, its planner warm-started from the swing its continuation
    reaches (``test_payload_window_below_cable.SWING``; from scratch the continuation takes about a
    minute, measured in RESULTS.md): the same certified plan is flown and judged by the mission,
    the load delivered within the tolerance, the cable taut, every body clear of the wall."""
    from flatpilot.scenario import payload_mission
    from flatpilot.scenario.pipeline import fly
    from flatpilot.trajectory.payload_window import plan_through_window, window_world

    from test_payload_window_below_cable import SWING

    def warm(params, window, start, goal, quad_radius, room):
        world = window_world(window.opening_lower, window.opening_upper, wall_x=window.wall_x,
                             room_lower=room.lower, room_upper=room.upper)
        return plan_through_window(params, world, start, goal, duration=window.duration, quad_radius=quad_radius,
                                   vias=window.vias, clearance=window.clearance, dt=window.dt, initial=SWING,
                                   max_iter=10)

    monkeypatch.setattr(payload_mission, "plan_window", warm)
    scenario = builtin_scenario("payload-window")
    report = fly(scenario)
    m = report.metrics
    assert report.status.name == "SUCCESS", report.message
    assert m["payload_goal_error"] < scenario.mission.landing_tolerance and m["slack_time"] == 0.0
    assert m["max_cable_angle"] > np.radians(30) and min(m["clearance"].values()) > 0.0
    assert m["window_planner"]["solved"] and min(m["window_planner"]["certified_clearance"].values()) >= 0.0
