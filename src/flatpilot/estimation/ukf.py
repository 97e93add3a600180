"""Unscented Kalman filter localization of a unicycle robot, batched over N robots.

Same models, sensors and interface as :class:`flatpilot.estimation.ekf.UnicycleEKF`, with the
Jacobians replaced by the unscented transform (van der Merwe scaled sigma points,
``alpha = 1, beta = 2, kappa = 0``: seven points, mean weight 0, the others 1/6, no negative
weights). Sigma points are drawn afresh from the current covariance before every step and every
update (so the additive process noise is seen by the update). The heading of the sigma points is
not wrapped (their deviations from the mean stay exactly ``+- sqrt(3) L e_i``, which keeps the
joint covariance, and so the updated ``P``, positive semi-definite); bearings use weighted
circular means and wrapped residuals. The covariance update ``P - K S K^T`` is computed in
Joseph form through the statistical linearization ``H = C^T P^-1`` (``C`` the state-measurement
cross covariance): ``(I - K H) P (I - K H)^T + K (S - H P H^T) K^T``, the same matrix in exact
arithmetic and positive definite in floating point (``S - H P H^T = R +`` a Schur complement of
the sigma points' joint covariance). A covariance that still lost positive definiteness raises
at the next draw instead of producing NaN.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.ukf import UnicycleUKF
>>> from flatpilot.estimation.sensors import Odometry
>>> f = UnicycleUKF([0.0, 0.0, 0.0], np.diag([0.1, 0.1, 0.05]) ** 2, Odometry(), position_noise=0.5)
>>> f.predict([1.0, 0.0], 0.1)
>>> bool(np.allclose(f.x, [[0.1, 0.0, 0.0]], atol=1e-3))
True
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.estimation.ekf import UnicycleEKF, motion_jacobians, residual, unicycle_motion, wrap

__all__ = ["UnicycleUKF", "sigma_points"]

_N = 3
_W = np.array([0.0] + [1.0 / (2 * _N)] * (2 * _N))   # mean weights (alpha 1, kappa 0: lambda 0)
_WC = _W.copy()
_WC[0] = 2.0                                         # + (1 - alpha^2 + beta)


def sigma_points(x, P):
    """Seven sigma points (N, 7, 3) of ``x`` (N, 3) and ``P`` (N, 3, 3): ``x``, ``x +- sqrt(3) L e_i``.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 3)
        Means.
    P : numpy.ndarray, shape (N, 3, 3)
        Covariances.

    Raises
    ------
    InvalidInput
        When a covariance is not positive definite.
    """
    try:
        L = np.linalg.cholesky(P) * np.sqrt(_N)
    except np.linalg.LinAlgError:
        raise InvalidInput("P: covariance is not positive definite") from None
    cols = L.swapaxes(1, 2)
    return np.concatenate([x[:, None], x[:, None] + cols, x[:, None] - cols], axis=1)


def _mean(points, angle_index):
    m = np.einsum("k,nkd->nd", _W, points)
    for a in angle_index:
        m[:, a] = np.arctan2(_W @ np.sin(points[..., a]).T, _W @ np.cos(points[..., a]).T)
    return m


class UnicycleUKF(UnicycleEKF):
    """UKF localization of N unicycles (parameters as :class:`~flatpilot.estimation.ekf.UnicycleEKF`)."""

    def _propagate(self, u, dt):
        """The unscented prediction for checked inputs ``u`` (N, 2) and step ``dt``."""
        pts = unicycle_motion(sigma_points(self.x, self.P), u[:, None], dt)
        _, L = motion_jacobians(self.x, u, dt)
        mean = _mean(pts, ())
        d = pts - mean[:, None]
        self.P = np.einsum("k,nki,nkj->nij", _WC, d, d) + self.process_noise(u, L)
        self.P = 0.5 * (self.P + self.P.swapaxes(1, 2))
        mean[:, 2] = wrap(mean[:, 2])
        self.x = mean

    def _fuse(self, model, z, R, angles, mask):
        """Unscented update of the robots in ``mask`` through ``model`` (its Jacobian unused); returns the NIS.

        Parameters
        ----------
        model : callable
            ``model(points) -> (h, H)`` on poses (..., 3), as :func:`~flatpilot.estimation.ekf.position_model`.
        z : numpy.ndarray, shape (N, m)
            Measurements.
        R : numpy.ndarray, shape (m, m)
            Their noise covariance.
        angles : tuple of int
            Components of ``z`` that are angles.
        mask : numpy.ndarray of bool, shape (N,)
            Robots with a measurement.
        """
        pts = sigma_points(self.x, self.P)
        zp = model(pts)[0]
        zm = _mean(zp, angles)
        dz = residual(zp, zm[:, None], angles)
        dx = pts - self.x[:, None]
        S = np.einsum("k,nki,nkj->nij", _WC, dz, dz) + R
        C = np.einsum("k,nki,nkj->nij", _WC, dx, dz)
        K = np.linalg.solve(S, C.swapaxes(1, 2)).swapaxes(1, 2)
        # P - K S K^T in Joseph form with the statistical linearization H = C^T P^-1:
        # (I - K H) P (I - K H)^T + K (S - H P H^T) K^T, equal in exact arithmetic, PSD in floating point
        H = np.linalg.solve(self.P, C).swapaxes(1, 2)
        N = S - H @ C
        N = 0.5 * (N + N.swapaxes(1, 2))
        IKH = np.eye(3) - K @ H
        P_new = IKH @ self.P @ IKH.swapaxes(1, 2) + K @ N @ K.swapaxes(1, 2)
        return self._commit(K, residual(z, zm, angles), S, P_new, mask)
