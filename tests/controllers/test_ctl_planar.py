"""Planar quadrotor (seed 000): signs against the 3-D model, Jacobians, Hurwitz exactly under the gain conditions."""

import numpy as np
import pytest
from hypothesis import assume, given, strategies as st

from flatpilot.control.planar import PlanarPD, PlanarQuadrotor, planar_reference
from flatpilot.errors import InvalidInput
from flatpilot.geometry import rotmat_to_quat, euler_zxy_to_rotmat
from flatpilot.sim.integrate import integrate
from flatpilot.vehicles import Quadrotor, preset, wrench_to_rotor_thrusts

from control_support import Circle

MODEL = PlanarQuadrotor.from_params(preset("hummingbird"))


def test_planar_model_is_the_3d_model_restricted_to_the_yz_plane():
    p = preset("hummingbird").without_aerodynamics()
    quad = Quadrotor(p)
    rng = np.random.default_rng(0)
    for _ in range(5):
        y, z, phi, vy, vz, wphi = rng.normal(size=6)
        u = np.array([p.weight * (1 + rng.normal() * 0.3), 0.01 * rng.normal()])
        x3 = np.zeros(13)
        x3[[1, 2, 4, 5, 10]] = y, z, vy, vz, wphi
        x3[6:10] = rotmat_to_quat(euler_zxy_to_rotmat(phi, 0.0, 0.0))
        d3 = quad.derivative(x3, wrench_to_rotor_thrusts([u[0], u[1], 0, 0], p))
        d2 = MODEL.derivative([y, z, phi, vy, vz, wphi], u)
        np.testing.assert_allclose(d2[3:], [d3[4], d3[5], d3[10]], rtol=1e-10, atol=1e-12)


def test_jacobians_match_central_differences():
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, u = rng.normal(size=6), np.array([5.0, 0.01]) + rng.normal(size=2)
        A, B = MODEL.jacobians(x, u)
        h = 1e-6
        A_fd = np.column_stack([(MODEL.derivative(x + h * e, u) - MODEL.derivative(x - h * e, u)) / (2 * h) for e in np.eye(6)])
        B_fd = np.column_stack([(MODEL.derivative(x, u + h * e) - MODEL.derivative(x, u - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(A, A_fd, atol=1e-7)
        np.testing.assert_allclose(B, B_fd, atol=1e-7)


def test_hover_linearization_is_the_notes_model():
    A, B = MODEL.linearize()
    assert A[3, 2] == -MODEL.gravity and B[4, 0] == 1 / MODEL.mass and B[5, 1] == 1 / MODEL.inertia_xx
    np.testing.assert_array_equal(MODEL.derivative(np.zeros(6), MODEL.hover_input), np.zeros(6))


gain = st.floats(0.05, 2000.0)


@given(gain, gain, gain, gain, gain, gain)
def test_linearized_closed_loop_is_hurwitz_exactly_when_the_gain_conditions_hold(kpy, kdy, kpz, kdz, kpp, kdp):
    ctrl = PlanarPD(MODEL, kp_y=kpy, kd_y=kdy, kp_z=kpz, kd_z=kdz, kp_phi=kpp, kd_phi=kdp)
    cond = ctrl.gain_conditions()
    assume(abs(cond["lateral_margin"]) > 1e-6 * kpp * kdp * (kdy + kdp) ** 2)  # away from the boundary
    assert ctrl.is_hurwitz() == cond["stable"]
    np.testing.assert_allclose(np.sort_complex(ctrl.poles()),
                               np.sort_complex(np.r_[np.roots(ctrl.characteristic_polynomials()["height"]),
                                                     np.roots(ctrl.characteristic_polynomials()["lateral"])]),
                               rtol=1e-6, atol=1e-8)


def test_on_the_boundary_a_pole_pair_sits_on_the_imaginary_axis():
    kpp, kdp, kdy = 400.0, 30.0, 5.0
    kpy = kpp * kdy * (kdp - kdy) / kdp**2
    ctrl = PlanarPD(MODEL, kp_y=kpy, kd_y=kdy, kp_phi=kpp, kd_phi=kdp)
    assert abs(ctrl.gain_conditions()["lateral_margin"]) < 1e-9
    w = np.sqrt(kpp * kdy / kdp)
    assert np.min(np.abs(ctrl.poles() - 1j * w)) < 1e-6


def _fly(ctrl, x0, reference, duration=6.0, dt=1e-3):
    steps = int(duration / dt)
    refs = planar_reference(reference.flat_outputs(np.arange(steps + 1) * dt))
    return integrate(MODEL.derivative, x0, (lambda k, t, x: ctrl.control(x, refs[k]), steps), dt)


def test_nonlinear_closed_loop_tracks_a_circle_and_unstable_gains_diverge():
    ref = Circle(r=0.5, w=1.0, h=1.0)
    start = planar_reference(ref.flat_outputs(np.zeros(1)))[0]
    x0 = np.array([start[0] + 0.05, start[1] - 0.05, 0.0, start[2], start[3], 0.0])
    xs = _fly(PlanarPD(MODEL), x0, ref)
    truth = planar_reference(ref.flat_outputs(np.arange(xs.shape[0]) * 1e-3))
    err = np.hypot(xs[:, 0] - truth[:, 0], xs[:, 1] - truth[:, 1])
    assert err[-1000:].max() < 2e-3 and err[0] > 0.07
    bad = PlanarPD(MODEL, kp_y=40.0, kd_y=3.0, kp_phi=100.0, kd_phi=5.0)  # positive gains, condition violated
    assert not bad.gain_conditions()["stable"]
    growth = bad.poles().real.max()  # 1.61 1/s
    xs = _fly(bad, np.array([0.001, 1.0, 0, 0, 0, 0]), Circle(r=0.0, h=1.0), duration=2.0)
    assert np.abs(xs[-500:, 0]).max() > 0.2 * 0.001 * np.exp(growth * 1.5)


@pytest.mark.parametrize("name", PlanarPD.GAINS)
def test_bad_gains(name):
    for value in (0.0, -1.0, np.inf):
        with pytest.raises(InvalidInput, match=name):
            PlanarPD(MODEL, **{name: value})


def test_with_a_side_force_and_sensor_noise_the_planar_loop_stays_finite_and_bounded():
    """Constant 0.2 m g side force (a steady crosswind) and seeded noise on the measured state."""
    rng = np.random.default_rng(5)
    steps, dt = 5000, 1e-3
    noise = rng.normal(size=(steps, 6)) * [2e-3, 2e-3, 5e-3, 1e-2, 1e-2, 2e-2]
    push = np.array([0, 0, 0, 0.2 * MODEL.gravity, 0, 0])
    ref = np.array([0.0, 1.0, 0, 0, 0, 0, 0, 0])
    ctrl = PlanarPD(MODEL)
    xs = integrate(lambda x, u: MODEL.derivative(x, u) + push, np.array([0.0, 1.0, 0, 0, 0, 0]),
                   (lambda k, t, x: ctrl.control(x + noise[k], ref), steps), dt)
    assert np.all(np.isfinite(xs))
    # steady state: K_py e_y balances 0.2 g, so |y| settles near 0.2 g / K_py
    assert np.abs(xs[-1000:, 0]).max() < 1.2 * 0.2 * MODEL.gravity / ctrl.kp_y
    # and the height sags by what the tilt (about atan 0.2) costs: g (1 / cos - 1) / K_pz = 1.2 cm
    sag = MODEL.gravity * (np.sqrt(1 + 0.2**2) - 1) / ctrl.kp_z
    assert np.abs(xs[-1000:, 1] - 1.0).max() < 1.3 * sag
