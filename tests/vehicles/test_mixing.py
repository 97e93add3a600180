"""Rotor mixing and saturation priority."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.vehicles import allocate, preset, rotor_thrusts_to_wrench, wrench_to_rotor_thrusts

names = st.sampled_from(["crazyflie", "hector", "hummingbird", "nanoplus"])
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


def test_priority_thrust_and_tilt_before_yaw():
    p = preset("crazyflie")
    d = p.arm_length
    roll = 0.3 * p.hover_thrust * d
    yaw_huge = 10.0 * p.torque_coefficient * p.rotor_thrust_max
    f, sat = allocate([p.weight, roll, 0.0, yaw_huge], p)
    F, Mx, My, Mz = rotor_thrusts_to_wrench(f, p)
    assert sat
    assert np.isclose(F, p.weight) and np.isclose(Mx, roll) and np.isclose(My, 0.0, atol=1e-15)
    assert 0 < Mz < yaw_huge  # yaw gave what was left
    # roll/pitch too large: collective thrust kept, moments scaled down together, direction kept
    f, sat = allocate([p.weight, 10 * roll, 5 * roll, 0.0], p)
    F, Mx, My, _ = rotor_thrusts_to_wrench(f, p)
    assert sat and np.isclose(F, p.weight) and np.isclose(Mx / My, 2.0) and Mx < 10 * roll


def test_bad_shapes():
    with pytest.raises(InvalidInput, match="wrench"):
        allocate([1.0, 2.0, 3.0], preset("crazyflie"))
    with pytest.raises(InvalidInput, match="rotor_thrusts"):
        rotor_thrusts_to_wrench(np.ones(5), preset("crazyflie"))
