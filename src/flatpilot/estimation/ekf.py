"""Extended Kalman filter localization of a unicycle robot, batched over N robots.

State ``[x, y, theta]`` (m, m, rad), covariance (3, 3). Prediction from wheel odometry
``u = [v, w]`` with the notes' Euler discretization (seed 002)::

    x' = x + v cos(theta) dt,   y' = y + v sin(theta) dt,   theta' = theta + w dt
    F = [[1, 0, -v sin(theta) dt], [0, 1, v cos(theta) dt], [0, 0, 1]]
    L = [[cos(theta) dt, 0], [sin(theta) dt, 0], [0, dt]],   Q = L diag(s_v^2 + slip^2 v^2, s_w^2) L^T

Updates: a position fix ``z = [x, y] + n`` (GPS), and range-bearing to known landmarks
``h = [r, atan2(dy, dx) - theta]``, ``H = [[-dx/r, -dy/r, 0], [dy/r^2, -dx/r^2, -1]]``, each in
Joseph form ``P = (I - K H) P (I - K H)^T + K R K^T`` (symmetric positive definite for any gain),
bearing residuals wrapped to ``(-pi, pi]``. Robots without a measurement at a step (``mask``
false) keep their state.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.ekf import UnicycleEKF
>>> from flatpilot.estimation.sensors import Odometry
>>> f = UnicycleEKF([0.0, 0.0, 0.0], np.diag([0.1, 0.1, 0.05]) ** 2, Odometry(), position_noise=0.5)
>>> f.predict([1.0, 0.0], 0.1)
>>> f.x.round(3).tolist()
[[0.1, 0.0, 0.0]]
>>> nis = f.update_position([[0.1, 0.0]])
>>> bool(f.P[0, 0, 0] < 0.1 ** 2)
True
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.estimation.sensors import Odometry, RangeBearing

__all__ = ["UnicycleEKF", "unicycle_motion", "motion_jacobians", "landmark_model", "position_model", "residual",
           "wrap"]


def wrap(a):
    """Angles wrapped to ``[-pi, pi)``.

    Parameters
    ----------
    a : array_like
        Angles (rad).
    """
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def unicycle_motion(x, u, dt):
    """Euler step of the unicycle: ``(N, 3)`` poses, ``(N, 2)`` inputs, step ``dt`` (s).

    Parameters
    ----------
    x : numpy.ndarray, shape (..., 3)
        Poses.
    u : numpy.ndarray, shape (..., 2)
        ``[v, w]`` (m/s, rad/s).
    dt : float
        Step (s).
    """
    th = x[..., 2]
    return np.stack([x[..., 0] + u[..., 0] * np.cos(th) * dt, x[..., 1] + u[..., 0] * np.sin(th) * dt,
                     th + u[..., 1] * dt], axis=-1)


def motion_jacobians(x, u, dt):
    """``F`` (N, 3, 3) and ``L`` (N, 3, 2) of :func:`unicycle_motion` (module docstring).

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 3)
        Poses.
    u : numpy.ndarray, shape (N, 2)
        Inputs.
    dt : float
        Step (s).
    """
    n = x.shape[0]
    c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
    F = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    F[:, 0, 2] = -u[:, 0] * s * dt
    F[:, 1, 2] = u[:, 0] * c * dt
    L = np.zeros((n, 3, 2))
    L[:, 0, 0], L[:, 1, 0], L[:, 2, 1] = c * dt, s * dt, dt
    return F, L


def landmark_model(x, landmark):
    """Predicted ``[range, bearing]`` (..., 2) and Jacobian (..., 2, 3) for one landmark (2,).

    Parameters
    ----------
    x : numpy.ndarray, shape (..., 3)
        Poses (e.g. (N, 3), or sigma points (N, 7, 3)).
    landmark : numpy.ndarray, shape (2,) or (N, 2)
        Landmark position (m).
    """
    d = landmark - x[..., :2]
    r2 = np.maximum(np.sum(d * d, axis=-1), 1e-12)
    r = np.sqrt(r2)
    h = np.stack([r, wrap(np.arctan2(d[..., 1], d[..., 0]) - x[..., 2])], axis=-1)
    H = np.zeros(x.shape[:-1] + (2, 3))
    H[..., 0, 0], H[..., 0, 1] = -d[..., 0] / r, -d[..., 1] / r
    H[..., 1, 0], H[..., 1, 1], H[..., 1, 2] = d[..., 1] / r2, -d[..., 0] / r2, -1.0
    return h, H


def position_model(x):
    """Predicted position fix ``[x, y]`` (..., 2) and its Jacobian (..., 2, 3).

    Parameters
    ----------
    x : numpy.ndarray, shape (..., 3)
        Poses.
    """
    return x[..., :2], np.broadcast_to(np.eye(2, 3), x.shape[:-1] + (2, 3))


def residual(a, b, angle_index=()):
    """``a - b`` with the components in ``angle_index`` wrapped.

    Parameters
    ----------
    a, b : numpy.ndarray, shape (..., m)
        Measurements (or states).
    angle_index : sequence of int
        Components that are angles (rad).
    """
    d = a - b
    for i in angle_index:
        d[..., i] = wrap(d[..., i])
    return d


class UnicycleEKF:
    """EKF localization of N unicycles at once (module docstring for the model).

    Parameters
    ----------
    x0 : array_like, shape (3,) or (N, 3)
        Initial estimates.
    P0 : array_like, shape (3, 3) or (N, 3, 3)
        Initial covariance (symmetric positive definite).
    odometry : Odometry
        Odometry noise the filter assumes.
    position_noise : float, optional
        Position-fix noise per axis (m) the filter assumes.
    landmarks : array_like, shape (L, 2), optional
        Known landmark positions (m).
    range_bearing : RangeBearing, optional
        Range-bearing noise the filter assumes (required with ``landmarks``).

    Attributes
    ----------
    x : numpy.ndarray, shape (N, 3)
    P : numpy.ndarray, shape (N, 3, 3)
    """

    robot = "unicycle"

    def __init__(self, x0, P0, odometry: Odometry, *, position_noise=None, landmarks=None,
                 range_bearing: RangeBearing | None = None):
        x0 = check_array("x0", x0)
        self.x = np.atleast_2d(x0).astype(float).copy()
        if self.x.ndim != 2 or self.x.shape[1] != 3:
            raise InvalidInput(f"x0: expected shape (3,) or (N, 3), got {x0.shape}")
        n = self.x.shape[0]
        P0 = check_array("P0", P0)
        if P0.shape not in ((3, 3), (n, 3, 3)):
            raise InvalidInput(f"P0: expected shape (3, 3) or ({n}, 3, 3), got {P0.shape}")
        self.P = np.broadcast_to(P0, (n, 3, 3)).copy()
        if np.any(np.linalg.eigvalsh(0.5 * (self.P + self.P.swapaxes(1, 2))) <= 0):
            raise InvalidInput("P0: must be symmetric positive definite")
        if not isinstance(odometry, Odometry):
            raise InvalidInput(f"odometry: expected an Odometry, got {type(odometry).__name__}")
        self.odometry = odometry
        self.position_noise = None if position_noise is None else check_positive("position_noise", position_noise)
        self.landmarks = None
        if landmarks is not None:
            lm = check_array("landmarks", landmarks)
            if lm.ndim != 2 or lm.shape[1] != 2:
                raise InvalidInput(f"landmarks: expected shape (L, 2), got {lm.shape}")
            if not isinstance(range_bearing, RangeBearing):
                raise InvalidInput("range_bearing: required (a RangeBearing) with landmarks")
            self.landmarks = lm
        self.range_bearing = range_bearing

    @property
    def n(self) -> int:
        """Number of robots."""
        return self.x.shape[0]

    def _inputs(self, u):
        u = check_array("u", u)
        u = np.broadcast_to(np.atleast_2d(u), (self.n, 2)) if u.shape in ((2,), (1, 2)) else u
        if u.shape != (self.n, 2):
            raise InvalidInput(f"u: expected shape (2,) or ({self.n}, 2), got {u.shape}")
        return u

    def process_noise(self, u, L):
        """``Q = L M L^T`` (N, 3, 3) for inputs ``u`` (N, 2) and input Jacobians ``L`` (N, 3, 2).

        Parameters
        ----------
        u : numpy.ndarray, shape (N, 2)
            Measured inputs.
        L : numpy.ndarray, shape (N, 3, 2)
            Input Jacobians.
        """
        o = self.odometry
        M = np.zeros((self.n, 2, 2))
        M[:, 0, 0] = o.v_noise ** 2 + (o.slip * u[:, 0]) ** 2
        M[:, 1, 1] = o.w_noise ** 2
        return L @ M @ L.swapaxes(1, 2)

    def predict(self, u, dt):
        """Propagate with measured odometry ``u`` (2,) or (N, 2) over ``dt`` (s).

        Parameters
        ----------
        u : array_like
            ``[v, w]`` (m/s, rad/s).
        dt : float
            Step (s).
        """
        self._propagate(self._inputs(u), check_positive("dt", dt))

    def _propagate(self, u, dt):
        """The prediction proper, for checked inputs ``u`` (N, 2) and step ``dt``."""
        F, L = motion_jacobians(self.x, u, dt)
        self.x = unicycle_motion(self.x, u, dt)
        self.x[:, 2] = wrap(self.x[:, 2])
        self.P = _symmetric(F @ self.P @ F.swapaxes(1, 2) + self.process_noise(u, L))

    def _fuse(self, model, z, R, angles, mask):
        """Joseph-form EKF update of the robots in ``mask`` with ``model(x) -> (h, H)``; returns the NIS.

        Parameters
        ----------
        model : callable
            :func:`position_model` or a :func:`landmark_model` of one landmark.
        z : numpy.ndarray, shape (N, m)
            Measurements.
        R : numpy.ndarray, shape (m, m)
            Their noise covariance.
        angles : tuple of int
            Components of ``z`` that are angles.
        mask : numpy.ndarray of bool, shape (N,)
            Robots with a measurement.
        """
        h, H = model(self.x)
        r = residual(z, h, angles)
        PHt = self.P @ H.swapaxes(1, 2)
        S = H @ PHt + R
        K = np.linalg.solve(S, PHt.swapaxes(1, 2)).swapaxes(1, 2)
        IKH = np.eye(3) - K @ H
        P_new = IKH @ self.P @ IKH.swapaxes(1, 2) + K @ R @ K.swapaxes(1, 2)
        return self._commit(K, r, S, P_new, mask)

    def _commit(self, K, r, S, P_new, mask):
        """Apply the gain ``K`` (N, 3, m) to the residuals ``r`` (N, m) and take ``P_new`` for the robots
        in ``mask``; returns the NIS ``r^T S^-1 r`` (0 where masked out)."""
        x_new = self.x + np.einsum("nij,nj->ni", K, r)
        x_new[:, 2] = wrap(x_new[:, 2])
        nis = np.einsum("ni,ni->n", r, np.linalg.solve(S, r[..., None])[..., 0])
        self.x = np.where(mask[:, None], x_new, self.x)
        self.P = np.where(mask[:, None, None], _symmetric(P_new), self.P)
        return np.where(mask, nis, 0.0)

    def update_position(self, z, mask=None):
        """Fuse position fixes ``z`` (N, 2) (m) for the robots in ``mask`` (N,); returns the NIS (N,).

        Parameters
        ----------
        z : array_like, shape (N, 2)
            Fixes.
        mask : array_like of bool, shape (N,), optional
            Which robots have a fix (default all).
        """
        if self.position_noise is None:
            raise InvalidInput("position_noise: the filter was built without position fixes")
        z = check_array("z", z).reshape(self.n, -1)[:, :2]
        mask = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool).reshape(self.n)
        return self._fuse(position_model, z, np.eye(2) * self.position_noise ** 2, (), mask)

    def update_landmarks(self, z, visible=None):
        """Fuse range-bearing measurements ``z`` (N, L, 2), one landmark after the other; returns the NIS (N,).

        Parameters
        ----------
        z : array_like, shape (N, L, 2)
            ``[range, bearing]`` to each landmark.
        visible : array_like of bool, shape (N, L), optional
            Which were measured (default all).
        """
        if self.landmarks is None:
            raise InvalidInput("landmarks: the filter was built without landmarks")
        L = len(self.landmarks)
        z = check_array("z", z).reshape(self.n, L, 2)
        visible = np.ones((self.n, L), bool) if visible is None else np.asarray(visible, bool).reshape(self.n, L)
        R = np.diag([self.range_bearing.range_noise ** 2, self.range_bearing.bearing_noise ** 2])
        nis = np.zeros(self.n)
        for j, landmark in enumerate(self.landmarks):
            nis += self._fuse(lambda x, lm=landmark: landmark_model(x, lm), z[:, j], R, (1,), visible[:, j])
        return nis


def _symmetric(P):
    return 0.5 * (P + P.swapaxes(-1, -2))
