"""Rotor mixing and saturation priority."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.vehicles import allocate, preset, rotor_thrusts_to_wrench, wrench_to_rotor_thrusts

names = st.sampled_from(["crazyflie", "hector", "hummingbird", "lee2010", "nanoplus"])
unit = st.floats(-1, 1, allow_nan=False)


@given(names, st.lists(st.floats(0, 10, allow_nan=False), min_size=4, max_size=4))
def test_round_trip(name, f):
    p = preset(name)
    assert np.allclose(wrench_to_rotor_thrusts(rotor_thrusts_to_wrench(f, p), p), f, atol=1e-9)


@given(names, st.floats(0.05, 0.95), unit, unit, unit)
def test_allocation_exact_inside_limits_and_within_limits_always(name, frac, a, b, c):
    p = preset(name)
    span = p.rotor_thrust_max - p.rotor_thrust_min
    f_want = p.rotor_thrust_min + span * (frac + 0.04 * np.array([a, b, c, -a]))
    f_want = np.clip(f_want, p.rotor_thrust_min, p.rotor_thrust_max)
    w = rotor_thrusts_to_wrench(f_want, p)
    f, sat = allocate(w, p)
    assert not sat and np.allclose(f, f_want, atol=1e-12 * span)
    big = w * np.array([1.0, 50.0, 50.0, 50.0])
    f2, _ = allocate(big, p)
    assert np.all(f2 >= p.rotor_thrust_min - 1e-12) and np.all(f2 <= p.rotor_thrust_max + 1e-12)


def test_priority_tilt_then_thrust_then_yaw():
    p = preset("crazyflie")
    d = p.arm_length
    roll = 0.3 * p.hover_thrust * d
    yaw_huge = 10.0 * p.torque_coefficient * p.rotor_thrust_max
    f, sat = allocate([p.weight, roll, 0.0, yaw_huge], p)
    F, Mx, My, Mz = rotor_thrusts_to_wrench(f, p)
    assert sat
    assert np.isclose(F, p.weight) and np.isclose(Mx, roll) and np.isclose(My, 0.0, atol=1e-15)
    assert 0 < Mz < yaw_huge  # yaw gave what was left
    # roll/pitch too large: moments scaled down together (direction kept) to the most the rotors can give,
    # one rotor at each limit, and the collective thrust where that moment fits
    f, sat = allocate([p.weight, 10 * roll, 5 * roll, 0.0], p)
    F, Mx, My, _ = rotor_thrusts_to_wrench(f, p)
    assert sat and np.isclose(Mx / My, 2.0) and Mx < 10 * roll
    assert np.isclose(f.min(), p.rotor_thrust_min) and np.isclose(f.max(), p.rotor_thrust_max)


@pytest.mark.parametrize("name", ["crazyflie", "hector", "hummingbird", "lee2010", "nanoplus"])
def test_attitude_authority_at_zero_or_negative_collective_thrust(name):
    """An inverted vehicle's controller asks for negative thrust and a moment to turn upright: the moment is
    delivered in full on the least collective thrust that carries it (a rotor at its minimum), instead of
    the thrust being clipped first and the moment vanishing with it."""
    p = preset(name)
    moment = 0.25 * (p.rotor_thrust_max - p.rotor_thrust_min) * p.arm_length
    for F_wanted in (-p.weight, 0.0, 4 * p.rotor_thrust_min):
        for Mx, My in ((moment, 0.0), (0.0, -moment), (0.6 * moment, 0.6 * moment)):
            f, sat = allocate([F_wanted, Mx, My, 0.0], p)
            F, Mx_out, My_out, Mz_out = rotor_thrusts_to_wrench(f, p)
            assert sat and np.allclose([Mx_out, My_out], [Mx, My], rtol=1e-12, atol=1e-15)
            assert np.isclose(f.min(), p.rotor_thrust_min, atol=1e-15) and F > 4 * p.rotor_thrust_min


@given(names, st.floats(-3, 3), unit, unit, unit)
def test_saturated_moment_is_the_largest_that_fits(name, thrust, a, b, c):
    """Any wrench: the delivered roll/pitch moment is the wanted one scaled by beta in [0, 1]; when beta < 1
    no collective thrust fits more (a rotor sits at each limit); without yaw, the thrust is the wanted one
    whenever the delivered moment leaves room for it."""
    p = preset(name)
    span = p.rotor_thrust_max - p.rotor_thrust_min
    want = np.array([thrust * p.weight, 3 * a * span * p.arm_length, 3 * b * span * p.arm_length,
                     c * span * p.torque_coefficient])
    f, _ = allocate(want, p)
    got = rotor_thrusts_to_wrench(f, p)
    tol = 1e-9 * span
    assert np.all(f >= p.rotor_thrust_min - tol) and np.all(f <= p.rotor_thrust_max + tol)
    scale = np.linalg.norm(want[1:3])
    if scale > 1e-6 * span * p.arm_length:
        beta = got[1:3] @ want[1:3] / scale**2
        assert -1e-9 <= beta <= 1 + 1e-9
        assert np.allclose(got[1:3], beta * want[1:3], atol=1e-9 * scale)
        if beta < 1 - 1e-9:
            assert f.min() < p.rotor_thrust_min + tol and f.max() > p.rotor_thrust_max - tol
    f, _ = allocate(want * [1, 1, 1, 0], p)  # (the yaw moment, last, may lift a rotor off its limit)
    if not np.isclose(f.sum(), want[0], rtol=1e-9, atol=tol):
        assert f.min() < p.rotor_thrust_min + tol or f.max() > p.rotor_thrust_max - tol


def test_bad_shapes():
    with pytest.raises(InvalidInput, match="wrench"):
        allocate([1.0, 2.0, 3.0], preset("crazyflie"))
    with pytest.raises(InvalidInput, match="rotor_thrusts"):
        rotor_thrusts_to_wrench(np.ones(5), preset("crazyflie"))
