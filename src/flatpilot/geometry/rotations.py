"""Rotations: hat/vee, quaternions (scalar-last), Z-X-Y Euler angles, Euler-rate maps, SO(3) errors.

Conventions
-----------
- ``R`` maps body-frame vectors to the world frame (``v_W = R @ v_B``).
- Quaternions are scalar-last ``[x, y, z, w]``, as :class:`scipy.spatial.transform.Rotation`.
- Z-X-Y Euler angles (roll ``phi``, pitch ``theta``, yaw ``psi``) of the source documents:
  ``R = Rz(psi) @ Rx(phi) @ Ry(theta)``.
- Every function accepts a leading batch axis: ``(..., 3)`` vectors, ``(..., 3, 3)`` matrices.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from flatpilot.errors import InvalidInput, check_array

__all__ = [
    "hat",
    "vee",
    "quat_to_rotmat",
    "rotmat_to_quat",
    "euler_zxy_to_rotmat",
    "rotmat_to_euler_zxy",
    "euler_rates_to_body_rates",
    "body_rates_to_euler_rates",
    "attitude_error",
    "attitude_error_function",
]


def hat(w) -> np.ndarray:
    """Skew-symmetric matrix of ``w``: ``hat(w) @ v == cross(w, v)``.

    Parameters
    ----------
    w : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
    """
    w = np.asarray(w, dtype=float)
    if w.shape[-1:] != (3,):
        raise InvalidInput(f"w: expected shape (..., 3), got {w.shape}")
    out = np.zeros(w.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def vee(S) -> np.ndarray:
    """Inverse of :func:`hat` (of the skew-symmetric part): ``vee(hat(w)) == w``.

    Parameters
    ----------
    S : array_like, shape (..., 3, 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    S = np.asarray(S, dtype=float)
    if S.shape[-2:] != (3, 3):
        raise InvalidInput(f"S: expected shape (..., 3, 3), got {S.shape}")
    return 0.5 * np.stack(
        [S[..., 2, 1] - S[..., 1, 2], S[..., 0, 2] - S[..., 2, 0], S[..., 1, 0] - S[..., 0, 1]], axis=-1
    )


def quat_to_rotmat(q) -> np.ndarray:
    """Rotation matrix (body to world) from scalar-last quaternions ``(..., 4)``; normalizes ``q``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[x, y, z, w]``, not necessarily unit.
    """
    q = check_array("q", q)
    if q.shape[-1:] != (4,):
        raise InvalidInput(f"q: expected shape (..., 4), got {q.shape}")
    flat = q.reshape(-1, 4)
    if np.any(np.linalg.norm(flat, axis=1) < 1e-12):
        raise InvalidInput("q: zero quaternion")
    return Rotation.from_quat(flat).as_matrix().reshape(q.shape[:-1] + (3, 3))


def rotmat_to_quat(R) -> np.ndarray:
    """Scalar-last quaternion ``(..., 4)`` with ``w >= 0`` from rotation matrices ``(..., 3, 3)``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.
    """
    R = check_array("R", R)
    if R.shape[-2:] != (3, 3):
        raise InvalidInput(f"R: expected shape (..., 3, 3), got {R.shape}")
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    return q.reshape(R.shape[:-2] + (4,))


def euler_zxy_to_rotmat(phi, theta, psi) -> np.ndarray:
    """``R = Rz(psi) Rx(phi) Ry(theta)`` (seed 001 eq. 1); angles in rad, broadcastable.

    Parameters
    ----------
    phi : array_like
        Roll about x (rad).
    theta : array_like
        Pitch about y (rad).
    psi : array_like
        Yaw about z (rad).

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi, theta, psi)))
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    R = np.empty(phi.shape + (3, 3))
    R[..., 0, 0] = cp * ct - sf * sp * st
    R[..., 0, 1] = -cf * sp
    R[..., 0, 2] = cp * st + ct * sf * sp
    R[..., 1, 0] = ct * sp + cp * sf * st
    R[..., 1, 1] = cf * cp
    R[..., 1, 2] = sp * st - ct * sf * cp
    R[..., 2, 0] = -cf * st
    R[..., 2, 1] = sf
    R[..., 2, 2] = cf * ct
    return R


def rotmat_to_euler_zxy(R):
    """Z-X-Y Euler angles ``(phi, theta, psi)`` of ``R``, with ``phi`` in [-pi/2, pi/2].

    At gimbal lock (``|phi| = pi/2``, ``R[2, 1] = +-1``) only ``psi +- theta`` is defined;
    ``theta`` is set to 0 and the whole rotation about the vertical goes into ``psi``, so
    :func:`euler_zxy_to_rotmat` of the result still reproduces ``R``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    tuple of numpy.ndarray, each of shape ``R.shape[:-2]``
    """
    R = check_array("R", R)
    if R.shape[-2:] != (3, 3):
        raise InvalidInput(f"R: expected shape (..., 3, 3), got {R.shape}")
    s_phi = np.clip(R[..., 2, 1], -1.0, 1.0)
    phi = np.arcsin(s_phi)
    c_phi = np.hypot(R[..., 2, 0], R[..., 2, 2])
    regular = c_phi > 1e-9
    theta = np.where(regular, np.arctan2(-R[..., 2, 0], R[..., 2, 2]), 0.0)
    psi = np.where(regular, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    return phi, theta, psi


def _rate_matrix(phi, theta):
    phi, theta = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(theta, dtype=float))
    T = np.zeros(phi.shape + (3, 3))
    T[..., 0, 0] = np.cos(theta)
    T[..., 0, 2] = -np.cos(phi) * np.sin(theta)
    T[..., 1, 1] = 1.0
    T[..., 1, 2] = np.sin(phi)
    T[..., 2, 0] = np.sin(theta)
    T[..., 2, 2] = np.cos(phi) * np.cos(theta)
    return T


def euler_rates_to_body_rates(phi, theta, euler_rates) -> np.ndarray:
    """Body rates ``[p, q, r]`` from Z-X-Y Euler rates ``[phi', theta', psi']`` (seed 001 eq. 8).

    Parameters
    ----------
    phi, theta : array_like
        Roll and pitch (rad).
    euler_rates : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3), rad/s in the body frame.
    """
    T = _rate_matrix(phi, theta)
    return np.einsum("...ij,...j->...i", T, np.asarray(euler_rates, dtype=float))


def body_rates_to_euler_rates(phi, theta, body_rates) -> np.ndarray:
    """Inverse of :func:`euler_rates_to_body_rates`; singular where ``cos(phi) = 0``.

    Parameters
    ----------
    phi : array_like
        Roll (rad).
    theta : array_like
        Pitch (rad).
    body_rates : array_like, shape (..., 3)
        Body angular velocity ``[p, q, r]`` (rad/s).

    Raises
    ------
    InvalidInput
        At the gimbal-lock singularity ``|cos(phi)| < 1e-9``, where Euler rates are undefined.
    """
    if np.any(np.abs(np.cos(np.asarray(phi, dtype=float))) < 1e-9):
        raise InvalidInput("phi: Euler rates are undefined at |phi| = pi/2 (gimbal lock)")
    T = _rate_matrix(phi, theta)
    return np.linalg.solve(T, np.asarray(body_rates, dtype=float)[..., None])[..., 0]


def attitude_error_function(R, R_d) -> np.ndarray:
    """``Psi(R, R_d) = 1/2 tr(I - R_d^T R)`` in [0, 2]: 0 at ``R = R_d``, 2 at 180 degrees.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Attitude.
    R_d : array_like, shape (..., 3, 3)
        Desired attitude.
    """
    R, R_d = np.asarray(R, dtype=float), np.asarray(R_d, dtype=float)
    return 0.5 * (3.0 - np.einsum("...ji,...ji->...", R_d, R))


def attitude_error(R, R_d) -> np.ndarray:
    """``e_R = 1/2 vee(R_d^T R - R^T R_d)``, the SO(3) error of Lee et al. (2010), shape (..., 3).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Attitude.
    R_d : array_like, shape (..., 3, 3)
        Desired attitude.
    """
    R, R_d = np.asarray(R, dtype=float), np.asarray(R_d, dtype=float)
    E = np.swapaxes(R_d, -1, -2) @ R
    return 0.5 * vee(E - np.swapaxes(E, -1, -2))
