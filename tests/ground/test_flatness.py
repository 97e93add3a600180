"""Differential flatness of the unicycle, car and chained system: plan, then simulate the plan."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.errors import InfeasibleProblem, InvalidInput
from flatpilot.sim.integrate import integrate
from flatpilot.trajectory.planar_basis import BezierBasis, BSplineBasis, chained_boundary_trajectory, pose_boundary_trajectory
from flatpilot.trajectory.planar_flatness import car_from_flat, chained_from_flat, unicycle_from_flat
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
from flatpilot.vehicles.ground import ChainedSystem, KinematicCar, Unicycle

DT = 5e-3


def wavy(t):
    """Flat output with speed >= 1 m/s: x = 2t + sin t, y = cos(0.7 t) + 0.5 t."""
    p = np.column_stack([2 * t + np.sin(t), np.cos(0.7 * t) + 0.5 * t])
    dp = np.column_stack([2 + np.cos(t), -0.7 * np.sin(0.7 * t) + 0.5])
    ddp = np.column_stack([-np.sin(t), -0.49 * np.cos(0.7 * t)])
    return p, dp, ddp


@pytest.mark.parametrize("reverse", [False, True])
def test_unicycle_round_trip(simulate_time_varying, reverse):
    t = np.arange(0.0, 4.0 + DT / 2, DT)
    states, inputs = unicycle_from_flat(*wavy(t), reverse=reverse)
    if reverse:
        assert np.all(inputs[:, 0] < 0)
    inputs_at = lambda tt: unicycle_from_flat(*wavy(tt), reverse=reverse)[1]  # noqa: E731
    simulated = simulate_time_varying(Unicycle().derivative, states[0], inputs_at, 4.0, DT)
    np.testing.assert_allclose(simulated[:, :2], wavy(t)[0], atol=1e-6)
    np.testing.assert_allclose(simulated[:, 2], states[:, 2], atol=1e-6)


def test_car_round_trip(simulate_time_varying):
    car = KinematicCar(wheelbase=0.8, max_steer=1.2)
    t = np.arange(0.0, 4.0 + DT / 2, DT)
    states, inputs = car_from_flat(*wavy(t), wheelbase=car.wheelbase, max_steer=car.max_steer)
    inputs_at = lambda tt: car_from_flat(*wavy(tt), wheelbase=car.wheelbase)[1]  # noqa: E731
    simulated = simulate_time_varying(car.derivative, states[0], inputs_at, 4.0, DT)
    np.testing.assert_allclose(simulated[:, :2], wavy(t)[0], atol=1e-6)
    np.testing.assert_allclose(simulated[:, 2], states[:, 2], atol=1e-6)


def test_reversing_car_flips_the_steering():
    flat = wavy(np.linspace(0.0, 3.0, 50))
    _, forward = car_from_flat(*flat, wheelbase=1.0)
    _, backward = car_from_flat(*flat, wheelbase=1.0, reverse=True)
    np.testing.assert_allclose(backward, -forward)


def test_pose_to_pose_plan_then_simulate(simulate_time_varying):
    start, goal, T = np.array([0.0, 0.0, 0.3]), np.array([3.0, 2.0, np.pi / 2]), 4.0
    traj = pose_boundary_trajectory(start, goal, T, start_speed=1.0, goal_speed=0.5)

    def inputs_at(tt):
        return unicycle_from_flat(traj.evaluate(tt), traj.evaluate(tt, 1), traj.evaluate(tt, 2))[1]

    simulated = simulate_time_varying(Unicycle().derivative, start, inputs_at, T, DT)
    np.testing.assert_allclose(simulated[-1], goal, atol=1e-6)


@pytest.mark.parametrize("profile", ["cubic", "quintic"])
def test_rest_to_rest_timed_path_round_trip(simulate_time_varying, profile):
    """Heading from the path's tangent stays defined at rest; the car follows the plan exactly."""
    path = pose_boundary_trajectory([0.0, 0.0, 0.0], [5.0, 2.0, 1.0], 1.0, start_speed=5.0, goal_speed=5.0)
    timed = TimedPath(path, TimeScaling(path.duration, 6.0, profile))
    car = KinematicCar(wheelbase=0.5, max_steer=1.3)
    t = np.arange(0.0, 6.0 + DT / 2, DT)
    states, inputs = timed.car(t, car.wheelbase, car.max_steer)
    assert inputs[0, 0] == 0.0 and abs(inputs[-1, 0]) < 1e-12
    np.testing.assert_allclose(states[[0, -1], 2], [0.0, 1.0], atol=1e-12)
    simulated = simulate_time_varying(car.derivative, states[0], lambda tt: timed.car(tt, car.wheelbase)[1], 6.0, DT)
    np.testing.assert_allclose(simulated[:, :2], timed.planar_outputs(t)[0], atol=1e-6)
    np.testing.assert_allclose(simulated[:, 2], states[:, 2], atol=1e-6)


def test_timed_path_planar_outputs_are_consistent_derivatives():
    path = SplinePath.through([[0.0, 0.0], [1.0, 1.0], [3.0, 1.0]])
    timed = TimedPath(path, TimeScaling(path.duration, 5.0, "quintic"))
    t = np.linspace(0.5, 4.5, 9)
    h = 1e-5
    p, v, a = timed.planar_outputs(t)
    np.testing.assert_allclose(v, (timed.planar_outputs(t + h)[0] - timed.planar_outputs(t - h)[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(a, (timed.planar_outputs(t + h)[1] - timed.planar_outputs(t - h)[1]) / (2 * h), atol=1e-6)


def test_chained_example_meets_all_eight_boundary_conditions(simulate_time_varying):
    """Seed 002: z = (x1, x3) cubic, z1'(0) = z1'(T) = 1 (u1 = 1 at both ends)."""
    start, goal, T = np.array([0.0, 0.5, -1.0]), np.array([4.0, -0.5, 2.0]), 3.0
    traj = chained_boundary_trajectory(start, goal, T)
    assert traj.solution.method == "solve" and traj.solution.unique and traj.solution.exact
    ends = np.array([0.0, T])
    z, dz, ddz = traj.evaluate(ends), traj.evaluate(ends, 1), traj.evaluate(ends, 2)
    states, inputs = chained_from_flat(z, dz, ddz)
    np.testing.assert_allclose(states, [start, goal], atol=1e-12)       # x1, x2, x3 at 0 and T: six
    np.testing.assert_allclose(inputs[:, 0], [1.0, 1.0], atol=1e-12)    # z1' = 1 at 0 and T: eight

    def inputs_at(tt):
        return chained_from_flat(traj.evaluate(tt), traj.evaluate(tt, 1), traj.evaluate(tt, 2))[1]

    simulated = simulate_time_varying(ChainedSystem().derivative, start, inputs_at, T, DT)
    t = np.arange(0.0, T + DT / 2, DT)
    planned = chained_from_flat(traj.evaluate(t), traj.evaluate(t, 1), traj.evaluate(t, 2))[0]
    np.testing.assert_allclose(simulated, planned, atol=1e-6)


def test_x2_x3_is_not_a_flat_output():
    """Two runs differing only in x1(0) share (x2, x3) for all time: x1 is not a function of them."""
    u = np.column_stack([1.0 + 0.5 * np.sin(np.linspace(0, 3, 300)), np.cos(np.linspace(0, 3, 300))])
    a = integrate(ChainedSystem().derivative, [0.0, 0.2, 0.0], u, 0.01)
    b = integrate(ChainedSystem().derivative, [5.0, 0.2, 0.0], u, 0.01)
    np.testing.assert_array_equal(a[:, 1:], b[:, 1:])
    assert np.all(np.abs(a[:, 0] - b[:, 0]) > 4.9)


def test_zero_speed_has_no_heading():
    t = np.linspace(-1.0, 1.0, 5)
    p = np.column_stack([t**3, np.zeros_like(t)])       # stops at t = 0 (sample 2)
    dp = np.column_stack([3 * t**2, np.zeros_like(t)])
    ddp = np.column_stack([6 * t, np.zeros_like(t)])
    with pytest.raises(InvalidInput, match="speed 0 m/s < min_speed at sample 2.*heading"):
        unicycle_from_flat(p, dp, ddp)
    with pytest.raises(InvalidInput, match="heading"):
        car_from_flat(p, dp, ddp, wheelbase=1.0)


def test_chained_singular_when_x1_stops():
    with pytest.raises(InvalidInput, match="x1' = 0 at sample 1"):
        chained_from_flat([[0.0, 0.0], [1.0, 0.0]], [[1.0, 1.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(InvalidInput, match="rate_start"):
        chained_boundary_trajectory([0, 0, 0], [1, 0, 0], 1.0, rate_start=0.0)


def test_car_steering_limit_is_reported():
    """A circle of radius 1 m needs phi = atan(L / R) = atan(2) > 1 rad for L = 2 m."""
    t = np.linspace(0.0, 1.0, 10)
    p = np.column_stack([np.cos(t), np.sin(t)])
    dp = np.column_stack([-np.sin(t), np.cos(t)])
    with pytest.raises(InfeasibleProblem, match="exceeds max_steer"):
        car_from_flat(p, dp, -p, wheelbase=2.0, max_steer=1.0)


def test_flat_outputs_shapes_are_checked():
    with pytest.raises(InvalidInput, match="velocity: expected shape"):
        unicycle_from_flat(np.zeros((3, 2)), np.ones((4, 2)), np.zeros((3, 2)))


vectors = st.tuples(st.floats(-5, 5), st.floats(-5, 5))


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, vectors, st.booleans(), st.floats(0.1, 3.0))
def test_models_reproduce_the_flat_velocity(position, velocity, acceleration, reverse, wheelbase):
    """For any flat output with non-zero speed, f(x(z), u(z)) = z' for unicycle and car."""
    if np.hypot(*velocity) < 1e-3:
        return
    p, dp, ddp = (np.array([v]) for v in (position, velocity, acceleration))
    states, inputs = unicycle_from_flat(p, dp, ddp, reverse=reverse)
    np.testing.assert_allclose(Unicycle().derivative(states, inputs)[:, :2], dp, atol=1e-9)
    car_states, car_inputs = car_from_flat(p, dp, ddp, wheelbase=wheelbase, reverse=reverse)
    car = KinematicCar(wheelbase=wheelbase, max_steer=np.pi / 2 - 1e-9)
    np.testing.assert_allclose(car.derivative(car_states, car_inputs), Unicycle().derivative(states, inputs),
                               rtol=1e-7, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, vectors)
def test_chained_model_reproduces_the_flat_rates(flat, rate, accel):
    if abs(rate[0]) < 1e-3:
        return
    states, inputs = chained_from_flat(np.array([flat]), np.array([rate]), np.array([accel]))
    x_dot = ChainedSystem().derivative(states, inputs)
    np.testing.assert_allclose(x_dot[:, [0, 2]], [rate], atol=1e-9)       # x1' = z1', x3' = z2'


def test_chained_example_is_the_same_cubic_in_the_bezier_basis():
    """Monomials and Bernstein polynomials of degree 3 span the same space: one trajectory."""
    start, goal, T = np.array([0.0, 0.5, -1.0]), np.array([4.0, -0.5, 2.0]), 3.0
    monomial = chained_boundary_trajectory(start, goal, T)
    bezier = chained_boundary_trajectory(start, goal, T, basis=BezierBasis(3, T))
    t = np.linspace(0.0, T, 31)
    for order in range(3):
        np.testing.assert_allclose(bezier.evaluate(t, order), monomial.evaluate(t, order), atol=1e-10)


def test_chained_example_in_a_larger_b_spline_basis_needs_consent():
    start, goal, T = np.array([0.0, 0.5, -1.0]), np.array([4.0, -0.5, 2.0]), 3.0
    basis = BSplineBasis(size=6, duration=T)
    with pytest.raises(InvalidInput, match="rank deficient: rank 8 < 12"):
        chained_boundary_trajectory(start, goal, T, basis=basis)
    traj = chained_boundary_trajectory(start, goal, T, basis=basis, minimum_norm=True)
    ends = np.array([0.0, T])
    states, inputs = chained_from_flat(traj.evaluate(ends), traj.evaluate(ends, 1), traj.evaluate(ends, 2))
    np.testing.assert_allclose(states, [start, goal], atol=1e-10)
    np.testing.assert_allclose(inputs[:, 0], [1.0, 1.0], atol=1e-10)
