"""The load flatness map against finite differences of its own outputs, forward simulation of the
open-loop inputs it produces, and its two limits (no load: the quadrotor's map; no cable: one rigid body)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flatpilot.errors import InfeasibleProblem, InvalidInput
from flatpilot.geometry import hat
from flatpilot.trajectory.flatness import flat_state
from flatpilot.trajectory.payload_flatness import (
    LOAD_REF_DIM, load_reference, payload_flat_state, unit_vector_derivatives,
)
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad

AMP = np.array([[0.8, 0.3, 0.2], [0.5, 0.6, 0.25]])   # (term, axis), m
FREQ = np.array([[1.1, 1.7, 2.3], [0.7, 2.9, 1.3]])   # rad/s
PHASE = np.array([[0.2, 1.0, -0.4], [1.5, -0.7, 0.3]])


def sine_ref(t):
    """A smooth load trajectory with exact derivatives to order 6 and a swinging yaw, (K, 24)."""
    t = np.atleast_1d(t)[:, None, None]
    out = np.zeros((t.shape[0], LOAD_REF_DIM))
    for k in range(7):
        # d^k/dt^k sin(w t + p) = w^k sin(w t + p + k pi / 2)
        v = np.sum(AMP * FREQ**k * np.sin(FREQ * t + PHASE + k * np.pi / 2), axis=1)
        out[:, 3 * k:3 * k + 3] = v
    out[:, 2] += 2.0
    tt = t[:, 0, 0]
    out[:, 21], out[:, 22], out[:, 23] = 0.3 * np.sin(0.7 * tt), 0.21 * np.cos(0.7 * tt), -0.147 * np.sin(0.7 * tt)
    return out


def _params(load_mass=0.4, cable_length=0.9, quad="hector"):
    return PayloadParams(preset(quad), load_mass, cable_length)


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-12)


def test_outputs_are_the_derivatives_of_each_other():
    p = _params()
    t = np.linspace(0.0, 3.0, 31)
    h = 1e-4
    s, sp, sm = (payload_flat_state(sine_ref(t + d), p) for d in (0.0, h, -h))
    fd = lambda a, b: (a - b) / (2 * h)  # noqa: E731
    for k in range(4):
        assert _rel(fd(sp.q_derivatives[k], sm.q_derivatives[k]), s.q_derivatives[k + 1]) < 1e-6
        assert _rel(fd(sp.tension[k], sm.tension[k]), s.tension[k + 1]) < 1e-6
    for k in range(4):
        a, b = slice(3 * k, 3 * k + 3), slice(3 * k + 3, 3 * k + 6)
        assert _rel(fd(sp.quad_flat[:, a], sm.quad_flat[:, a]), s.quad_flat[:, b]) < 1e-6
    for k in range(2):
        assert _rel(fd(sp.thrust_vector[k], sm.thrust_vector[k]), s.thrust_vector[k + 1]) < 1e-6
    assert _rel(fd(sp.thrust, sm.thrust), s.thrust_dot) < 1e-6
    assert _rel(fd(sp.R, sm.R), s.R @ hat(s.omega)) < 1e-6
    assert _rel(fd(sp.omega, sm.omega), s.omega_dot) < 1e-6
    assert np.allclose(np.linalg.norm(s.q, axis=1), 1.0)
    # the thrust vector points along body z with the thrust's magnitude
    assert np.allclose(s.thrust_vector[0], s.thrust[:, None] * s.R[:, :, 2], atol=1e-12)


def test_open_loop_inputs_fly_the_flat_trajectory():
    """RK4 of the model with the map's rotor thrusts (evaluated at the stage times): the load follows
    the flat trajectory to 1e-6 m over 2 s, and the cable, attitude and rates match the map."""
    p = _params()
    sys = SuspendedLoad(p)
    dt, steps = 2e-3, 1000
    t = np.arange(2 * steps + 1) * (dt / 2)
    fs = payload_flat_state(sine_ref(t), p)
    u = fs.rotor_thrusts
    x = fs.states()[0]
    err = 0.0
    for k in range(steps):
        i = 2 * k
        k1 = sys.derivative(x, u[i], taut=True)
        k2 = sys.derivative(x + dt / 2 * k1, u[i + 1], taut=True)
        k3 = sys.derivative(x + dt / 2 * k2, u[i + 1], taut=True)
        k4 = sys.derivative(x + dt * k3, u[i + 2], taut=True)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err = max(err, np.linalg.norm(x[0:3] - fs.ref[i + 2, 0:3]))
    assert err < 1e-6
    end = fs.states()[-1]
    assert np.allclose(x[6:12], end[6:12], atol=1e-6)
    assert np.linalg.norm((Rotation.from_quat(x[12:16]).inv() * Rotation.from_quat(end[12:16])).as_rotvec()) < 1e-6
    assert np.allclose(x[16:19], end[16:19], atol=1e-5)
    assert np.all(fs.tension[0] > 0)


def test_zero_load_limit_is_the_quadrotor_map_of_the_quadrotor_trajectory():
    """With m_L -> 0 the cable is weightless: the vehicle flies x_Q = x_L - L q as a lone quadrotor."""
    p = _params(load_mass=1e-10)
    s = payload_flat_state(sine_ref(np.linspace(0, 4, 41)), p)
    alone = flat_state(s.quad_flat, p.quad)
    for a, b in ((s.R, alone.R), (s.thrust, alone.thrust), (s.omega, alone.omega),
                 (s.omega_dot, alone.omega_dot), (s.moments, alone.moments), (s.rotor_thrusts, alone.rotor_thrusts)):
        assert _rel(a, b) < 1e-9


def test_short_cable_limit_is_one_rigid_body_of_the_total_mass():
    """With L -> 0 the pair is one quadrotor of mass m_Q + m_L at x_L (differences O(L))."""
    ref = sine_ref(np.linspace(0, 4, 41))
    flat = np.column_stack([ref[:, :15], ref[:, 21:]])
    for L in (1e-4, 1e-6):
        p = _params(cable_length=L)
        s = payload_flat_state(ref, p)
        rigid = flat_state(flat, p.quad.replace(mass=p.total_mass))
        assert _rel(s.thrust, rigid.thrust) < 50 * L
        assert _rel(s.omega, rigid.omega) < 50 * L
        assert _rel(s.moments, rigid.moments) < 50 * L


def test_hanging_still_and_a_steady_acceleration_closed_forms():
    p = _params(load_mass=0.5, cable_length=1.2)
    ref = np.zeros((2, LOAD_REF_DIM))
    ref[:, 2] = 1.0
    ref[1, 6] = 3.0                                   # constant x acceleration (jerk and higher zero)
    s = payload_flat_state(ref, p)
    g = 9.81
    assert np.isclose(s.tension[0, 0], 0.5 * g) and np.allclose(s.q[0], [0, 0, -1])
    assert np.allclose(s.quad_flat[0, :3], [0, 0, 2.2])
    # accelerating at a: the cable trails at atan(a / g), the whole pair tilts the same way
    a = 3.0
    assert np.isclose(s.tension[0, 1], 0.5 * np.hypot(a, g))
    assert np.isclose(s.cable_angle[1], np.arctan2(a, g))
    assert np.isclose(s.tilt[1], np.arctan2(a, g))
    assert np.isclose(s.thrust[1], p.total_mass * np.hypot(a, g))
    assert np.allclose(s.omega[1], 0) and np.allclose(s.moments[1], 0, atol=1e-12)


def test_unit_vector_derivatives_of_a_rotation_are_closed_form():
    """p(t) = r(t) [cos wt, sin wt, 0] with r(t) = 2 + t: u^(k) = w^k [cos(wt + k pi/2), sin(wt + k pi/2), 0]."""
    w, t = 1.3, np.linspace(0, 2, 9)
    p = np.zeros((5, t.size, 3))
    for k in range(5):
        c, sn = np.cos(w * t + k * np.pi / 2), np.sin(w * t + k * np.pi / 2)
        ck, sk = np.cos(w * t + (k - 1) * np.pi / 2), np.sin(w * t + (k - 1) * np.pi / 2)
        r = 2 + t
        # Leibniz on r(t) e(t) with r'' = 0: p^(k) = r e^(k) + k r' e^(k-1)
        p[k, :, 0] = r * w**k * c + (k * w ** (k - 1) * ck if k else 0)
        p[k, :, 1] = r * w**k * sn + (k * w ** (k - 1) * sk if k else 0)
    u, n = unit_vector_derivatives(p)
    for k in range(5):
        assert np.allclose(u[k, :, 0], w**k * np.cos(w * t + k * np.pi / 2), atol=1e-12)
        assert np.allclose(u[k, :, 1], w**k * np.sin(w * t + k * np.pi / 2), atol=1e-12)
    assert np.allclose(n[0], 2 + t) and np.allclose(n[1], 1) and np.allclose(n[2:], 0, atol=1e-12)


def test_a_load_falling_faster_than_gravity_is_infeasible():
    ref = np.zeros((3, LOAD_REF_DIM))
    ref[1, 8] = -9.81
    with pytest.raises(InfeasibleProblem, match="sample 1"):
        payload_flat_state(ref, _params())
    with pytest.raises(InvalidInput, match="ref"):
        payload_flat_state(np.zeros((3, 18)), _params())


def test_minimum_derivative_load_reference_starts_and_ends_hanging_still():
    ref = load_reference([[0, 0, 1], [2, 1, 1.5], [4, 0, 1]], [2.0, 2.0], yaw=0.3)
    rows = ref.load_outputs(np.array([0.0, 2.0, 4.0]))
    scale = np.abs(ref.load_outputs(np.linspace(0, 4, 41))[:, 3:21]).max()
    assert np.allclose(rows[[0, 2], 3:21], 0, atol=1e-9 * scale)
    s = payload_flat_state(ref.load_outputs(np.linspace(0, 4, 101)), _params())
    assert np.allclose(s.omega[[0, -1]], 0, atol=1e-7) and np.allclose(s.moments[[0, -1]], 0, atol=1e-7)
    with pytest.raises(InvalidInput, match="order"):
        load_reference([[0, 0, 1], [1, 0, 1]], [1.0], order=3)
