"""The 3-D quadrotor model against closed forms, conservation laws and an independent integrator."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from flatpilot.errors import InvalidInput
from flatpilot.sim import simulate_open_loop
from flatpilot.vehicles import Quadrotor, preset

G = 9.81


def test_hover_is_an_exact_equilibrium():
    for name in ("crazyflie", "hector", "hummingbird"):
        quad = Quadrotor(preset(name))
        x0 = quad.hover_state([1.0, -2.0, 3.0], yaw=0.7)
        xs = simulate_open_loop(quad, np.full((500, 4), quad.params.hover_thrust), 0.002, x0)
        assert np.abs(xs - x0).max() < 1e-12


def test_free_fall_and_constant_thrust_closed_form():
    quad = Quadrotor(preset("hector").without_aerodynamics())
    x0 = quad.hover_state([0.0, 0.0, 10.0])
    x0[3:6] = [1.0, -0.5, 2.0]
    t = 1.5
    fall = simulate_open_loop(quad, np.zeros((150, 4)), 0.01, x0)[-1]
    assert np.allclose(fall[0:3], x0[0:3] + x0[3:6] * t - [0, 0, 0.5 * G * t**2], atol=1e-10)
    thrust = 1.3 * quad.params.weight
    a = thrust / quad.params.mass - G
    climb = simulate_open_loop(quad, np.full((150, 4), thrust / 4), 0.01, x0)[-1]
    assert np.allclose(climb[0:3], x0[0:3] + x0[3:6] * t + [0, 0, 0.5 * a * t**2], atol=1e-10)
    assert np.allclose(climb[6:13], x0[6:13])


def test_torque_free_rigid_body_conserves_energy_and_momentum():
    """Zero thrust: no torque. Spin near the intermediate axis (it tumbles) for 10 s."""
    params = preset("hector").without_aerodynamics().replace(inertia=np.diag([0.01, 0.02, 0.03]))
    quad = Quadrotor(params)
    x0 = quad.hover_state([0.0, 0.0, 0.0])
    x0[10:13] = [0.05, 4.0, 0.05]
    xs = simulate_open_loop(quad, np.zeros((50_000, 4)), 2e-4, x0)
    J = params.inertia
    w = xs[:, 10:13]
    R = Rotation.from_quat(xs[:, 6:10]).as_matrix()
    energy = 0.5 * np.einsum("ki,ij,kj->k", w, J, w)
    momentum = np.einsum("kij,kj->ki", R, w @ J.T)
    assert np.abs(w[:, 1]).min() < 1.0  # it really tumbled
    assert np.abs(energy / energy[0] - 1).max() < 1e-8
    assert np.abs(momentum - momentum[0]).max() / np.linalg.norm(momentum[0]) < 1e-8


def test_rk4_matches_solve_ivp_on_random_rotor_inputs():
    rng = np.random.default_rng(3)
    params = preset("hummingbird").replace(drag_coefficients=[0.01, 0.01, 0.02], flapping_coefficient=1e-6)
    quad = Quadrotor(params)
    x0 = quad.hover_state([0.0, 0.0, 1.0])
    x0[10:13] = rng.normal(0, 1, 3)
    segments = params.hover_thrust * (1 + 0.1 * rng.standard_normal((20, 4)))  # 20 x 0.025 s
    dt, per = 2.5e-4, 100
    ours = simulate_open_loop(quad, np.repeat(segments, per, axis=0), dt, x0, wind=[1.0, -2.0, 0.5])
    x = x0.copy()
    for k, f in enumerate(segments):
        sol = solve_ivp(lambda t, s: quad.derivative(s, f, wind=[1.0, -2.0, 0.5]), (0, per * dt), x,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
        mine = ours[(k + 1) * per]
        scale = np.abs(x).max()
        assert np.allclose(mine[:6], x[:6], rtol=0, atol=1e-10 * scale)
        R1 = Rotation.from_quat(mine[6:10]).as_matrix()
        R2 = Rotation.from_quat(x[6:10]).as_matrix()
        assert np.abs(R1 - R2).max() < 1e-10
        assert np.allclose(mine[10:13], x[10:13], rtol=0, atol=1e-10 * scale)


def test_rotor_drag_closed_forms():
    """Level, at hover thrust, zero airspeed except as stated (hubs in the body plane, rotor speed w_h):
    translating horizontally at v: m v' = -4 k_d w_h v - |v| c_D v + 4 k_h |v|^2 e3 (translational lift;
    no moment: the four hub forces cancel about the centre of mass); yawing at rate r: J_zz r' = -4 k_d w_h d^2 r (each hub drags against its own
    circular motion, and lifts 4 k_h (r d)^2); rolling at rate p: thrust changes by -k_z w_h sum(p y_i) = 0 but the inflow makes a
    damping moment J_xx p' = -k_z w_h sum(y_i^2) p."""
    p = preset("hummingbird")
    quad = Quadrotor(p)
    f = np.full(4, p.hover_thrust)
    w_h = np.sqrt(p.hover_thrust / p.k_thrust)
    d, kd, kz = p.arm_length, p.rotor_drag_coefficient, p.induced_inflow_coefficient
    x = quad.hover_state([0.0, 0.0, 1.0])
    x[3:6] = [2.0, -1.0, 0.0]
    dx = quad.derivative(x, f)
    v = x[3:6]
    expected = (-4 * kd * w_h * v - np.linalg.norm(v) * p.parasitic_drag * v
                + [0, 0, 4 * p.translational_lift_coefficient * v @ v]) / p.mass
    assert np.allclose(dx[3:6], expected, rtol=1e-12, atol=1e-15) and np.allclose(dx[10:13], 0.0, atol=1e-12)
    x = quad.hover_state([0.0, 0.0, 1.0])
    x[12] = 3.0
    dx = quad.derivative(x, f)
    assert np.isclose(dx[12], -4 * kd * w_h * d**2 * 3.0 / p.inertia[2, 2], rtol=1e-12)
    assert np.allclose(dx[3:6], [0, 0, 4 * p.translational_lift_coefficient * (3.0 * d) ** 2 / p.mass], atol=1e-12)
    x = quad.hover_state([0.0, 0.0, 1.0])
    x[10] = 2.0
    dx = quad.derivative(x, f)
    y = p.rotor_positions[:, 1]
    assert np.isclose(dx[10], -kz * w_h * np.sum(y**2) * 2.0 / p.inertia[0, 0], rtol=1e-12)


@given(st.lists(st.floats(-20, 20), min_size=3, max_size=3), st.lists(st.floats(-5, 5), min_size=3, max_size=3),
       st.sampled_from(["crazyflie", "hector", "hummingbird", "lee2010", "nanoplus"]))
def test_wind_is_relative_air_velocity(wind, rates, name):
    """Flying at v in still air is flying at rest in the wind -v (same forces, same moments), for any
    attitude and body rates; and with the aerodynamics off, wind does nothing."""
    p = preset(name)
    quad = Quadrotor(p)
    x = quad.hover_state([0.0, 0.0, 1.0])
    x[6:10] = [0.3, -0.2, 0.5, 0.78]
    x[6:10] /= np.linalg.norm(x[6:10])
    x[10:13] = rates
    f = p.hover_thrust * np.array([1.1, 0.9, 1.0, 1.2])
    moving = x.copy()
    moving[3:6] = -np.asarray(wind)
    a, b = quad.derivative(moving, f), quad.derivative(x, f, wind=wind)
    assert np.allclose(a[3:], b[3:], rtol=1e-12, atol=1e-12)
    rigid = Quadrotor(p.without_aerodynamics())
    assert np.array_equal(rigid.derivative(x, f, wind=wind), rigid.derivative(x, f))


def test_aerodynamics_off_is_the_rigid_body_bit_for_bit():
    """Zero coefficients: the plant skips the aerodynamic terms, so nothing changes in the last bit."""
    p = preset("crazyflie").without_aerodynamics()
    quad = Quadrotor(p)
    x = quad.hover_state([0.0, 0.0, 1.0])
    x[3:6], x[10:13] = [1.0, 2.0, -3.0], [0.5, -0.25, 2.0]
    f = p.hover_thrust * np.array([1.1, 0.9, 1.0, 1.2])
    dx = quad.derivative(x, f, wind=[4.0, 0.0, 1.0])
    R = Rotation.from_quat(x[6:10]).as_matrix()
    assert np.allclose(dx[3:6], (R @ [0, 0, f.sum()]) / p.mass - [0, 0, G], rtol=1e-14, atol=1e-15)
    assert np.array_equal(dx, quad.derivative(x, f))


def test_batch_equals_single_runs():
    rng = np.random.default_rng(5)
    quad = Quadrotor(preset("crazyflie"))
    n = 7
    x0 = np.stack([quad.hover_state(rng.normal(size=3), yaw=rng.uniform(-3, 3)) for _ in range(n)])
    x0[:, 10:13] = rng.normal(0, 2, (n, 3))
    u = quad.params.hover_thrust * (1 + 0.2 * rng.standard_normal((200, n, 4)))
    batch = simulate_open_loop(quad, u, 0.001, x0)
    for i in range(n):
        single = simulate_open_loop(quad, u[:, i], 0.001, x0[i])
        assert np.array_equal(single, batch[:, i])


def test_motor_dynamics_lag_the_rotor_speeds():
    p = preset("crazyflie")
    quad = Quadrotor(p, motor_dynamics=True)
    x0 = quad.hover_state([0.0, 0.0, 1.0])
    w_hover = x0[13]
    w_cmd = np.full((1000, 4), 1.2 * w_hover)
    xs = simulate_open_loop(quad, w_cmd, 1e-4, x0)
    tau = p.motor_time_constant
    expected = 1.2 * w_hover - 0.2 * w_hover * np.exp(-0.1 / tau)
    assert np.allclose(xs[-1, 13:17], expected, rtol=1e-9)
    with pytest.raises(InvalidInput, match="motor_dynamics"):
        Quadrotor(preset("hector"), motor_dynamics=True)  # no motor time constant


def test_derivative_rejects_bad_input():
    quad = Quadrotor(preset("crazyflie"))
    with pytest.raises(InvalidInput, match="state"):
        quad.derivative(np.zeros(12), np.zeros(4))
    with pytest.raises(InvalidInput, match="inputs"):
        quad.derivative(quad.hover_state([0, 0, 0]), [0.0, np.nan, 0.0, 0.0])
    with pytest.raises(InvalidInput, match="dt"):
        simulate_open_loop(quad, np.zeros((3, 4)), 0.0, quad.hover_state([0, 0, 0]))
