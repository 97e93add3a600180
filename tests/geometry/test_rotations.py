"""Rotations: Z-X-Y Euler angles, quaternions, rate maps, hat/vee, SO(3) errors."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from flatpilot.errors import InvalidInput
from flatpilot.geometry import (
    attitude_error,
    attitude_error_function,
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    euler_zxy_to_rotmat,
    hat,
    quat_to_rotmat,
    rotmat_to_euler_zxy,
    rotmat_to_quat,
    vee,
)

angle = st.floats(-np.pi, np.pi, allow_nan=False)
half = st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, allow_nan=False)
vec3 = st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=3).map(np.array)


def test_zxy_is_the_product_of_elementary_rotations():
    phi, theta, psi = 0.3, -0.7, 2.1
    expected = Rotation.from_euler("ZXY", [psi, phi, theta]).as_matrix()  # intrinsic z, x, y
    assert np.allclose(euler_zxy_to_rotmat(phi, theta, psi), expected, atol=1e-14)


@given(half, angle, angle)
def test_euler_round_trip(phi, theta, psi):
    R = euler_zxy_to_rotmat(phi, theta, psi)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    back = rotmat_to_euler_zxy(R)
    assert np.allclose(euler_zxy_to_rotmat(*back), R, atol=1e-10)
    assert np.allclose(back, (phi, theta, psi), atol=1e-8)


@given(angle, angle, st.sampled_from([np.pi / 2, -np.pi / 2]))
def test_gimbal_lock_still_reproduces_R(theta, psi, phi):
    R = euler_zxy_to_rotmat(phi, theta, psi)
    back = rotmat_to_euler_zxy(R)
    assert np.allclose(euler_zxy_to_rotmat(*back), R, atol=1e-9)


@given(half, half, angle, vec3)
def test_body_rate_map_matches_finite_differences_of_R(phi, theta, psi, rates):
    """w_B = vee(R^T R'), with R' from Euler rates by central differences."""
    h = 1e-6
    angles = np.array([phi, theta, psi])
    Rp = euler_zxy_to_rotmat(*(angles + h * rates))
    Rm = euler_zxy_to_rotmat(*(angles - h * rates))
    R = euler_zxy_to_rotmat(*angles)
    w_fd = vee(R.T @ (Rp - Rm) / (2 * h))
    assert np.allclose(euler_rates_to_body_rates(phi, theta, rates), w_fd, atol=1e-6 * (1 + np.abs(rates).max()))
    assert np.allclose(body_rates_to_euler_rates(phi, theta, euler_rates_to_body_rates(phi, theta, rates)), rates,
                       atol=1e-8 * (1 + np.abs(rates).max()) / np.cos(phi))


def test_euler_rates_undefined_at_gimbal_lock():
    with pytest.raises(InvalidInput, match="gimbal lock"):
        body_rates_to_euler_rates(np.pi / 2, 0.0, [0.1, 0.0, 0.0])


@given(vec3, vec3)
def test_hat_is_the_cross_product_and_vee_inverts_it(w, v):
    assert np.allclose(hat(w) @ v, np.cross(w, v))
    assert np.allclose(vee(hat(w)), w)


def test_quaternion_round_trip_scalar_last():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = quat_to_rotmat(q)
    q2 = rotmat_to_quat(R)
    assert np.all(q2[:, 3] >= 0)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", q, q2)), 1.0)
    # scalar-last: a rotation of angle a about z is [0, 0, sin(a/2), cos(a/2)]
    assert np.allclose(quat_to_rotmat([0, 0, np.sin(0.25), np.cos(0.25)]), euler_zxy_to_rotmat(0, 0, 0.5))
    with pytest.raises(InvalidInput, match="zero quaternion"):
        quat_to_rotmat([0, 0, 0, 0])


@given(angle)
def test_attitude_error_about_one_axis(a):
    """For a rotation by a about e3: Psi = 1 - cos a and e_R = sin(a) e3."""
    R = euler_zxy_to_rotmat(0, 0, a)
    assert np.isclose(attitude_error_function(R, np.eye(3)), 1 - np.cos(a))
    assert np.allclose(attitude_error(R, np.eye(3)), [0, 0, np.sin(a)], atol=1e-12)
