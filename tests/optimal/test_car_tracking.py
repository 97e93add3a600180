"""Closed-loop car tracking: the flatness-based law removes an offset at the rate its gains set,
beats pure pursuit on the same reference, and flies an optimal-control move with steering limits."""

import numpy as np
import pytest

from flatpilot.control.car import CarFlatTracker, PurePursuit
from flatpilot.errors import InvalidInput
from flatpilot.optimal import kinematic_car
from flatpilot.optimal.point_to_point import CarArcs, optimal_move
from flatpilot.sim.car import track_car_reference
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling

L, STEER = 1.0, 0.6


@pytest.fixture(scope="module")
def lane_change():
    path = SplinePath.through([[0.0, 0.0], [4.0, 0.0], [8.0, 1.5], [14.0, 1.5]])
    return TimedPath(path, TimeScaling(path.duration, 1.5 * path.duration))


def test_flat_tracker_error_decays_like_its_linear_error_dynamics():
    """On a straight line at 1 m/s from 0.2 m aside, e'' + kd e' + kp e = 0 with kp = 1, kd = 2
    (double pole at -1): e(t) = e0 (1 + t) exp(-t) while the steering stays unsaturated."""
    line = TimedPath(SplinePath.through([[0.0, 0.0], [20.0, 0.0]]), TimeScaling(20.0, 22.0))
    run = track_car_reference(line, [2.0, 0.2, 0.0], CarFlatTracker(wheelbase=L, max_steer=STEER), dt=0.005)
    t = run.time
    window = (t > 3.0) & (t < 8.0)       # past the speed-up of the time scaling, before its slow-down
    lateral = run.states[window, 1]
    assert np.all(np.abs(run.inputs[:, 1]) <= STEER + 1e-12)
    # lateral error decays at least as fast as (1 + t) exp(-t) allows (a factor 10 in 5 s)
    assert abs(lateral[-1]) < 0.2 * (1 + 8.0) * np.exp(-8.0) * 3


def test_flat_tracker_beats_pure_pursuit_on_a_curve(lane_change):
    start = [0.0, -0.3, 0.2]
    flat = track_car_reference(lane_change, start, CarFlatTracker(wheelbase=L, max_steer=STEER), dt=0.01)
    pursuit = track_car_reference(lane_change, start, PurePursuit(wheelbase=L, max_steer=STEER), dt=0.01)
    settled = flat.time > 0.5 * lane_change.duration
    assert flat.errors()[settled].max() < 0.02
    assert flat.errors()[settled].max() < pursuit.errors()[settled].max()
    assert pursuit.errors()[settled].max() < 0.5           # the baseline follows too, loosely
    for run in (flat, pursuit):
        assert np.all(np.abs(run.inputs[:, 1]) <= STEER + 1e-12)


def test_optimal_lane_change_flown_closed_loop():
    """A minimum-time lane change planned at full steering is flown by the flat tracker: the
    steering saturates where the plan is at its limit, and the car still ends near the goal (the
    plan stops from full speed at once, which no car can follow exactly)."""
    model = kinematic_car(wheelbase=L, max_speed=1.0, max_steer=STEER)
    sol = optimal_move(model, [0.0, 0.0, 0.0], [5.0, 1.0, 0.0], intervals=60, guess_duration=6.0)
    assert sol
    reference = CarArcs(sol, L)
    pos, _, _ = reference.planar_outputs(sol.times)
    np.testing.assert_allclose(pos, sol.states[:, :2], atol=1e-4)   # arcs against the RK4 nodes
    run = track_car_reference(reference, [0.0, 0.0, 0.0], CarFlatTracker(wheelbase=L, max_steer=STEER, kp=2.0, kd=3.0),
                              dt=0.005, duration=sol.duration + 3.0)
    assert np.linalg.norm(run.states[-1, :2] - [5.0, 1.0]) < 0.1
    assert np.all(np.abs(run.inputs[:, 1]) <= STEER + 1e-12)


def test_minimum_time_car_never_slower_than_the_flat_solution():
    """The notes' cubic flat solution (driving forward at the ends), slowed until speed and
    steering fit the limits, is a feasible candidate: the optimum is at most as long."""
    from flatpilot.trajectory.planar_basis import pose_boundary_trajectory
    from flatpilot.trajectory.planar_flatness import car_from_flat

    start, goal = np.array([0.0, 0.0, 0.0]), np.array([4.0, 1.0, 0.0])

    def fits(T):
        traj = pose_boundary_trajectory(start, goal, T, start_speed=4.1 / T, goal_speed=4.1 / T)
        t = np.linspace(0, T, 400)
        _, inputs = car_from_flat(traj.evaluate(t, order=0), traj.evaluate(t, order=1), traj.evaluate(t, order=2),
                                  wheelbase=L)
        return np.abs(inputs[:, 0]).max() <= 1.0 and np.abs(inputs[:, 1]).max() <= STEER

    lo, hi = 1.0, 100.0
    for _ in range(50):
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    sol = optimal_move(kinematic_car(wheelbase=L, max_speed=1.0, max_steer=STEER), start, goal, intervals=60,
                       guess_duration=hi)
    assert sol and sol.duration <= hi


def test_bad_laws():
    with pytest.raises(InvalidInput, match="max_steer"):
        CarFlatTracker(wheelbase=1.0, max_steer=2.0)
    with pytest.raises(InvalidInput, match="lookahead"):
        PurePursuit(wheelbase=1.0, max_steer=0.5, lookahead=0.0)
    with pytest.raises(InvalidInput, match="kp"):
        CarFlatTracker(wheelbase=1.0, max_steer=0.5, kp=-1.0)
