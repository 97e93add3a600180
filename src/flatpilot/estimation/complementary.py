"""Complementary filter for the quadrotor: Mahony's explicit attitude filter aided by position fixes.

Mahony, Hamel, Pflimlin, "Nonlinear complementary filters on the special orthogonal group",
IEEE TAC 53(5), 2008, eq. 32 (explicit complementary filter with bias)::

    R_hat' = R_hat [w_y - b_hat + k_R w_mes]x,   b_hat' = -k_b w_mes,   w_mes = v x v_hat

with ``v`` a direction measured in the body frame and ``v_hat`` the same direction predicted from
``R_hat``. On a quadrotor the accelerometer measures the specific force, mostly thrust, not
gravity, so the reference direction is the estimated world specific force: the translational part
integrates ``a = R_hat accel - g e3`` and corrects with the position fixes
(``p += k_p T e``, ``v += k_v T e`` with ``e = z - p_hat`` every fix period ``T``), and its
acceleration correction ``c = k_v e`` tells where the specific force really points:
``v = accel / |accel|``, ``v_hat = R_hat^T (R_hat accel + c) / |R_hat accel + c|``. A heading fix
rotates the estimate about world z by ``k_R T wrap(psi_m - psi_hat)``.

State (16,) in the MEKF layout ``[p, v, q_xyzw, b_g, 0 (3)]`` (no accelerometer-bias estimate),
plus ``aux`` (3,): the last acceleration correction ``c`` (m/s^2, world). Gains
``(k_p, k_v, k_R, k_b)`` in 1/s, 1/s^2, 1/s, 1/s^2.

Kernel signatures:

- ``complementary_step(x (16,), aux (3,), gyro (3,), accel (3,), gravity, dt, gains (4,), ws)``
- ``complementary_fix(x (16,), aux (3,), z (3,), gains (4,), period)``
- ``complementary_heading(x (16,), psi, gains (4,), period, ws)``

``ws`` is scratch memory of shape (2, >= 6, >= 4), e.g.
:func:`flatpilot.estimation.mekf.mekf_workspace`.

Examples
--------
A level vehicle at rest whose estimate starts 0.3 rad off in roll comes back to within 0.02 rad
(the rest decays with the slower gyro-bias loop):

>>> import numpy as np
>>> from flatpilot.estimation.complementary import complementary_fix, complementary_step
>>> x = np.zeros(16); x[6], x[9] = np.sin(0.15), np.cos(0.15)
>>> aux, gains, ws = np.zeros(3), np.array([8.0, 16.0, 2.0, 0.1]), np.zeros((2, 6, 4))
>>> for _ in range(2000):
...     complementary_step(x, aux, np.zeros(3), np.array([0.0, 0.0, 9.81]), 9.81, 0.005, gains, ws)
...     complementary_fix(x, aux, np.zeros(3), gains, 0.005)
>>> bool(abs(x[6]) < 0.01)
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.estimation._so3 import normalize4, quat_exp, quat_multiply, quat_rotmat, yaw_zxy
from flatpilot.kernels import LOOP_KERNEL

__all__ = ["complementary_step", "complementary_fix", "complementary_heading"]


@nb.njit(**LOOP_KERNEL)
def complementary_step(x, aux, gyro, accel, gravity, dt, gains, ws):
    """Propagate over ``dt`` (s) with one IMU sample, correcting the attitude (in place)."""
    R = ws[0, 0:3, 0:3]
    quat_rotmat(x[6:10], R)
    fw = ws[1, 0, 0:3]
    for i in range(3):
        fw[i] = R[i, 0] * accel[0] + R[i, 1] * accel[1] + R[i, 2] * accel[2]
    # reference direction in the body frame and the measured one
    t = ws[1, 1, 0:3]
    for i in range(3):
        t[i] = R[0, i] * (fw[0] + aux[0]) + R[1, i] * (fw[1] + aux[1]) + R[2, i] * (fw[2] + aux[2])
    nt = np.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2)
    na = np.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
    w = ws[1, 2, 0:3]
    w[0] = w[1] = w[2] = 0.0
    if nt > 1e-6 and na > 1e-6:
        s = 1.0 / (nt * na)
        w[0] = (accel[1] * t[2] - accel[2] * t[1]) * s
        w[1] = (accel[2] * t[0] - accel[0] * t[2]) * s
        w[2] = (accel[0] * t[1] - accel[1] * t[0]) * s
    for i in range(3):
        a = fw[i] - (gravity if i == 2 else 0.0)
        x[i] += x[3 + i] * dt + 0.5 * a * dt * dt
        x[3 + i] += a * dt
    d = ws[1, 3, 0:3]
    for i in range(3):
        d[i] = (gyro[i] - x[10 + i] + gains[2] * w[i]) * dt
        x[10 + i] -= gains[3] * w[i] * dt
    _rotate_body(x, d, ws)


@nb.njit(**LOOP_KERNEL)
def complementary_fix(x, aux, z, gains, period):
    """Correct position and velocity with a position fix ``z`` (3,) arriving every ``period`` s."""
    for i in range(3):
        e = z[i] - x[i]
        x[i] += gains[0] * period * e
        x[3 + i] += gains[1] * period * e
        aux[i] = gains[1] * e


@nb.njit(**LOOP_KERNEL)
def complementary_heading(x, psi, gains, period, ws):
    """Rotate the estimate about world z toward the heading fix ``psi`` (rad) arriving every ``period`` s."""
    R = ws[0, 0:3, 0:3]
    quat_rotmat(x[6:10], R)
    e = psi - yaw_zxy(R)
    e = (e + np.pi) % (2.0 * np.pi) - np.pi
    k = min(gains[2] * period, 1.0) * e
    d = ws[1, 3, 0:3]
    for i in range(3):
        d[i] = R[2, i] * k  # world z in the body frame
    _rotate_body(x, d, ws)


@nb.njit(**LOOP_KERNEL)
def _rotate_body(x, d, ws):
    dq = ws[1, 4, 0:4]
    qn = ws[1, 5, 0:4]
    quat_exp(d, dq)
    quat_multiply(x[6:10], dq, qn)
    normalize4(qn)
    for i in range(4):
        x[6 + i] = qn[i]
