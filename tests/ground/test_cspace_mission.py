"""C-space planning and flight of a ground robot, end to end, and its geometric pieces."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from flatpilot.control.ground import AicardiPoseController, FlatPDTracker
from flatpilot.errors import InfeasibleProblem, InvalidInput
from flatpilot.scenario.ground_mission import fly_ground_mission
from flatpilot.sim.ground import park_at_pose, track_flat_reference
from flatpilot.world.inflation import inflate, obstacle_distance
from flatpilot.sim.integrate import rk4_step
from flatpilot.sim.result import ExitStatus
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
from flatpilot.vehicles.ground import Unicycle
from flatpilot.world.grid import OccupancyGrid

RADIUS = 0.15


@pytest.fixture(scope="module")
def wall_grid():
    occupied = np.zeros((40, 30), bool)
    occupied[18:22, :20] = True                    # a wall from the bottom, gap at the top
    return OccupancyGrid(occupied, resolution=0.1)


@pytest.fixture(scope="module")
def mission(wall_grid):
    return fly_ground_mission(wall_grid, [0.5, 0.5, 0.0], [3.5, 0.5, -np.pi / 2], footprint_radius=RADIUS,
                              v_max=0.5, a_max=0.5, w_max=1.5, dt=0.02, position_tol=1e-6, heading_tol=1e-5)


def test_mission_reaches_the_goal_pose_without_touching_obstacles(mission, wall_grid):
    assert mission.status is ExitStatus.COMPLETE and mission.reached_goal
    assert mission.position_error < 1e-6 and mission.heading_error < 1e-5
    distance = obstacle_distance(wall_grid, mission.states[:, :2], reach=1.0)
    assert distance.min() >= RADIUS and mission.min_clearance >= 0.0
    assert mission.max_tracking_error < 1e-3
    assert mission.parking.any() and not mission.parking[0]
    assert np.all(np.diff(mission.time) > 0)


def test_mission_goes_through_the_gap(mission):
    assert mission.states[:, 1].max() > 2.0 + RADIUS            # above the wall's top at y = 2


def test_mission_plan_is_pruned_and_respects_the_limits(mission):
    assert 2 <= len(mission.waypoints) < len(mission.cell_path)
    timed = TimedPath(mission.path, TimeScaling(mission.path.duration, mission.duration, "quintic"))
    t = np.linspace(0.0, mission.duration, 3001)
    _, velocity, acceleration = timed.planar_outputs(t)
    _, inputs = timed.unicycle(t)
    assert np.linalg.norm(velocity, axis=1).max() <= 0.5 * (1 + 1e-3)
    assert np.linalg.norm(acceleration, axis=1).max() <= 0.5 * (1 + 1e-3)
    assert np.abs(inputs[:, 1]).max() <= 1.5 * (1 + 1e-3)
    np.testing.assert_allclose(timed.unicycle(np.array([0.0]))[0][0], [0.5, 0.5, 0.0], atol=1e-12)


def test_mission_plot(mission, tmp_path):
    fig = mission.plot(tmp_path / "mission.png")
    assert (tmp_path / "mission.png").stat().st_size > 10_000
    assert len(fig.axes) == 2


def test_start_inside_an_inflated_obstacle(wall_grid):
    with pytest.raises(InfeasibleProblem, match="start .* inside the obstacles inflated by the footprint"):
        fly_ground_mission(wall_grid, [1.75, 1.0, 0.0], [3.5, 0.5, 0.0], footprint_radius=RADIUS)


def test_goal_off_the_map(wall_grid):
    with pytest.raises(InfeasibleProblem, match="goal .* off the map"):
        fly_ground_mission(wall_grid, [0.5, 0.5, 0.0], [9.0, 0.5, 0.0], footprint_radius=RADIUS)


def test_no_path_through_a_closed_wall():
    occupied = np.zeros((40, 30), bool)
    occupied[18:22, :] = True
    with pytest.raises(InfeasibleProblem, match="no path"):
        fly_ground_mission(OccupancyGrid(occupied, 0.1), [0.5, 0.5, 0.0], [3.5, 0.5, 0.0], footprint_radius=RADIUS)


def test_goal_on_top_of_start_with_another_heading(wall_grid):
    with pytest.raises(InvalidInput, match="on top of the start"):
        fly_ground_mission(wall_grid, [0.5, 0.5, 0.0], [0.5, 0.5, 1.0], footprint_radius=RADIUS)


def test_mission_needs_a_2d_grid():
    with pytest.raises(InvalidInput, match="grid: expected a 2-D OccupancyGrid"):
        fly_ground_mission(OccupancyGrid(np.zeros((3, 3, 3), bool)), [0, 0, 0], [1, 1, 0], footprint_radius=0.1)


def brute_force_distance(grid, points, border_is_wall):
    cells = np.argwhere(grid.occupied)
    lower = grid.origin + cells * grid.resolution
    gap = np.maximum(np.maximum(lower[None] - points[:, None], points[:, None] - lower[None] - grid.resolution), 0)
    dist = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1) if len(cells) else np.full(len(points), np.inf)
    if border_is_wall:
        hi = grid.origin + np.array(grid.shape) * grid.resolution
        dist = np.minimum(dist, np.minimum(points - grid.origin, hi - points).min(axis=1))
    return dist


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_obstacle_distance_matches_brute_force(seed, border_is_wall):
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(rng.random((12, 9)) < 0.15, resolution=0.25, origin=[-1.0, 2.0])
    points = grid.origin + rng.random((30, 2)) * np.array(grid.shape) * grid.resolution
    reach = 0.6
    expected = np.minimum(brute_force_distance(grid, points, border_is_wall), reach)
    got = obstacle_distance(grid, points, reach=reach, border_is_wall=border_is_wall)
    np.testing.assert_allclose(got, expected, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 1.0), st.booleans())
def test_inflation_blocks_exactly_the_cells_within_the_radius(seed, radius, border_is_wall):
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(rng.random((10, 8)) < 0.1, resolution=0.2)
    centres = grid.cell_to_world(np.argwhere(np.ones(grid.shape, bool)))
    distance = brute_force_distance(grid, centres, border_is_wall)
    assume(np.abs(distance - radius).min() > 1e-9)  # a centre exactly at the radius is a rounding tie
    near = distance < radius
    expected = (near | grid.occupied.ravel()).reshape(grid.shape)
    np.testing.assert_array_equal(inflate(grid, radius, border_is_wall=border_is_wall).occupied, expected)


def test_aicardi_backs_in_when_asked_and_keeps_its_lyapunov_function():
    """Goal 1 m behind, facing the same way: reversing keeps v <= 0 and V non-increasing."""
    law = AicardiPoseController(1.0, 6.0, 8.0)
    goal = np.array([0.0, 0.0, 0.3])
    x = np.array([[np.cos(0.3) + 0.1, np.sin(0.3) - 0.2, 0.5]])
    assert abs(law.polar(x, goal)[1][0]) > np.pi / 2 > abs(law.polar(x, goal, reverse=True)[1][0])
    f = lambda s, _: Unicycle().derivative(s, law.command(s, goal, reverse=True))  # noqa: E731
    V, speeds = [], []
    for _ in range(2000):
        V.append(law.lyapunov(x, goal, reverse=True)[0])
        speeds.append(law.command(x, goal, reverse=True)[0, 0])
        x = rk4_step(f, x, None, 1e-2)
    assert max(speeds) <= 0.0
    assert np.all(np.diff(V) <= 1e-12 * np.array(V[:-1]) + 1e-12)
    np.testing.assert_allclose(x[0], goal, atol=1e-5)


@pytest.mark.parametrize("pose, reverse", [([-1.0, 0.2, 0.1], False), ([1.0, -0.2, 0.1], True)])
def test_parking_picks_its_direction_once(pose, reverse):
    run = park_at_pose(pose, [0.0, 0.0, 0.0], position_tol=1e-4, heading_tol=1e-4)
    assert run.reverse is reverse
    speeds = run.inputs[:, 0]
    assert np.all(speeds[np.abs(speeds) > 1e-12] < 0) if reverse else np.all(speeds >= -1e-12)
    assert np.hypot(*run.states[-1, :2]) < 1e-4 and abs(run.states[-1, 2]) < 1e-4


def test_parking_rejects_a_goal_on_top_with_another_heading():
    with pytest.raises(InvalidInput, match="on the goal position"):
        park_at_pose([1.0, 1.0, 0.0], [1.0, 1.0, 2.0])


def test_tracking_from_a_moving_start_with_an_offset():
    path = SplinePath.through([[0.0, 0.0], [2.0, 1.0], [4.0, 0.0]], start_heading=0.3)
    timed = TimedPath(path, TimeScaling(path.duration, 10.0, "linear"))       # constant speed from t = 0
    speed = path.duration / 10.0
    run = track_flat_reference(timed, [0.0, -0.2, 0.3, speed], tracker=FlatPDTracker(kp=2.0, kd=3.0), dt=0.02)
    assert run.states.shape == (501, 4) and run.inputs.shape == (500, 2)
    errors = run.errors()
    assert errors[0] == pytest.approx(0.2) and errors[-1] < 5e-3
    with pytest.raises(InvalidInput, match="start: expected shape"):
        track_flat_reference(timed, [0.0, 0.0])
