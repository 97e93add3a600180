"""The main job end to end: plan, repair, fly, judge; honest failures."""

import dataclasses

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.scenario import builtin_scenario, parse_scenario
from flatpilot.scenario.pipeline import MissionStatus, fly, plan


def test_window_is_flown_through_the_gap_without_collision():
    report = fly(builtin_scenario("window"))
    assert report.status is MissionStatus.SUCCESS, report.message
    assert report.metrics["goal_error"] < 0.1 and report.metrics["collision_time"] is None
    # independent check: every planned point keeps the vehicle radius from the wall
    t = np.linspace(0, report.trajectory.duration, 3000)
    planned = report.trajectory.flat_outputs(t)[:, 0:3]
    assert report.world.distance(planned).min() > report.radius
    flown = report.result.positions
    assert report.world.distance(flown).min() > report.radius
    # it really went through the window: crossed the wall plane
    assert planned[:, 0].min() < 5.0 < planned[:, 0].max()
    assert set(report.timings) >= {"world", "search", "trajectory", "feasibility", "simulate", "metrics"}


def test_rubble_lands_on_the_pad():
    report = fly(builtin_scenario("rubble"))
    assert report.status is MissionStatus.SUCCESS, report.message
    pad = report.world.landmarks["pad"]
    landed = report.result.positions[-1]
    assert np.linalg.norm(landed[:2] - pad[:2]) < 0.1 and abs(landed[2] - pad[2] - 0.05) < 0.1
    assert report.metrics["collision_time"] is None


def test_unreachable_goal_reports_no_path_without_a_trajectory(enclosed_goal_toml):
    report = fly(parse_scenario(enclosed_goal_toml, source="enclosed.toml"))
    assert report.status is MissionStatus.NO_PATH and not report.status
    assert "no path" in report.message and report.trajectory is None and report.result is None


def test_goal_inside_an_obstacle_is_bad_input_naming_the_goal():
    s = builtin_scenario("window")
    s = s.replace(mission=dataclasses.replace(s.mission, goal=(5.0, 1.0, 1.0)))
    with pytest.raises(InvalidInput, match=r"mission.goal: \[5.0, 1.0, 1.0\] is inside an obstacle"):
        plan(s)
    s = s.replace(mission=dataclasses.replace(s.mission, start=(-1.0, 1.0, 1.0)))
    with pytest.raises(InvalidInput, match="mission.start.*outside the world bounds"):
        plan(s)


def test_collision_repair_inserts_midpoints_until_the_trajectory_is_clear():
    """A fast 90-degree corner overshoots into a box beyond it; mid-way points pull it back."""
    from flatpilot.scenario.pipeline import FlightReport, _repair
    from flatpilot.world import Bounds, Box, World

    world = World(Bounds([0, 0, 0], [10, 10, 3]), [Box([5.15, 0, 0], [6, 2, 3])])
    waypoints = np.array([[1.0, 1.0, 1.0], [5.0, 1.0, 1.0], [5.0, 5.0, 1.0]])
    assert world.distance(np.linspace(waypoints[0], waypoints[1], 50)).min() > 0.1  # the polyline is clear
    spec = builtin_scenario("window").trajectory
    spec = dataclasses.replace(spec, time_allocation="trapezoidal", v_max=3.0, a_max=4.0)
    report = FlightReport(None)
    traj, repaired = _repair(report, world, waypoints, spec, 0.0, 0.1, land=False)
    assert traj is not None and report.metrics["repair_rounds"] >= 1 and len(repaired) > 3
    t = np.linspace(0, traj.duration, 5000)
    assert world.distance(traj.flat_outputs(t)[:, 0:3]).min() > 0.1
    first = _repair(FlightReport(None), world, waypoints, dataclasses.replace(spec, max_repair_rounds=0), 0.0, 0.1, False)
    assert first[0] is None  # without repair it does collide


def test_gains_inline_and_from_a_tuned_gains_file(tmp_path):
    from flatpilot.control import SE3Controller
    from flatpilot.scenario.pipeline import build_controller
    from flatpilot.scenario.schema import ControllerSpec
    from flatpilot.tuning.gains import save_gains
    from flatpilot.vehicles import preset

    params = preset("crazyflie")
    inline = build_controller(ControllerSpec(kind="se3", gains={"k_x": 3.0}), params)
    assert isinstance(inline, SE3Controller) and inline.k_x == 3.0
    tuned = SE3Controller(params).with_gains_vector(1.1 * SE3Controller(params).gains_vector())
    path = save_gains(tmp_path / "gains.toml", tuned)
    loaded = build_controller(ControllerSpec(kind="se3", gains_file=str(path)), params)
    assert np.allclose(loaded.gains_vector(), tuned.gains_vector())
    with pytest.raises(InvalidInput, match="holds se3 gains, but controller.kind is 'pd'"):
        build_controller(ControllerSpec(kind="pd", gains_file=str(path)), params)
    with pytest.raises(InvalidInput, match="unknown gain 'kq'"):
        build_controller(ControllerSpec(kind="se3", gains={"kq": 1.0}), params)


def test_inline_polytopes_are_obstacles_and_flat_ones_are_refused():
    slab = "[[4, 0, 0], [5, 0, 0], [4, 4, 0], [5, 4, 0], [4.5, 0, 3], [5.5, 0, 3], [4.5, 4, 3], [5.5, 4, 3]]"
    text = f"""
[world]
bounds = [0, 10, 0, 4, 0, 3]
polytopes = [{slab}]
[vehicle]
preset = "crazyflie"
radius = 0.1
[mission]
start = [1.0, 2.0, 1.5]
goal = [9.0, 2.0, 1.5]
"""
    with pytest.raises(InvalidInput, match="goal.*inside an obstacle"):
        plan(parse_scenario(text.replace("goal = [9.0, 2.0, 1.5]", "goal = [4.8, 2.0, 1.5]")))
    report = plan(parse_scenario(text.replace("bounds = [0, 10, 0, 4, 0, 3]", "bounds = [0, 10, -2, 6, 0, 3]")))
    assert report.trajectory is not None, report.message
    t = np.linspace(0, report.trajectory.duration, 4000)
    p = report.trajectory.flat_outputs(t)[:, 0:3]
    assert report.world.distance(p).min() > 0.1 and (p[:, 1].max() > 4.0 or p[:, 1].min() < 0.0)  # went around
    flat = "[[4, 0, 1], [5, 0, 1], [4, 4, 1], [5, 4, 1]]"
    with pytest.raises(InvalidInput, match=r"world.polytopes\[0\]: not a solid convex hull"):
        plan(parse_scenario(text.replace(slab, flat)))


def test_a_touchdown_is_a_landing_only_in_the_descent_and_below_the_touchdown_speed():
    from flatpilot.scenario.pipeline import touched_down
    from flatpilot.scenario.schema import MissionSpec
    from flatpilot.sim import ExitStatus

    mission = MissionSpec(start=(0, 0, 1), goal=(1, 1, 0), land=True, touchdown_speed=0.5)
    slow, fast = np.array([0.0, 0.1, -0.3]), np.array([0.0, 0.0, -0.6])
    assert touched_down(mission, ExitStatus.CRASHED, 12.0, slow, 10.0)
    assert not touched_down(mission, ExitStatus.CRASHED, 12.0, fast, 10.0)        # too fast: a crash
    assert not touched_down(mission, ExitStatus.CRASHED, 9.0, slow, 10.0)         # before the descent
    assert not touched_down(mission, ExitStatus.LOST_TRACK, 12.0, slow, 10.0)
    assert not touched_down(dataclasses.replace(mission, land=False), ExitStatus.CRASHED, 12.0, slow, 10.0)


def test_touchdown_speed_must_be_positive():
    text = builtin_scenario_text_with("touchdown_speed = -1.0")
    with pytest.raises(InvalidInput, match="touchdown_speed"):
        parse_scenario(text)


def builtin_scenario_text_with(line):
    from flatpilot.scenario.builtin import builtin_scenario_text

    return builtin_scenario_text("rubble").replace("land = true", f"land = true\n{line}")


def test_a_touchdown_is_judged_a_landing_that_says_when_and_how_fast():
    """A vehicle sinking onto the pad stops CRASHED in the simulator; the mission reports a touchdown at that time."""
    from flatpilot.control import HoverPD
    from flatpilot.scenario.pipeline import FlightReport, judge_flight
    from flatpilot.sim import Hover, simulate
    from flatpilot.vehicles import Quadrotor, preset
    from flatpilot.world import Bounds, World

    p = preset("crazyflie")
    quad = Quadrotor(p)
    report = FlightReport(builtin_scenario("rubble"))
    report.world, report.radius = World(Bounds([0, 0, 0], [4, 4, 3])), 0.1
    report.target, report.descent_start = np.array([1.0, 1.0, 0.05]), 0.0
    report.result = simulate(quad, HoverPD(p), Hover([1.0, 1.0, -0.2]), duration=3.0,
                             initial_state=quad.hover_state([1.0, 1.0, 0.02]), track_limit=None)
    judge_flight(report)
    end = float(report.result.end_time[0])
    assert end < 3.0
    assert report.status is MissionStatus.SUCCESS
    assert "touched down at" in report.message and f"after {end:.1f} s" in report.message
    fast = FlightReport(builtin_scenario("rubble"))
    fast.world, fast.radius, fast.target, fast.descent_start = report.world, 0.1, report.target, 0.0
    fast.result = simulate(quad, HoverPD(p), Hover([1.0, 1.0, -30.0]), duration=3.0,
                           initial_state=quad.hover_state([1.0, 1.0, 2.5]), track_limit=None)
    judge_flight(fast)
    assert fast.status is MissionStatus.CRASHED and "hit the ground" in fast.message
