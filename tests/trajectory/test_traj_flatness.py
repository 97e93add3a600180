"""Differential flatness against finite differences, the published closed forms, and simulation."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flatpilot.errors import InfeasibleProblem
from flatpilot.geometry import vee
from flatpilot.trajectory import Helix, flat_state, min_snap_trajectory
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.vehicles.quadrotor import pack_plant
from flatpilot.sim.integrate import quad_rk4_batch


def _aggressive():
    W = np.array([[0.0, 0, 1], [1.0, 0.5, 1.6], [1.5, 1.5, 1.2], [0.5, 2.0, 1.0]])
    return min_snap_trajectory(W, [0.4, 0.35, 0.45], yaw=[0.0, 1.0, 2.5, 3.5])


@pytest.mark.parametrize("ref", [_aggressive(), Helix()], ids=["min-snap", "helix"])
def test_rates_and_accelerations_match_finite_differences_of_R(ref):
    params = preset("hector")
    t = np.linspace(0.05, 1.1, 23)
    h = 1e-5
    fs = flat_state(ref.flat_outputs(t), params)
    Rp, Rm = (flat_state(ref.flat_outputs(t + s), params).R for s in (h, -h))
    R_dot = (Rp - Rm) / (2 * h)
    R_ddot = (Rp - 2 * fs.R + Rm) / h**2
    Rt = np.swapaxes(fs.R, 1, 2)
    np.testing.assert_allclose(fs.omega, vee(Rt @ R_dot), atol=1e-7 * (1 + np.abs(fs.omega).max()))
    # R'' = R (hat(w)^2 + hat(w_dot)): the skew part of R' R'' is hat(w_dot)
    np.testing.assert_allclose(fs.omega_dot, vee(Rt @ R_ddot), atol=2e-4 * (1 + np.abs(fs.omega_dot).max()))
    # w_dot against finite differences of w itself (tighter)
    wp, wm = (flat_state(ref.flat_outputs(t + s), params).omega for s in (h, -h))
    np.testing.assert_allclose(fs.omega_dot, (wp - wm) / (2 * h), atol=1e-6 * (1 + np.abs(fs.omega_dot).max()))
    # thrust rate, and the moments from Euler's equation
    fp, fm = (flat_state(ref.flat_outputs(t + s), params).thrust for s in (h, -h))
    np.testing.assert_allclose(fs.thrust_dot, (fp - fm) / (2 * h), rtol=1e-6, atol=1e-7)
    J = params.inertia
    np.testing.assert_allclose(fs.moments, fs.omega_dot @ J + np.cross(fs.omega, fs.omega @ J), atol=1e-12)


def test_R_is_a_rotation_with_body_z_along_thrust_and_the_heading():
    ref = _aggressive()
    params = preset("crazyflie")
    flat = ref.flat_outputs(np.linspace(0, ref.duration, 50))
    fs = flat_state(flat, params)
    np.testing.assert_allclose(fs.R @ np.swapaxes(fs.R, 1, 2), np.broadcast_to(np.eye(3), fs.R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(fs.R), 1.0, atol=1e-12)
    thrust_vec = flat[:, 6:9] + [0, 0, params.gravity]
    np.testing.assert_allclose(fs.R[:, :, 2] * fs.thrust[:, None], params.mass * thrust_vec, atol=1e-12)
    # y_B is perpendicular to x_C = [cos psi, sin psi, 0]
    xc = np.column_stack([np.cos(flat[:, 15]), np.sin(flat[:, 15]), 0 * flat[:, 15]])
    np.testing.assert_allclose(np.sum(fs.R[:, :, 1] * xc, axis=1), 0.0, atol=1e-12)
    # rotor thrusts reproduce the wrench
    np.testing.assert_allclose(fs.rotor_thrusts @ params.mixing_matrix.T, fs.wrench, atol=1e-12)


def test_published_closed_forms_and_the_approximate_yaw_rate():
    ref = _aggressive()
    params = preset("hector")
    flat = ref.flat_outputs(np.linspace(0.02, ref.duration - 0.02, 40))
    fs = flat_state(flat, params)
    xb, yb, zb = fs.R[:, :, 0], fs.R[:, :, 1], fs.R[:, :, 2]
    jerk = flat[:, 9:12]
    hw = params.mass / fs.thrust[:, None] * (jerk - np.sum(zb * jerk, axis=1)[:, None] * zb)
    p, q = -np.sum(hw * yb, axis=1), np.sum(hw * xb, axis=1)
    psi, psi_dot = flat[:, 15], flat[:, 16]
    xc = np.column_stack([np.cos(psi), np.sin(psi), 0 * psi])
    yc = np.column_stack([-np.sin(psi), np.cos(psi), 0 * psi])
    r = (psi_dot * np.sum(yc * yb, axis=1) + p * np.sum(xc * zb, axis=1)) / np.linalg.norm(np.cross(xc, zb), axis=1)
    np.testing.assert_allclose(fs.omega, np.column_stack([p, q, r]), atol=1e-9)
    approx = psi_dot * zb[:, 2]                         # the widely copied r = psi' z_W . z_B
    assert np.abs(approx - r).max() > 1e-2              # is not exact on this trajectory


def test_free_fall_is_infeasible():
    flat = np.zeros((1, 18))
    flat[0, 8] = -9.81
    with pytest.raises(InfeasibleProblem, match="free fall"):
        flat_state(flat, preset("hector"))


def _initial_state(fs):
    return fs.states()[0]


@pytest.mark.parametrize("name", ["hector", "crazyflie"])
def test_plan_then_simulate_open_loop_with_solve_ivp(name):
    params = preset(name)
    W = np.array([[0.0, 0, 1], [0.4, 0.2, 1.2], [0.6, 0.6, 1.0]])
    ref = min_snap_trajectory(W, [0.5, 0.5], yaw=[0.0, 0.4, 0.8])
    quad = Quadrotor(params.without_aerodynamics())  # the flatness map is the rigid body's
    x0 = _initial_state(flat_state(ref.flat_outputs(np.array([0.0])), params))

    def rhs(t, x):
        u = flat_state(ref.flat_outputs(np.array([t])), params).rotor_thrusts[0]
        return quad.derivative(x, u)

    t_eval = np.linspace(0, 1.0, 21)
    sol = solve_ivp(rhs, (0, 1.0), x0, t_eval=t_eval, method="DOP853", rtol=1e-11, atol=1e-12)
    err = np.linalg.norm(sol.y[:3].T - ref.evaluate(t_eval), axis=1).max()
    assert err < 1e-4, err


def test_plan_then_simulate_open_loop_with_compiled_rk4():
    params = preset("hector")
    W = np.array([[0.0, 0, 1], [0.5, -0.3, 1.3], [1.0, 0.2, 1.0]])
    ref = min_snap_trajectory(W, [0.5, 0.5], yaw="facing")
    plant = pack_plant(params.without_aerodynamics())  # the flatness map is the rigid body's
    dt, steps = 2.5e-4, 4000
    # hold over each step the rotor thrusts of the step's midpoint (second order accurate)
    mid = flat_state(ref.flat_outputs((np.arange(steps) + 0.5) * dt), params).rotor_thrusts
    x = _initial_state(flat_state(ref.flat_outputs(np.array([0.0])), params))[None].copy()
    z = np.zeros((1, 3))
    out = np.empty_like(x)
    for k in range(steps):
        quad_rk4_batch(x, mid[k:k + 1], plant, z, z, z, False, dt, out)
        x, out = out, x
    err = np.linalg.norm(x[0, :3] - ref.evaluate([1.0])[0])
    assert err < 1e-4, err
