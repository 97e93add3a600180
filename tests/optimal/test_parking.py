"""Optimal parking against the notes' solutions: never slower than the Lyapunov law with the same
input bounds, never more input energy than the flat cubic over the same time."""

import numpy as np
import pytest

from flatpilot.control.ground import AicardiPoseController, wrap_angle
from flatpilot.optimal import kinematic_car, unicycle
from flatpilot.optimal.point_to_point import optimal_move
from flatpilot.trajectory.planar_basis import pose_boundary_trajectory
from flatpilot.trajectory.planar_flatness import car_from_flat, unicycle_from_flat


def _lyapunov_parking_time(start, goal, v_max, w_max, dt=0.005, limit=60.0):
    """Aicardi et al.'s law, inputs clipped to the bounds, until within 1 cm and 0.02 rad (RK4)."""
    law = AicardiPoseController(k1=1.0, k2=3.0, k3=2.0)

    def f(x):
        u = law.command(x[None], goal=goal)[0]
        v, w = np.clip(u[0], -v_max, v_max), np.clip(u[1], -w_max, w_max)
        return np.array([v * np.cos(x[2]), v * np.sin(x[2]), w])

    x = np.array(start, float)
    for k in range(int(limit / dt)):
        if np.hypot(*(x[:2] - goal[:2])) < 0.01 and abs(wrap_angle(x[2] - goal[2])) < 0.02:
            return k * dt
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.inf


@pytest.mark.parametrize("goal", [[2.0, 1.0, np.pi / 2], [-1.0, 1.5, 0.0], [1.5, -0.5, -np.pi / 3]])
def test_minimum_time_unicycle_parking_beats_the_lyapunov_law(goal):
    v_max, w_max = 0.8, 1.0
    lyapunov = _lyapunov_parking_time([0.0, 0.0, 0.0], np.array(goal), v_max, w_max)
    sol = optimal_move(unicycle(max_speed=v_max, max_turn_rate=w_max), [0.0, 0.0, 0.0], goal, intervals=50,
                       guess_duration=lyapunov)
    assert sol
    assert sol.duration <= lyapunov
    assert np.all(np.abs(sol.inputs) <= [v_max + 1e-8, w_max + 1e-8])


def _flat_energy(traj, T, robot, wheelbase=1.0, samples=4001):
    t = np.linspace(0, T, samples)
    p, v, a = (traj.evaluate(t, order=k) for k in range(3))
    _, u = car_from_flat(p, v, a, wheelbase=wheelbase) if robot == "car" else unicycle_from_flat(p, v, a)
    return float(np.trapezoid(np.sum(u**2, axis=1), t))


@pytest.mark.parametrize("robot", ["unicycle", "car"])
def test_minimum_energy_never_above_the_flat_cubic(robot):
    start, goal, T = np.array([0.0, 0.0, 0.0]), np.array([4.0, 1.0, 0.0]), 6.0
    flat = pose_boundary_trajectory(start, goal, T, start_speed=0.7, goal_speed=0.7)
    model = kinematic_car(wheelbase=1.0, max_speed=5.0, max_steer=1.2) if robot == "car" else unicycle(max_speed=5.0, max_turn_rate=5.0)
    sol = optimal_move(model, start, goal, objective="energy", duration=T, intervals=80)
    assert sol
    assert sol.duration == pytest.approx(T, rel=1e-7)
    assert sol.objective <= _flat_energy(flat, T, robot)
