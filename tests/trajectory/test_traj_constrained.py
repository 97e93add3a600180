"""Inequality-constrained splines (Clarabel) and the feasibility report."""

import numpy as np
import pytest

from flatpilot.errors import InfeasibleProblem
from flatpilot.trajectory import constrained_min_derivative, feasibility, min_derivative, min_snap_trajectory
from flatpilot.vehicles import preset


W = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])
T = np.array([1.0, 1.0, 1.0])


def test_inactive_constraints_give_the_unconstrained_optimum():
    free = min_derivative(W, T)
    box = np.array([[[-10.0, -10.0], [10.0, 10.0]]] * 3)
    pp = constrained_min_derivative(W, T, corridors=box, max_speed=100.0, max_accel=1000.0)
    assert pp.cost == pytest.approx(free.cost, rel=1e-6)
    t = np.linspace(0, 3, 61)
    np.testing.assert_allclose(pp.evaluate(t), free.evaluate(t), atol=1e-6)


def test_corridor_is_respected_at_samples_and_costs_more():
    free = min_derivative(W, T)
    t = np.linspace(0, 3, 301)
    assert free.evaluate(t)[:, 1].max() > 1.02                  # overshoots y = 1 unconstrained
    box = np.array([[[-1.0, -0.01], [4.0, 1.0]]] * 3)
    pp = constrained_min_derivative(W, T, corridors=box, samples=30)
    s = np.linspace(0, 1, 30)
    samples = np.concatenate([pp.breakpoints[i] + s * T[i] for i in range(3)])
    y = pp.evaluate(samples)[:, 1]
    assert y.max() <= 1.0 + 1e-7 and y.min() >= -0.01 - 1e-7
    assert pp.cost > free.cost
    np.testing.assert_allclose(pp.evaluate(pp.breakpoints), W, atol=1e-7)
    for j in range(4):                                         # continuity up to n - 1 = 3 kept
        left = pp.evaluate_segments(np.arange(2), np.ones(2), j)
        right = pp.evaluate_segments(np.arange(1, 3), np.zeros(2), j)
        np.testing.assert_allclose(left, right, atol=1e-6 * (1 + np.abs(left).max()))


def test_speed_and_acceleration_cones():
    free = min_derivative(W, T)
    tt = np.linspace(0, 3, 301)
    assert np.linalg.norm(free.evaluate(tt, 1), axis=1).max() > 2.45           # unconstrained peak 2.50
    pp = constrained_min_derivative(W, T, max_speed=2.3, max_accel=7.0, samples=25)
    s = np.linspace(0, 1, 25)
    samples = np.concatenate([pp.breakpoints[i] + s * T[i] for i in range(3)])
    assert np.linalg.norm(pp.evaluate(samples, 1), axis=1).max() <= 2.3 + 1e-6
    assert np.linalg.norm(pp.evaluate(samples, 2), axis=1).max() <= 7.0 + 1e-5
    assert pp.cost > free.cost


def test_infeasible_constraints_raise():
    box = np.array([[[-1.0, -1.0], [0.5, 2.0]]] * 3)          # waypoint x = 1 outside segment 0's box
    with pytest.raises(InfeasibleProblem):
        constrained_min_derivative(W, T, corridors=box)
    with pytest.raises(InfeasibleProblem):
        constrained_min_derivative(W, T, max_speed=0.5)        # 1.41 m in 1 s needs more than 0.5 m/s


def test_corridor_shape_is_checked():
    with pytest.raises(ValueError, match="corridors"):
        constrained_min_derivative(W, T, corridors=np.zeros((2, 2, 2)))


def test_feasibility_report_locates_violations():
    params = preset("hector")
    traj = min_snap_trajectory([[0, 0, 1], [1.5, 0, 1], [1.5, 1.5, 1]], [0.5, 0.5])
    rep = feasibility(traj, params, dt=0.005, max_tilt=0.5, max_speed=3.0)
    assert not rep
    assert "rotor_thrust" in rep.violations and "tilt" in rep.violations
    for a, b in rep.violations["tilt"]:
        assert 0 <= a <= b <= traj.duration
    i = np.argmax(rep.state.tilt)
    assert rep.state.tilt[i] <= rep.maxima["tilt"] <= rep.state.tilt[i] + 1e-3   # exact peak, between samples
    assert any(a <= rep.times[i] <= b for a, b in rep.violations["tilt"])
    dense = feasibility(traj, params, dt=1e-5, max_tilt=0.5, max_speed=3.0).state.rotor_thrusts.max()
    scale = max(abs(rep.minima["rotor_thrust"]), abs(rep.maxima["rotor_thrust"]))    # the bound's tolerance 1e-4
    assert rep.state.rotor_thrusts.max() <= dense <= rep.maxima["rotor_thrust"] <= dense + 1.01e-4 * scale
    assert "tilt" in rep.summary()
    slow = feasibility(traj.scaled(4.0), params, max_tilt=0.5, max_speed=3.0)
    assert slow and slow.ok


def test_higher_degree_adds_freedom_and_stays_accurate():
    free = min_derivative(W, T)
    pp9 = constrained_min_derivative(W, T, degree=9)
    assert pp9.cost == pytest.approx(free.cost, rel=1e-8)          # extra degree is not used
    with pytest.raises(InfeasibleProblem):
        constrained_min_derivative(W, T, max_speed=1.8, samples=20)   # degree 7 cannot
    pp = constrained_min_derivative(W, T, max_speed=1.8, samples=20, degree=11, continuity=4)
    s = np.linspace(0, 1, 20)
    samples = np.concatenate([pp.breakpoints[i] + s * T[i] for i in range(3)])
    assert np.linalg.norm(pp.evaluate(samples, 1), axis=1).max() <= 1.8 + 1e-6
    np.testing.assert_allclose(pp.evaluate(pp.breakpoints), W, atol=1e-7)
