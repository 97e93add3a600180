"""Compiled quaternion and SO(3) helpers for the estimation kernels (scalar-last ``[x, y, z, w]``).

``R(q)`` maps body to world; ``q (x) Exp(d)`` perturbs the attitude in the body frame
(``R(q (x) Exp(d)) = R(q) Exp(d)``), the local convention of the error-state filters
(Sola 2017, eq. 101 with the right perturbation).

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation._so3 import quat_exp, quat_log
>>> q = np.empty(4); quat_exp(np.array([0.1, -0.2, 0.3]), q)
>>> d = np.empty(3); quat_log(q, d); [round(float(x), 12) for x in d]
[0.1, -0.2, 0.3]
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.kernels import LOOP_KERNEL

__all__ = ["quat_exp", "quat_log", "quat_multiply", "quat_rotmat", "yaw_zxy"]


@nb.njit(**LOOP_KERNEL)
def quat_exp(d, out):
    """Unit quaternion of the rotation vector ``d`` (3,) (rad) into ``out`` (4,)."""
    angle = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    half = 0.5 * angle
    s = np.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    out[0], out[1], out[2], out[3] = s * d[0], s * d[1], s * d[2], np.cos(half)


@nb.njit(**LOOP_KERNEL)
def quat_log(q, out):
    """Rotation vector (3,) of the unit quaternion ``q`` (4,), angle in ``[0, pi]``, into ``out``."""
    sign = 1.0 if q[3] >= 0.0 else -1.0
    vn = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    angle = 2.0 * np.arctan2(vn, sign * q[3])
    s = sign * angle / vn if vn > 1e-12 else sign * 2.0 / max(abs(q[3]), 1e-300)
    out[0], out[1], out[2] = s * q[0], s * q[1], s * q[2]


@nb.njit(**LOOP_KERNEL)
def quat_multiply(a, b, out):
    """Hamilton product ``a (x) b`` of scalar-last quaternions into ``out`` (may not alias a or b)."""
    out[0] = a[3] * b[0] + b[3] * a[0] + a[1] * b[2] - a[2] * b[1]
    out[1] = a[3] * b[1] + b[3] * a[1] + a[2] * b[0] - a[0] * b[2]
    out[2] = a[3] * b[2] + b[3] * a[2] + a[0] * b[1] - a[1] * b[0]
    out[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]


@nb.njit(**LOOP_KERNEL)
def quat_rotmat(q, R):
    """Body-to-world rotation matrix of the unit quaternion ``q`` into ``R`` (3, 3)."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - z * w)
    R[0, 2] = 2.0 * (x * z + y * w)
    R[1, 0] = 2.0 * (x * y + z * w)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - x * w)
    R[2, 0] = 2.0 * (x * z - y * w)
    R[2, 1] = 2.0 * (y * z + x * w)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@nb.njit(**LOOP_KERNEL)
def yaw_zxy(R):
    """Yaw ``psi`` (rad) of ``R = Rz(psi) Rx(phi) Ry(theta)``: ``atan2(-R01, R11)``."""
    return np.arctan2(-R[0, 1], R[1, 1])


@nb.njit(**LOOP_KERNEL)
def normalize4(q):
    """Scale ``q`` (4,) to unit norm in place."""
    s = 1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] *= s
