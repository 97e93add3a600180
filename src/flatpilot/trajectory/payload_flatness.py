"""Differential flatness of the quadrotor with a cable-suspended load: flat outputs ``(x_L, psi)``.

Sreenath, Lee & Kumar (CDC 2013), z up, taut cable (model: :mod:`flatpilot.vehicles.payload`).
From the load's equation ``m_L x_L'' = -T q - m_L g e3``::

    t = x_L'' + g e3,   T = m_L |t|,   q = -t / |t|              (needs x_L'')
    x_Q = x_L - L q                                             (x_Q^(k) needs x_L^(k+2))
    f b3 = m_Q (x_Q'' + g e3) + m_L (x_L'' + g e3)              (its 2nd derivative needs x_L^(6))

The thrust vector ``f b3`` and yaw give the attitude, body rates, angular acceleration, thrust and
moments exactly as for a lone quadrotor (:func:`flatpilot.trajectory.flatness.flat_state`, fed
``f b3 / m_Q`` in place of ``x'' + g e3``): the rates need ``x_L^(5)``, the moments ``x_L^(6)``.

Every derivative is exact: the unit vector ``u = p / |p|`` is differentiated to any order by
Leibniz's rule on ``p = n u`` and ``n^2 = p . p`` (:func:`unit_vector_derivatives`); nothing is
differenced.

Load reference layout, shape ``(24,)`` (``(K, 24)`` for K times)::

    [x_L, x_L', x_L'', ..., x_L^(6) (3 each, m ... m/s^6), psi, psi', psi'' (rad, rad/s, rad/s^2)]

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams
>>> from flatpilot.trajectory.payload_flatness import payload_flat_state
>>> p = PayloadParams(preset("hector"), load_mass=0.5, cable_length=1.0)
>>> ref = np.zeros((1, 24)); ref[0, 2] = 1.0
>>> s = payload_flat_state(ref, p)
>>> s.tension[0].round(4).tolist(), s.q.tolist(), s.quad_flat[0, :3].tolist()
([4.905], [[-0.0, -0.0, -1.0]], [0.0, 0.0, 2.0])
>>> bool(np.isclose(s.thrust[0], p.weight))
True
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array
from flatpilot.geometry import rotmat_to_quat
from flatpilot.trajectory.flatness import flat_state
from flatpilot.vehicles.layout import FLAT_DIM
from flatpilot.vehicles.payload import PAYLOAD_STATE_DIM, PayloadParams

__all__ = [
    "LOAD_REF_DIM", "LOAD_REF_YAW", "PayloadFlatState", "payload_flat_state", "unit_vector_derivatives",
    "load_reference", "LoadReference",
]

#: Length of a load reference row: x_L and 6 derivatives (21), then psi, psi', psi''.
LOAD_REF_DIM = 24
#: Index of psi in a load reference row.
LOAD_REF_YAW = 21


@dataclass(frozen=True, eq=False)
class PayloadFlatState:
    """The states and inputs of both bodies implied by load flat outputs, K samples.

    Attributes
    ----------
    ref : numpy.ndarray, shape (K, 24)
        The load reference the state was computed from.
    tension : numpy.ndarray, shape (5, K)
        Cable tension ``T`` (N) and its first four time derivatives.
    q_derivatives : numpy.ndarray, shape (5, K, 3)
        The cable direction ``q`` (quadrotor to load, unit) and its first four time derivatives.
    quad_flat : numpy.ndarray, shape (K, 18)
        The quadrotor's flat outputs (position through snap, yaw triple; ``vehicles.layout``).
    thrust_vector : numpy.ndarray, shape (3, K, 3)
        ``f b3`` (N, world) and its first two derivatives.
    R : numpy.ndarray, shape (K, 3, 3)
        Quadrotor attitude, body to world.
    thrust, thrust_dot : numpy.ndarray, shape (K,)
        Total thrust (N) and its rate (N/s).
    omega, omega_dot : numpy.ndarray, shape (K, 3)
        Body rates (rad/s) and angular acceleration (rad/s^2), body frame.
    moments : numpy.ndarray, shape (K, 3)
        Body moments (N m).
    rotor_thrusts : numpy.ndarray, shape (K, 4)
        Rotor thrusts (N) through the quadrotor's mixing, no limits applied.
    mass_length : float
        ``m_Q L`` (kg m) of the parameter set.
    """

    ref: np.ndarray
    tension: np.ndarray
    q_derivatives: np.ndarray
    quad_flat: np.ndarray
    thrust_vector: np.ndarray
    R: np.ndarray
    thrust: np.ndarray
    thrust_dot: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    moments: np.ndarray
    rotor_thrusts: np.ndarray
    mass_length: float

    @property
    def q(self) -> np.ndarray:
        """Cable direction (unit, quadrotor to load), shape (K, 3)."""
        return self.q_derivatives[0]

    @property
    def cable_angle(self) -> np.ndarray:
        """Angle of the cable from the downward vertical (rad), shape (K,)."""
        return np.arccos(np.clip(-self.q[:, 2], -1.0, 1.0))

    @property
    def tilt(self) -> np.ndarray:
        """Angle between the quadrotor's body z and world z (rad), shape (K,)."""
        return np.arccos(np.clip(self.R[:, 2, 2], -1.0, 1.0))

    def control_rows(self) -> np.ndarray:
        """Control reference rows (:data:`flatpilot.vehicles.payload.CONTROL_REF_DIM` layout), shape (K, 37).

        The last four columns are ``m_Q L s^(1)`` and ``m_Q L h^(2)`` for ``h = (q'.q') q``:
        ``h^(2) = s^(2) q + 2 s^(1) q^(1) + s q^(2)`` with ``s = q^(1).q^(1)``, ``s^(1) = 2 q^(1).q^(2)``, ``s^(2) = 2 (q^(2).q^(2) + q^(1).q^(3))``.
        """
        K = self.ref.shape[0]
        q0, q1, q2, q3 = self.q_derivatives[:4]
        s0 = np.sum(q1 * q1, axis=1)[:, None]
        s1 = 2 * np.sum(q1 * q2, axis=1)[:, None]
        s2 = 2 * (np.sum(q2 * q2, axis=1) + np.sum(q1 * q3, axis=1))[:, None]
        h2 = self.mass_length * (s2 * q0 + 2 * s1 * q1 + s0 * q2)
        return np.column_stack([self.ref[:, :15], self.ref[:, LOAD_REF_YAW:], self.quad_flat[:, :6],
                                self.thrust_vector.transpose(1, 0, 2).reshape(K, 9), self.mass_length * s1, h2])

    def states(self) -> np.ndarray:
        """Payload states ``[x_L, v_L, q, q', quat, W_B]`` (:mod:`flatpilot.vehicles.payload`), shape (K, 19)."""
        out = np.empty((self.ref.shape[0], PAYLOAD_STATE_DIM))
        out[:, 0:6] = self.ref[:, 0:6]
        out[:, 6:9], out[:, 9:12] = self.q_derivatives[0], self.q_derivatives[1]
        out[:, 12:16] = rotmat_to_quat(self.R)
        out[:, 16:19] = self.omega
        return out


def unit_vector_derivatives(p):
    """``u = p / |p|``, ``n = |p|`` and their derivatives to the order given, exactly.

    From ``p = n u`` (Leibniz: ``p^(k) = sum_j C(k, j) n^(j) u^(k-j)``) and ``n^2 = p . p``
    (``2 n n^(k) = s^(k) - sum_{j=1}^{k-1} C(k, j) n^(j) n^(k-j)`` with ``s^(k)`` the derivatives
    of ``p . p``), solved order by order.

    Parameters
    ----------
    p : numpy.ndarray, shape (D + 1, K, 3)
        ``p`` and its first ``D`` time derivatives, ``p`` nowhere zero.

    Returns
    -------
    u : numpy.ndarray, shape (D + 1, K, 3)
        The unit vector and its derivatives.
    n : numpy.ndarray, shape (D + 1, K)
        The norm and its derivatives.
    """
    D = p.shape[0] - 1
    n = np.empty(p.shape[:2])
    u = np.empty_like(p)
    n[0] = np.linalg.norm(p[0], axis=-1)
    u[0] = p[0] / n[0][:, None]
    for k in range(1, D + 1):
        s_k = sum(comb(k, j) * np.sum(p[j] * p[k - j], axis=-1) for j in range(k + 1))
        rest = sum((comb(k, j) * n[j] * n[k - j] for j in range(1, k)), np.zeros_like(n[0]))
        n[k] = (s_k - rest) / (2.0 * n[0])
        lower = sum(comb(k, j) * n[j][:, None] * u[k - j] for j in range(1, k + 1))
        u[k] = (p[k] - lower) / n[0][:, None]
    return u, n


def payload_flat_state(ref, params: PayloadParams) -> PayloadFlatState:
    """Tension, cable direction, quadrotor position, attitude, rates, thrust and moments from ``(x_L, psi)``.

    Parameters
    ----------
    ref : array_like, shape (K, 24)
        Load reference (module layout): ``x_L`` and derivatives 1..6, yaw and two derivatives.
    params : PayloadParams

    Returns
    -------
    PayloadFlatState

    Raises
    ------
    InfeasibleProblem
        Where the load would be in free fall or faster (``x_L'' + g e3 = 0``: no tension, the
        cable direction is undefined), or the thrust vanishes or points along the heading.
    """
    r = check_array("ref", ref, shape=(None, LOAD_REF_DIM))
    if not isinstance(params, PayloadParams):
        raise InvalidInput(f"params: expected PayloadParams, got {type(params).__name__}")
    quad, mL, L = params.quad, params.load_mass, params.cable_length
    g = quad.gravity
    K = r.shape[0]
    X = r[:, :21].reshape(K, 7, 3).transpose(1, 0, 2)  # (7, K, 3): x_L^(0..6)
    t = X[2:].copy()                                    # t = x_L'' + g e3 and derivatives 1..4
    t[0, :, 2] += g
    tn = np.linalg.norm(t[0], axis=-1)
    bad = tn <= 1e-9 * g
    if np.any(bad):
        raise InfeasibleProblem(f"load reference: no cable tension (load in free fall) at sample {int(np.argmax(bad))}")
    u, n = unit_vector_derivatives(t)
    q = -u
    tension = mL * n
    XQ = X[:5] - L * q                                  # x_Q and derivatives 1..4
    Fv = quad.mass * XQ[2:5] + mL * t[0:3]              # f b3 = m_Q (x_Q'' + g e3) + m_L t, derivatives 0..2
    Fv[0, :, 2] += quad.mass * g
    virt = np.zeros((K, FLAT_DIM))
    virt[:, 0:3], virt[:, 3:6] = XQ[0], XQ[1]
    virt[:, 6:9] = Fv[0] / quad.mass
    virt[:, 8] -= g
    virt[:, 9:12], virt[:, 12:15] = Fv[1] / quad.mass, Fv[2] / quad.mass
    virt[:, 15:18] = r[:, LOAD_REF_YAW:]
    fs = flat_state(virt, quad)
    quad_flat = np.column_stack([XQ[0], XQ[1], XQ[2], XQ[3], XQ[4], r[:, LOAD_REF_YAW:]])
    return PayloadFlatState(r, tension, q, quad_flat, Fv, fs.R, fs.thrust, fs.thrust_dot, fs.omega,
                            fs.omega_dot, fs.moments, fs.rotor_thrusts, quad.mass * L)


@dataclass(frozen=True, eq=False)
class LoadReference:
    """A load trajectory: a polynomial ``x_L(t)`` (C^6 at least) and a constant yaw.

    Parameters
    ----------
    position : PiecewisePolynomial
        ``x_L(t)`` (m), 3 outputs, continuous through its 6th derivative.
    yaw : float, optional
        Heading of the quadrotor (rad), constant. Default 0.
    """

    position: object
    yaw: float = 0.0

    @property
    def duration(self) -> float:
        """Length of the reference (s)."""
        return self.position.duration

    @property
    def t0(self) -> float:
        """Start time (s)."""
        return float(self.position.breakpoints[0])

    def load_outputs(self, t) -> np.ndarray:
        """Load reference rows (module layout) at times ``t`` (s), shape (K, 24); clipped to the ends."""
        t = np.atleast_1d(check_array("t", t))
        d = self.position.derivatives_at(t, 7)             # (7, K, 3)
        out = np.zeros((t.size, LOAD_REF_DIM))
        out[:, :21] = d.transpose(1, 0, 2).reshape(t.size, 21)
        out[:, LOAD_REF_YAW] = self.yaw
        return out


def load_reference(waypoints, durations, *, yaw: float = 0.0, order: int = 7) -> LoadReference:
    """A rest-to-rest minimum-derivative load trajectory through waypoints.

    Parameters
    ----------
    waypoints : array_like, shape (M, 3)
        Load positions (m) at the knots.
    durations : array_like, shape (M - 1,)
        Segment durations (s).
    yaw : float, optional
        Constant heading (rad).
    order : int, optional
        Derivative minimized (default 7: degree 13, derivatives 1..6 zero at both ends, so the
        pair starts and ends hanging still with continuous moments; interior knots C^12).
        At least 4 (C^6, what the flatness map needs).

    Returns
    -------
    LoadReference
    """
    from flatpilot.trajectory.spline import min_derivative

    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 4:
        raise InvalidInput(f"order: expected an integer >= 4 (C^6 trajectory), got {order!r}")
    pp = min_derivative(check_array("waypoints", waypoints, shape=(None, 3)), durations, order=int(order))
    return LoadReference(pp, float(yaw))
