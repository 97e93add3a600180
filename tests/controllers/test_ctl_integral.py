"""SE(3) integral action (``k_i``): the steady offsets it removes, its bound, and its exact rates."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from flatpilot.control import SE3Controller
from flatpilot.control.se3 import INTEGRAL_SHARE, _se3_targets, se3_kernel
from flatpilot.errors import InvalidInput
from flatpilot.sim import Disturbances, Hover, simulate
from flatpilot.sim.disturbances import Impulse
from flatpilot.vehicles import Quadrotor, preset, wrench_to_rotor_thrusts

from control_support import LeeHelix

CF = preset("crazyflie").without_aerodynamics()
K_I = 6.0 * CF.mass        # s^3 + 5.4 s^2 + 9 s + 6: slowest pole -1.13 1/s


def _hover_flight(controller, vehicle, disturbances=None, duration=12.0):
    return simulate(Quadrotor(vehicle), controller, Hover([0.0, 0.0, 1.0]), duration=duration, dt=0.002,
                    disturbances=disturbances, record_every=50)


def test_without_integral_a_heavier_vehicle_sags_by_the_closed_form_and_with_it_the_sag_vanishes():
    """A 5 % mass the law does not know: ``e_z = -Delta m g / k_x`` at rest (Lee 2010), then 0 with ``k_i``."""
    heavy = dataclasses.replace(CF, mass=1.05 * CF.mass)
    plain, integral = SE3Controller(CF), SE3Controller(CF, k_i=K_I)
    sag = 0.05 * CF.mass * CF.gravity / plain.k_x
    z_plain = _hover_flight(plain, heavy).states[-1, 2]
    z_integral = _hover_flight(integral, heavy).states[-1, 2]
    np.testing.assert_allclose(1.0 - z_plain, sag, rtol=1e-6)
    assert abs(1.0 - z_integral) < 1e-4 * sag


def test_a_constant_push_is_cancelled_until_the_integral_reaches_its_bound():
    """Below the bound a constant world force leaves no offset. Above it the integral holds its share and the
    position error carries the rest: less offset than without the integral, none of it wound up past the bound
    (the kernel-level bound is exact: ``test_the_integral_holds_its_bound_and_stops_growing_against_it``).

    (The offset without the integral is not ``F / k_x``: the law's exact rates predict the acceleration from the
    model, which does not know the push, so it settles with a small attitude error.)
    """
    weight = CF.mass * CF.gravity
    ends = {}
    for ki in (0.0, K_I):
        for share in (0.3, 0.7):
            push = Disturbances(force_impulses=(Impulse(0.0, 100.0, (share * weight, 0.0, 0.0)),))
            ends[ki, share] = _hover_flight(SE3Controller(CF, k_i=ki), CF, push, duration=16.0).states[-1, :3]
    k_x = SE3Controller(CF).k_x
    np.testing.assert_allclose(ends[K_I, 0.3], [0.0, 0.0, 1.0], atol=1e-6 * weight / k_x)
    assert ends[0.0, 0.3][0] > 0.3 * weight / k_x                              # the offset the integral removed
    assert 0.1 * weight / k_x < ends[K_I, 0.7][0] < ends[0.0, 0.7][0] - 0.4 * weight / k_x


def test_desired_rates_stay_exact_derivatives_with_the_integral_term():
    """``W_d`` and ``W_d'`` against central differences of ``R_d(t)`` along a continuous-time closed loop whose
    state carries the integral ``I' = e_x`` (started away from zero so ``-k_i I`` is large)."""
    p = preset("lee2010").without_aerodynamics()
    quad, ref = Quadrotor(p), LeeHelix()
    ctrl = SE3Controller(p, k_x=16 * p.mass, k_v=5.6 * p.mass, k_R=8.81, k_Omega=2.54, k_i=4.0 * p.mass)
    gains, model = ctrl.gains_vector(), ctrl.packed_model()
    out = np.empty(5)

    def f(t, y):
        r = ref.flat_outputs(t)[0]
        se3_kernel(y[:13], r, gains, model, y[13:].copy(), 0.0, out)
        return np.r_[quad.derivative(y[:13], wrench_to_rotor_thrusts(out[:4], p)), y[:3] - r[:3]]

    y0 = np.r_[quad.hover_state([0, 0, 0]), 0.05, -0.04, 0.03]
    sol = solve_ivp(f, (0.0, 0.8), y0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)

    def desired(s):
        y = sol.sol(s)
        _, _, _, d1, d2, d3, W, W1 = _se3_targets(y[:13], ref.flat_outputs(s)[0], gains, model, y[13:])
        return np.column_stack([d1, d2, d3]), np.array(W), np.array(W1)

    h = 1e-4
    for t in (0.2, 0.5, 0.7):
        (Rm, Wm, _), (R0, W, W1), (Rp, Wp, _) = (desired(s) for s in (t - h, t, t + h))
        S = R0.T @ (Rp - Rm) / (2 * h)
        np.testing.assert_allclose(W, [S[2, 1], S[0, 2], S[1, 0]], atol=1e-6 * (1 + np.abs(W).max()))
        np.testing.assert_allclose(W1, (Wp - Wm) / (2 * h), atol=1e-5 * (1 + np.abs(W1).max()))
    assert np.abs(sol.y[13:, -1] - y0[13:]).max() > 1e-3     # the integral moved


def test_the_integral_holds_its_bound_and_stops_growing_against_it():
    ctrl = SE3Controller(CF, k_i=K_I)
    bound = INTEGRAL_SHARE * CF.mass * CF.gravity / K_I
    x = Quadrotor(CF).hover_state([1.0, 0.0, 1.0])            # 1 m off the reference, pushing I up
    ref = Hover([0.0, 0.0, 1.0]).flat_outputs(np.zeros(1))[0]
    memory, out = np.array([bound, -bound, 0.0]), np.empty(5)
    se3_kernel(x, ref, ctrl.gains_vector(), ctrl.packed_model(), memory, 0.01, out)
    np.testing.assert_array_equal(memory, [bound, -bound, 0.0])   # held at +bound, -bound moves back by e_x dt = 0
    x[0] = -1.0
    se3_kernel(x, ref, ctrl.gains_vector(), ctrl.packed_model(), memory, 0.01, out)
    np.testing.assert_allclose(memory, [bound - 0.01, -bound, 0.0], rtol=1e-15)


def test_wrench_is_a_single_evaluation_and_k_i_zero_is_lee_2010_bit_for_bit():
    rng = np.random.default_rng(3)
    x = Quadrotor(CF).hover_state([0.1, -0.2, 1.1])
    x[3:6] = rng.normal(size=3)
    ref = LeeHelix().flat_outputs(np.array([0.4]))[0]
    with_ki, lee = SE3Controller(CF, k_i=K_I), SE3Controller(CF)
    np.testing.assert_array_equal(with_ki.wrench(x, ref), with_ki.wrench(x, ref))
    a, b = with_ki.wrench(x, ref), lee.wrench(x, ref)
    np.testing.assert_array_equal(a[[0, 4]], b[[0, 4]])          # zero memory: no integral force, the same attitude
    assert np.abs(a[1:4] - b[1:4]).max() > 1e-6                  # but I' = e_x enters the exact desired rates
    a = simulate(Quadrotor(CF), lee, LeeHelix(), duration=1.0, dt=0.002)
    b = simulate(Quadrotor(CF), SE3Controller(CF, k_i=0.0), LeeHelix(), duration=1.0, dt=0.002)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("value", [-1.0, np.nan, np.inf])
def test_bad_integral_gains_name_the_gain(value):
    with pytest.raises(InvalidInput, match="k_i"):
        SE3Controller(CF, k_i=value)


def test_the_certificate_refuses_a_law_with_integral_action():
    from flatpilot.control.certificate import lee_certificate

    with pytest.raises(InvalidInput, match="k_i"):
        lee_certificate(SE3Controller(CF, k_i=K_I), B=2.0 * CF.weight, psi1=0.2)


@settings(max_examples=200, deadline=None)
@given(kx=st.floats(0.5, 50.0), kv=st.floats(0.5, 50.0), share=st.floats(0.05, 3.0))
def test_the_integral_bound_is_where_the_linear_position_loop_turns_unstable(kx, kv, share):
    """``k_i < k_x k_v / m`` (Routh-Hurwitz) against the roots of ``m s^3 + k_v s^2 + k_x s + k_i``; a gain at or
    past the bound is refused naming ``k_i``."""
    m = CF.mass
    k_i = share * kx * kv / m
    stable = np.roots([m, kv, kx, k_i]).real.max() < 0.0
    if abs(share - 1.0) > 1e-6:
        assert stable == (share < 1.0)
    ctrl = SE3Controller(CF, k_x=kx, k_v=kv, k_i=k_i)
    assert ctrl.integral_limit() == pytest.approx(kx * kv / m)
    assert (ctrl.unstable_reason() is None) == (share < 1.0)


def test_simulate_and_scenarios_refuse_an_unstable_integral_naming_it():
    from flatpilot.scenario import parse_scenario
    from flatpilot.scenario.builtin import builtin_scenario_text
    from flatpilot.scenario.pipeline import fly

    ctrl = SE3Controller(CF, k_i=2.0 * SE3Controller(CF).integral_limit())
    with pytest.raises(InvalidInput, match="k_i"):
        simulate(Quadrotor(CF), ctrl, Hover([0.0, 0.0, 1.0]), duration=0.1, dt=0.002)
    text = builtin_scenario_text("rubble").replace("k_i = 3.0 ", "k_i = 300.0 ")
    with pytest.raises(InvalidInput, match="controller.gains: k_i"):
        fly(parse_scenario(text))


def test_so3_integral_removes_the_sag_its_closed_form_predicts_and_refuses_an_unstable_axis():
    """Mellinger-Kumar in acceleration units: a 5 % mass error sags ``0.05 g / kp_z`` without ``ki_position``."""
    from flatpilot.control import SO3Controller

    heavy = dataclasses.replace(CF, mass=1.05 * CF.mass)
    plain = SO3Controller(CF)
    integral = SO3Controller(CF, ki_position=[6.0, 6.0, 16.0])        # z: s^3 + 8 s^2 + 16 s + 16, poles -5.7, -1.2 +- 1.2j
    sag = 0.05 * CF.gravity / plain.kp_position[2]
    np.testing.assert_allclose(1.0 - _hover_flight(plain, heavy).states[-1, 2], sag, rtol=1e-6)
    assert abs(1.0 - _hover_flight(integral, heavy).states[-1, 2]) < 1e-4 * sag
    assert SO3Controller(CF, ki_position=[0.0, 0.0, 127.0]).unstable_reason() is None       # kp kd = 128 on z
    assert "axis z" in SO3Controller(CF, ki_position=[0.0, 0.0, 128.0]).unstable_reason()
