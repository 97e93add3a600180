"""Direct optimal control: closed forms, the switching structure of time-optimal moves, constraints
between the nodes, and time-optimal laps against minimum snap on the same limits."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.optimal import (MultipleShooting, OCPStatus, TimeOptimalStatus, double_integrator, kinematic_car,
                               quadrotor, shooting_trajectory, time_optimal_waypoints, unicycle)
from flatpilot.optimal.point_to_point import optimal_move
from flatpilot.optimal.shooting_trajectory import node_flat_outputs
from flatpilot.trajectory import Trajectory, feasibility
from flatpilot.vehicles import preset


# ---- closed forms ---------------------------------------------------------------------------------
@pytest.mark.parametrize("distance, accel", [(1.0, 1.0), (3.0, 2.5), (0.2, 9.0)])
def test_double_integrator_minimum_time_is_bang_bang(distance, accel):
    """Rest to rest over d with |u| <= a: T = 2 sqrt(d / a), full thrust then full brake, one switch."""
    sol = optimal_move(double_integrator(1, max_accel=accel), [0.0, 0.0], [distance, 0.0], intervals=40,
                       guess_duration=1.0)
    assert sol.status is OCPStatus.SOLVED
    assert sol.duration == pytest.approx(2 * np.sqrt(distance / accel), rel=1e-6)
    u = sol.inputs[:, 0]
    np.testing.assert_allclose(u[:20], accel, rtol=1e-4)
    np.testing.assert_allclose(u[20:], -accel, rtol=1e-4)


def test_double_integrator_axes_are_independent():
    """In 2-D with per-axis bounds the slowest axis sets the time: max_i 2 sqrt(|d_i| / a)."""
    sol = optimal_move(double_integrator(2, max_accel=2.0), [0, 0, 0, 0], [4.0, -1.0, 0, 0], intervals=40)
    assert sol.duration == pytest.approx(2 * np.sqrt(4.0 / 2.0), rel=1e-6)


def test_minimum_energy_double_integrator_matches_the_cubic():
    """min int u^2 over fixed T, rest to rest over d: u = 6 d / T^2 (1 - 2 t / T), energy 12 d^2 / T^3.

    With held inputs over N intervals the discrete optimum approaches it as O(1/N^2)."""
    d, T = 1.0, 2.0
    sol = optimal_move(double_integrator(1, max_accel=100.0), [0.0, 0.0], [d, 0.0], objective="energy",
                       duration=T, intervals=200)
    assert sol.objective == pytest.approx(12 * d**2 / T**3, rel=1e-3)
    mid = 0.5 * (sol.times[:-1] + sol.times[1:])
    np.testing.assert_allclose(sol.inputs[:, 0], 6 * d / T**2 * (1 - 2 * mid / T), atol=2e-2)


def test_unicycle_turn_and_straight_closed_forms():
    model = unicycle(max_speed=0.8, max_turn_rate=0.5)
    assert optimal_move(model, [0, 0, 0], [0, 0, 1.2], intervals=20).duration == pytest.approx(1.2 / 0.5, rel=1e-6)
    assert optimal_move(model, [0, 0, 0], [2.0, 0, 0], intervals=20).duration == pytest.approx(2.0 / 0.8, rel=1e-6)


def test_car_quarter_turn_on_the_minimum_radius():
    """The pose (R, R, pi/2) lies on the minimum turning circle: no curvature-bounded path is
    shorter than its arc, so T >= (pi/2) R / v from any guess; from a guess near the arc the
    solver lands on it exactly (full speed, full steering)."""
    L, steer, v = 1.0, np.pi / 4, 1.0
    radius = L / np.tan(steer)
    car = kinematic_car(wheelbase=L, max_speed=v, max_steer=steer)
    arc_time = 0.5 * np.pi * radius / v
    naive = optimal_move(car, [0, 0, 0], [radius, radius, np.pi / 2], intervals=40, guess_duration=2.0)
    assert naive and naive.duration >= arc_time * (1 - 1e-6)
    near = optimal_move(car, [0, 0, 0], [radius, radius, np.pi / 2], intervals=40, guess_duration=1.8,
                        guess_inputs=np.tile([0.9 * v, 0.9 * steer], (40, 1)))
    assert near.duration == pytest.approx(arc_time, rel=1e-5)
    np.testing.assert_allclose(near.inputs, np.tile([v, steer], (40, 1)), rtol=1e-4)


# ---- the quadrotor ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def crazyflie():
    return preset("crazyflie")


@pytest.fixture(scope="module")
def one_axis_move(crazyflie):
    W = np.array([[0.0, 0.0, 1.0], [1.5, 0.0, 1.0]])
    return time_optimal_waypoints(W, crazyflie, intervals=30, thrust_fraction=1.0, max_tilt=None, smoothing=0.0)


def test_one_axis_rest_to_rest_switching_structure(one_axis_move, crazyflie):
    """Rest-to-rest along x: bounded below by the point mass at the largest horizontal acceleration,
    close to it; rotor thrusts bang-bang (at a limit most of the time); time-symmetric
    (x(T - t) = d - x(t)) as the reversed, mirrored move is as fast."""
    res = one_axis_move
    assert res.status is TimeOptimalStatus.SOLVED
    p = res.params
    a_h = np.sqrt((4 * p.rotor_thrust_max / p.mass) ** 2 - p.gravity**2)
    lower = 2 * np.sqrt(1.5 / a_h)
    assert lower <= res.lap_time <= 1.25 * lower
    U = res.solution.inputs
    at_limit = (np.abs(U - p.rotor_thrust_max) < 0.02 * p.rotor_thrust_max) | (np.abs(U - p.rotor_thrust_min) < 0.02 * p.rotor_thrust_max)
    assert at_limit.mean() > 0.7
    x = res.solution.states[:, 0]
    np.testing.assert_allclose(x + x[::-1], 1.5, atol=2e-3)
    # the move stays in the x-z plane
    assert np.abs(res.solution.states[:, 1]).max() < 5e-3


def test_constraints_hold_at_nodes_and_between_them(crazyflie):
    """Integrating the held inputs finely reproduces the nodes, and tilt and speed limits hold at
    every instant within the integrator's tolerance."""
    W = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.2], [2.0, 0.0, 1.0]])
    res = time_optimal_waypoints(W, crazyflie, intervals=20, max_tilt=0.6, max_speed=2.0)
    assert res
    sol = res.solution
    f = quadrotor(res.params).dynamics
    worst_node, worst_tilt, worst_speed = 0.0, 0.0, 0.0
    for k in range(sol.inputs.shape[0]):
        x = sol.states[k].copy()
        h = (sol.times[k + 1] - sol.times[k]) / 50
        for _ in range(50):
            k1 = np.asarray(f(x, sol.inputs[k])).ravel()
            k2 = np.asarray(f(x + 0.5 * h * k1, sol.inputs[k])).ravel()
            k3 = np.asarray(f(x + 0.5 * h * k2, sol.inputs[k])).ravel()
            k4 = np.asarray(f(x + h * k3, sol.inputs[k])).ravel()
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            q = x[6:10] / np.linalg.norm(x[6:10])
            worst_tilt = max(worst_tilt, np.arccos(1 - 2 * (q[0] ** 2 + q[1] ** 2)))
            worst_speed = max(worst_speed, np.linalg.norm(x[3:6]))
        worst_node = max(worst_node, np.abs(x[:6] - sol.states[k + 1, :6]).max())
    assert worst_node < 2e-4          # the transcription's RK4 (two steps an interval) against 50 steps
    # constrained at the nodes and RK4 substeps: between them the overshoot is second order in the
    # substep spacing, within 0.1 % here
    assert worst_tilt <= 0.6 * (1 + 1e-3)
    assert worst_speed <= 2.0 * (1 + 1e-3)
    assert np.all(sol.inputs <= res.params.rotor_thrust_max + 1e-8)
    assert np.all(sol.inputs >= res.params.rotor_thrust_min - 1e-8)
    for p, w in zip(sol.phase_starts[1:-1], W[1:-1]):
        assert np.linalg.norm(sol.states[p, :3] - w) <= 0.01 + 1e-6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_time_optimal_lap_never_slower_than_scaled_min_snap(seed, crazyflie):
    rng = np.random.default_rng(seed)
    W = np.cumsum(rng.uniform(-1.0, 1.0, (4, 3)), axis=0) + [0, 0, 2]
    W[0] = [0, 0, 2]
    res = time_optimal_waypoints(W, crazyflie, intervals=15)
    assert res
    assert res.lap_time <= res.warm_start_time
    assert feasibility(res.warm_start, res.params)


def test_the_trajectory_flies_with_se3(crazyflie):
    from flatpilot.control import SE3Controller
    from flatpilot.sim import simulate
    from flatpilot.vehicles import Quadrotor

    W = np.array([[0.0, 0.0, 1.0], [1.5, 0.5, 1.5], [0.0, 1.0, 1.0]])
    res = time_optimal_waypoints(W, crazyflie, intervals=20)
    flight = simulate(Quadrotor(crazyflie), SE3Controller(crazyflie), res.trajectory,
                      duration=res.lap_time + 2.0, dt=0.001)
    assert bool(flight.status)
    assert flight.metrics()["position_rmse"] < 0.1
    assert np.linalg.norm(flight.positions[-1] - W[-1]) < 0.02


def test_shooting_trajectory_matches_the_nodes(one_axis_move):
    sol, params = one_axis_move.solution, one_axis_move.params
    traj = one_axis_move.trajectory
    assert traj.derivatives == 4
    flat = traj.flat_outputs(sol.times[:-1] + 1e-12)
    position, yaw = node_flat_outputs(sol.states[:-1], sol.inputs, params)
    np.testing.assert_allclose(flat[:, 0:3], position[:, 0], atol=1e-9)
    np.testing.assert_allclose(flat[:, 3:6], position[:, 1], atol=1e-6)
    np.testing.assert_allclose(flat[:, 6:9], position[:, 2], atol=1e-4)
    again = Trajectory.from_dict(traj.to_dict())
    assert again.derivatives == 4
    np.testing.assert_allclose(again.flat_outputs(sol.times), traj.flat_outputs(sol.times))
    assert shooting_trajectory(sol.times, sol.states, sol.inputs, params).duration == pytest.approx(sol.duration)


def test_obstacles_are_avoided_continuously(crazyflie):
    from flatpilot.world import Box, World
    from flatpilot.world.shapes import Bounds

    world = World(Bounds([-1, -1, 0], [4, 2, 3]), [Box([1.2, -1.0, 0.0], [1.8, 0.4, 3.0])])
    W = np.array([[0.0, 0.0, 1.0], [1.5, 1.0, 1.0], [3.0, 0.0, 1.0]])
    res = time_optimal_waypoints(W, crazyflie, intervals=25, world=world, radius=0.1)
    assert res.status is TimeOptimalStatus.SOLVED, res.reason
    p = res.trajectory.evaluate(np.linspace(0, res.lap_time, 20001))
    assert world.distance(p).min() >= 0.1 - 1e-6
    assert world.bounds.margin(p).min() >= 0.1 - 1e-6
    straight = np.linspace(W[0], W[-1], 50)
    assert world.distance(straight).min() < 0.1         # the box is in the way: the constraint did work


# ---- honest failures and bad input ------------------------------------------------------------------
def test_not_converged_keeps_the_scaled_min_snap(crazyflie):
    W = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 1.0], [2.0, 0.0, 1.0]])
    res = time_optimal_waypoints(W, crazyflie, intervals=10, max_iter=2)
    assert not res
    assert res.status is TimeOptimalStatus.NOT_CONVERGED
    assert "IPOPT" in res.reason and "minimum-snap" in res.reason
    assert res.trajectory is res.warm_start


@pytest.mark.parametrize("kwargs, word", [
    (dict(waypoints=[[0, 0, 1], [0.01, 0, 1]]), "waypoints"),
    (dict(thrust_fraction=0.3), "rotor_thrust_max"),
    (dict(thrust_fraction=1.5), "thrust_fraction"),
    (dict(tolerance=-1.0), "tolerance"),
    (dict(intervals=1), "intervals"),
    (dict(waypoints=[[0, 0, 1]]), "waypoints"),
    (dict(max_tilt=-0.1), "max_tilt"),
])
def test_bad_input_is_refused_before_solving(kwargs, word, crazyflie):
    args = dict(waypoints=[[0, 0, 1], [1, 0, 1]], params=crazyflie)
    args.update(kwargs)
    with pytest.raises(InvalidInput, match=word):
        time_optimal_waypoints(args.pop("waypoints"), args.pop("params"), **args)


def test_shooting_bad_arguments():
    with pytest.raises(InvalidInput, match="intervals"):
        MultipleShooting(double_integrator(1), [0])
    with pytest.raises(InvalidInput, match="duration"):
        optimal_move(double_integrator(1), [0, 0], [1, 0], objective="energy")
    with pytest.raises(InvalidInput, match="max_steer"):
        kinematic_car(max_steer=2.0)
    with pytest.raises(InvalidInput, match="derivatives"):
        Trajectory(shooting_trajectory([0, 1], np.tile(preset("crazyflie").mass * 0 + np.r_[0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0], (2, 1)),
                                       np.full((1, 4), preset("crazyflie").hover_thrust), preset("crazyflie")).position,
                   derivatives=7)
