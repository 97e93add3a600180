"""The MEKF's structured kernels against the dense matrix formulas they stand for: the covariance
propagation is ``F P F^T + Q`` with the transition built block by block from the IMU samples, the
scalar updates are the Joseph product ``(I - k h) P (I - k h)^T + r k k^T``, the reset is
``G P G^T``; and the paired normal draws are standard normal."""

import numpy as np
import scipy.stats
from hypothesis import given, settings, strategies as st

from flatpilot.estimation._random import normal_pair
from flatpilot.estimation._so3 import quat_exp, quat_multiply, quat_rotmat, yaw_zxy
from flatpilot.estimation.mekf import (
    mekf_propagate_covariance, mekf_propagate_state, mekf_update_heading, mekf_update_position, mekf_workspace,
)

G = 9.81


def _rotmat(q):
    R = np.empty((3, 3))
    quat_rotmat(q.copy(), R)
    return R


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _random_filter(rng, inverted):
    x = np.zeros(16)
    x[0:6] = rng.normal(size=6)
    q = rng.normal(size=4)
    x[6:10] = [1.0, 0.0, 0.0, 0.0] if inverted else q / np.linalg.norm(q)
    x[10:16] = 0.05 * rng.normal(size=6)
    A = rng.normal(size=(15, 15))
    return x, A @ A.T + 0.1 * np.eye(15)


def _dense_transition(states, imu, dt):
    """F over the samples (module docstring of mekf), from the nominal states before each sample."""
    A, B = np.zeros((3, 3)), np.zeros((3, 3))
    for x, (_, accel) in zip(states, imu):
        R = _rotmat(x[6:10])
        A -= R @ _skew(accel - x[13:16]) * dt
        B += R * dt
    T = len(imu) * dt
    E = (_rotmat(states[0][6:10]).T @ _rotmat(states[-1][6:10])).T
    F = np.eye(15)
    F[0:3, 3:6] = T * np.eye(3)
    F[0:3, 6:9], F[0:3, 12:15] = 0.5 * T * A, -0.5 * T * B
    F[3:6, 6:9], F[3:6, 12:15] = A, -B
    F[6:9, 6:9], F[6:9, 9:12] = E, -T * np.eye(3)
    return F, T


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 31), st.booleans(), st.integers(1, 6))
def test_block_propagation_is_the_dense_product(seed, inverted, substeps):
    rng = np.random.default_rng(seed)
    x, P = _random_filter(rng, inverted)
    dt = 0.002
    imu = [(rng.normal(size=3), rng.normal(size=3) + [0, 0, G]) for _ in range(substeps)]
    noise = np.abs(rng.normal(size=4)) * 1e-3
    ws = mekf_workspace()
    states = [x.copy()]
    for gyro, accel in imu:
        mekf_propagate_state(x, gyro, accel, G, dt, ws)
        states.append(x.copy())
    F, T = _dense_transition(states, imu, dt)
    Q = np.diag(np.concatenate([np.zeros(3), np.repeat(noise[[1, 0, 2, 3]] * T, 3)]))
    expected = F @ P @ F.T + Q
    mekf_propagate_covariance(x, P, noise, ws)
    np.testing.assert_allclose(P, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(P, P.T)                   # exactly symmetric, not only to rounding


def _dense_update(P, h, r):
    s = h @ P @ h + r
    k = P @ h / s
    IKH = np.eye(15) - np.outer(k, h)
    return IKH @ P @ IKH.T + r * np.outer(k, k), k, s


def _reset(dtheta):
    G_ = np.eye(15)
    G_[6:9, 6:9] -= _skew(0.5 * dtheta)
    return G_


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 31), st.booleans(), st.floats(1e-6, 1.0))
def test_position_fix_is_three_joseph_updates_then_the_reset(seed, inverted, variance):
    rng = np.random.default_rng(seed)
    x, P = _random_filter(rng, inverted)
    z = x[0:3] + rng.normal(size=3)
    Pd, dx, nis = P.copy(), np.zeros(15), 0.0
    for i in range(3):
        h = np.eye(15)[i]
        innov = z[i] - x[i] - h @ dx
        Pd, k, s = _dense_update(Pd, h, variance)
        dx += k * innov
        nis += innov ** 2 / s
    expected = _reset(dx[6:9]) @ Pd @ _reset(dx[6:9]).T
    xk = x.copy()
    got = mekf_update_position(xk, P, z, variance, mekf_workspace())
    np.testing.assert_allclose(got, nis, rtol=1e-9)
    np.testing.assert_allclose(P, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    np.testing.assert_allclose(xk[0:6], x[0:6] + dx[0:6], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(xk[10:16], x[10:16] + dx[9:15], rtol=1e-12, atol=1e-12)
    dq, q = np.empty(4), np.empty(4)
    quat_exp(dx[6:9].copy(), dq)
    quat_multiply(x[6:10].copy(), dq, q)
    np.testing.assert_allclose(xk[6:10], q / np.linalg.norm(q), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 31), st.floats(1e-6, 1.0))
def test_heading_fix_is_one_joseph_update_then_the_reset(seed, variance):
    rng = np.random.default_rng(seed)
    x, P = _random_filter(rng, False)
    R = _rotmat(x[6:10])
    a, b = R[0, 1], R[1, 1]
    h = np.zeros(15)
    h[6], h[8] = (a * R[1, 2] - b * R[0, 2]) / (a * a + b * b), (b * R[0, 0] - a * R[1, 0]) / (a * a + b * b)
    z = yaw_zxy(R) + 0.1 * rng.normal()
    Pd, k, s = _dense_update(P, h, variance)
    innov = (z - yaw_zxy(R) + np.pi) % (2 * np.pi) - np.pi
    dx = k * innov
    expected = _reset(dx[6:9]) @ Pd @ _reset(dx[6:9]).T
    got = mekf_update_heading(x, P, z, variance, mekf_workspace())
    np.testing.assert_allclose(got, innov ** 2 / s, rtol=1e-9)
    np.testing.assert_allclose(P, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(P, P.T)


def test_paired_normals_are_independent_standard_normals():
    state = np.array([7], dtype=np.uint64)
    z = np.array([normal_pair(state) for _ in range(20000)])
    for column in z.T:
        assert scipy.stats.kstest(column, "norm").pvalue > 1e-3
    assert scipy.stats.kstest(z.ravel() ** 2, "chi2", args=(1,)).pvalue > 1e-3
    assert abs(scipy.stats.pearsonr(z[:, 0], z[:, 1])[0]) < 0.03
    assert abs(scipy.stats.pearsonr(z[:-1, 0], z[1:, 0])[0]) < 0.03          # consecutive pairs too
