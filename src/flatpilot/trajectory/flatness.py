"""Differential flatness of the quadrotor: flat outputs (x, y, z, psi) to attitude, rates, wrench.

Mellinger & Kumar (2011), z up, exact forms (``docs/develop.md`` conventions)::

    t = p'' + g e3,   f = m |t|,   z_B = t / |t|
    x_C = [cos psi, sin psi, 0],   y_B = (z_B x x_C) / |z_B x x_C|,   x_B = y_B x z_B
    R = [x_B  y_B  z_B],   hat(w) = R' R_dot,   hat(w_dot) = R' R_ddot - hat(w)^2
    M = J w_dot + w x J w,   rotor thrusts = mixing^-1 [f, M]

``R_dot`` and ``R_ddot`` come from differentiating the unit vectors exactly (jerk and snap of the
position, psi' and psi''), so the yaw rate is exact: the often copied ``r = psi' z_W . z_B`` is
not. Everything is vectorized over a leading axis of K samples.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.trajectory.flatness import flat_state
>>> p = preset("hector")
>>> hover = np.zeros((1, 18)); hover[0, 2] = 1.0
>>> fs = flat_state(hover, p)
>>> bool(np.isclose(fs.thrust[0], p.weight)), fs.rotor_thrusts.round(6).tolist()
(True, [[3.622343, 3.622343, 3.622343, 3.622343]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array
from flatpilot.geometry import rotmat_to_quat, vee, hat
from flatpilot.vehicles.layout import FLAT_ACC, FLAT_DIM, FLAT_JERK, FLAT_POS, FLAT_SNAP, FLAT_VEL
from flatpilot.vehicles.mixing import wrench_to_rotor_thrusts
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["FlatState", "flat_state", "unit_derivatives"]


@dataclass(frozen=True, eq=False)
class FlatState:
    """The vehicle state and inputs implied by flat outputs, K samples.

    Attributes
    ----------
    flat : numpy.ndarray, shape (K, 18)
        The flat outputs the state was computed from.
    R : numpy.ndarray, shape (K, 3, 3)
        Attitude, body to world.
    thrust, thrust_dot : numpy.ndarray, shape (K,)
        Total thrust (N) and its rate (N/s).
    omega, omega_dot : numpy.ndarray, shape (K, 3)
        Body rates (rad/s) and body angular accelerations (rad/s^2), body frame.
    moments : numpy.ndarray, shape (K, 3)
        Body moments (N m).
    rotor_thrusts : numpy.ndarray, shape (K, 4)
        Rotor thrusts (N) for the parameter set's mixing (no limits applied).
    """

    flat: np.ndarray
    R: np.ndarray
    thrust: np.ndarray
    thrust_dot: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    moments: np.ndarray
    rotor_thrusts: np.ndarray

    @property
    def wrench(self) -> np.ndarray:
        """``[F, Mx, My, Mz]`` (N, N m), shape (K, 4)."""
        return np.column_stack([self.thrust, self.moments])

    @property
    def tilt(self) -> np.ndarray:
        """Angle between body z and world z (rad), shape (K,)."""
        return np.arccos(np.clip(self.R[:, 2, 2], -1.0, 1.0))

    def states(self) -> np.ndarray:
        """Quadrotor states ``[p, v, q_xyzw, w_B]``, shape (K, 13) (:mod:`flatpilot.vehicles.layout`)."""
        return np.column_stack([self.flat[:, FLAT_POS], self.flat[:, FLAT_VEL], rotmat_to_quat(self.R), self.omega])


def unit_derivatives(q, q1, q2):
    """``u = q / |q|`` and its first two time derivatives from those of ``q``; each (K, 3).

    ``u' = q'/|q| - q (q.q')/|q|^3``,
    ``u'' = q''/|q| - 2 q' (q.q')/|q|^3 - q (q'.q' + q.q'')/|q|^3 + 3 q (q.q')^2/|q|^5``.

    Parameters
    ----------
    q : ndarray, shape (K, 3)
        The vector, nonzero.
    q1 : ndarray, shape (K, 3)
        Its first time derivative.
    q2 : ndarray, shape (K, 3)
        Its second time derivative.
    """
    nq = np.linalg.norm(q, axis=-1, keepdims=True)
    a = np.sum(q * q1, axis=-1, keepdims=True)
    b = np.sum(q1 * q1, axis=-1, keepdims=True) + np.sum(q * q2, axis=-1, keepdims=True)
    u = q / nq
    u1 = q1 / nq - q * a / nq**3
    u2 = q2 / nq - 2 * q1 * a / nq**3 - q * b / nq**3 + 3 * q * a**2 / nq**5
    return u, u1, u2


def flat_state(flat, params: QuadrotorParams) -> FlatState:
    """Attitude, thrust, body rates and accelerations, moments and rotor thrusts from flat outputs.

    Parameters
    ----------
    flat : array_like, shape (K, 18)
        Flat outputs (layout :mod:`flatpilot.vehicles.layout`): position through snap (m ... m/s^4),
        yaw, yaw rate, yaw acceleration (rad, rad/s, rad/s^2).
    params : QuadrotorParams
        Mass, gravity, inertia and mixing.

    Returns
    -------
    FlatState

    Raises
    ------
    InfeasibleProblem
        Where the required thrust vanishes (free fall) or points along the heading direction
        ``x_C`` (yaw undefined).
    """
    F = check_array("flat", flat, shape=(None, FLAT_DIM))
    if not isinstance(params, QuadrotorParams):
        raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
    g = params.gravity
    t = F[:, FLAT_ACC] + np.array([0.0, 0.0, g])
    _require(np.linalg.norm(t, axis=1) > 1e-9 * g, "thrust vanishes (free fall)")
    zb, zb1, zb2 = unit_derivatives(t, F[:, FLAT_JERK], F[:, FLAT_SNAP])
    psi, psi1, psi2 = F[:, 15], F[:, 16], F[:, 17]
    c, s, z = np.cos(psi), np.sin(psi), np.zeros_like(psi)
    xc = np.column_stack([c, s, z])
    yc = np.column_stack([-s, c, z])
    xc1 = psi1[:, None] * yc
    xc2 = psi2[:, None] * yc - (psi1**2)[:, None] * xc
    v = np.cross(zb, xc)
    _require(np.linalg.norm(v, axis=1) > 1e-9, "thrust along the heading direction (yaw undefined)")
    v1 = np.cross(zb1, xc) + np.cross(zb, xc1)
    v2 = np.cross(zb2, xc) + 2 * np.cross(zb1, xc1) + np.cross(zb, xc2)
    yb, yb1, yb2 = unit_derivatives(v, v1, v2)
    xb = np.cross(yb, zb)
    xb1 = np.cross(yb1, zb) + np.cross(yb, zb1)
    xb2 = np.cross(yb2, zb) + 2 * np.cross(yb1, zb1) + np.cross(yb, zb2)
    R, R1, R2 = (np.stack(cols, axis=-1) for cols in ((xb, yb, zb), (xb1, yb1, zb1), (xb2, yb2, zb2)))
    Rt = np.swapaxes(R, 1, 2)
    w = vee(Rt @ R1)
    W = hat(w)
    w1 = vee(Rt @ R2 - W @ W)
    m = params.mass
    f = m * np.linalg.norm(t, axis=1)
    f1 = m * np.sum(zb * F[:, FLAT_JERK], axis=1)
    J = params.inertia
    M = w1 @ J.T + np.cross(w, w @ J.T)
    rotors = wrench_to_rotor_thrusts(np.column_stack([f, M]), params)
    return FlatState(F, R, f, f1, w, w1, M, rotors)


def _require(ok, what):
    if not np.all(ok):
        raise InfeasibleProblem(f"flat outputs: {what} at sample {int(np.argmin(ok))}")
