"""A multiple-shooting quadrotor solution as a flatpilot :class:`~flatpilot.trajectory.Trajectory`.

Over shooting interval ``k`` the rotor thrusts ``U_k`` are held, so the flat outputs at both ends
of the interval follow from the node states and ``U_k`` in closed form (``F = sum f``,
``[M] = A f`` from the mixing matrix):

- ``a = R e3 F / m - g e3``, ``j = R (w x e3) F / m``,
  ``s = R (w x (w x e3) + w' x e3) F / m`` (``F`` constant over the interval),
- yaw ``psi = arg(R_11 - i R_01)`` (Z-X-Y Euler angles) and its first three derivatives from
  ``R' = R W``, ``R'' = R (W^2 + W')``, ``R''' = R (W^3 + 2 W W' + W' W + W'')`` (``W = hat(w)``),
  ``J w' = M - w x J w`` and ``J w'' = -w' x J w - w x J w'``.

Each interval becomes a degree-7 Hermite polynomial (the degree a Crazyflie takes) that matches
position, velocity, acceleration and jerk at its two ends (yaw likewise: the angle and three
derivatives). The acceleration jumps at the nodes where the held thrust jumps, as the physics
says; within an interval the polynomial is the ODE solution up to the Hermite remainder
``O(h^8)``. Snap at the nodes (:func:`node_flat_outputs` gives it) is what the polynomial's
fourth derivative approximates. The result
is an ordinary trajectory: it saves, exports, is checked by :func:`~flatpilot.trajectory.feasibility`
and is flown by any controller.
"""

from __future__ import annotations

from math import factorial

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.geometry import hat, quat_to_rotmat
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.reference import Trajectory
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["node_flat_outputs", "shooting_trajectory"]


def node_flat_outputs(states, inputs, params: QuadrotorParams):
    """Position derivatives (0..3) and yaw derivatives (0..2) at states under held rotor thrusts.

    Parameters
    ----------
    states : numpy.ndarray, shape (K, 13)
        Quadrotor states (:mod:`flatpilot.vehicles.layout`).
    inputs : numpy.ndarray, shape (K, 4)
        Rotor thrusts (N) held at those states.
    params : QuadrotorParams
        Mass, gravity, inertia, mixing.

    Returns
    -------
    position : numpy.ndarray, shape (K, 5, 3)
        ``p, v, a, j, s`` (m, m/s, m/s^2, m/s^3, m/s^4).
    yaw : numpy.ndarray, shape (K, 4)
        ``psi`` and its first three derivatives (rad, rad/s, rad/s^2, rad/s^3), ``psi`` wrapped
        to ``(-pi, pi]``.
    """
    X = np.asarray(states, dtype=float)
    f = np.asarray(inputs, dtype=float)
    if X.ndim != 2 or X.shape[1] != 13 or f.shape != (X.shape[0], 4):
        raise InvalidInput(f"states, inputs: expected shapes (K, 13) and (K, 4), got {X.shape} and {f.shape}")
    wrench = f @ np.asarray(params.mixing_matrix).T
    F, M = wrench[:, 0], wrench[:, 1:]
    R = quat_to_rotmat(X[:, 6:10] / np.linalg.norm(X[:, 6:10], axis=1, keepdims=True))
    w = X[:, 10:13]
    J = np.asarray(params.inertia)
    w_dot = np.linalg.solve(J, (M - np.cross(w, w @ J.T)).T).T
    e3 = np.array([0.0, 0.0, 1.0])
    acc = R[:, :, 2] * (F / params.mass)[:, None] - params.gravity * e3
    thrust_acc = (F / params.mass)[:, None]
    w_e3 = np.cross(w, e3)
    jerk = np.einsum("kij,kj->ki", R, w_e3) * thrust_acc
    snap = np.einsum("kij,kj->ki", R, np.cross(w, w_e3) + np.cross(w_dot, e3)) * thrust_acc
    w_ddot = np.linalg.solve(J, (-np.cross(w_dot, w @ J.T) - np.cross(w, w_dot @ J.T)).T).T
    W, W1, W2 = hat(w), hat(w_dot), hat(w_ddot)
    R_derivs = [R, R @ W, R @ (W @ W + W1), R @ (W @ W @ W + 2 * W @ W1 + W1 @ W + W2)]
    # psi = arg(z), z = R_11 - i R_01 (Z-X-Y heading); derivatives of arg from those of z
    z0, z1, z2, z3 = (Rk[:, 1, 1] - 1j * Rk[:, 0, 1] for Rk in R_derivs)
    r1, r2, r3 = z1 / z0, z2 / z0, z3 / z0
    yaw = np.column_stack([np.angle(z0), (r1).imag, (r2 - r1**2).imag, (r3 - 3 * r2 * r1 + 2 * r1**3).imag])
    position = np.stack([X[:, 0:3], X[:, 3:6], acc, jerk, snap], axis=1)
    return position, yaw


def _hermite_matrix(order: int) -> np.ndarray:
    """Inverse of the map from ascending coefficients on ``[0, 1]`` to end derivatives 0..order-1."""
    n = 2 * order
    H = np.zeros((n, n))
    for j in range(order):
        H[j, j] = factorial(j)
        for k in range(j, n):
            H[order + j, k] = factorial(k) / factorial(k - j)
    return np.linalg.inv(H)


def _hermite(durations, left, right):
    """Normalized-time coefficients (N, 2r, d) from end derivatives ``left``/``right`` (N, r, d) in time."""
    order = left.shape[1]
    scale = durations[:, None] ** np.arange(order)[None, :]
    ends = np.concatenate([left * scale[:, :, None], right * scale[:, :, None]], axis=1)
    return np.einsum("ij,njd->nid", _hermite_matrix(order), ends)


def shooting_trajectory(times, states, inputs, params: QuadrotorParams) -> Trajectory:
    """The flat trajectory of a multiple-shooting solution (piecewise Hermite, one piece an interval).

    Parameters
    ----------
    times : array_like, shape (K + 1,)
        Node times (s), increasing.
    states : array_like, shape (K + 1, 13)
        Node states.
    inputs : array_like, shape (K, 4)
        Rotor thrusts (N) held over each interval.
    params : QuadrotorParams
        The model the solution was computed for.

    Returns
    -------
    Trajectory
        Position and yaw over ``[times[0], times[-1]]``, declaring derivatives up to snap (exact
        within each interval; the acceleration jumps at the nodes with the held thrusts).
    """
    t = np.asarray(times, dtype=float)
    X = np.asarray(states, dtype=float)
    U = np.asarray(inputs, dtype=float)
    h = np.diff(t)
    if np.any(h <= 0) or X.shape[0] != t.size or U.shape[0] != h.size:
        raise InvalidInput("times, states, inputs: need increasing times with K + 1 states and K inputs")
    left_p, left_y = node_flat_outputs(X[:-1], U, params)
    right_p, right_y = node_flat_outputs(X[1:], U, params)
    yaw0 = np.unwrap(np.concatenate([left_y[:, 0], right_y[-1:, 0]]))
    left_y[:, 0] = yaw0[:-1]
    right_y[:, 0] = left_y[:, 0] + np.angle(np.exp(1j * (right_y[:, 0] - left_y[:, 0])))
    position = PiecewisePolynomial(h, _hermite(h, left_p[:, :4], right_p[:, :4]), t0=t[0])
    yaw = PiecewisePolynomial(h, _hermite(h, left_y[:, :, None], right_y[:, :, None]), t0=t[0])
    return Trajectory(position, yaw, derivatives=4)
