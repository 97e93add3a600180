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

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.estimation.ekf import UnicycleEKF, motion_jacobians, unicycle_motion, wrap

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


def _residual(a, b, angle_index):
    d = a - b
    for i in angle_index:
        d[..., i] = wrap(d[..., i])
    return d


class UnicycleUKF(UnicycleEKF):
    """UKF localization of N unicycles (parameters as :class:`~flatpilot.estimation.ekf.UnicycleEKF`)."""

    def predict(self, u, dt):
        """Propagate with measured odometry ``u`` (2,) or (N, 2) over ``dt`` (s).

        Parameters
        ----------
        u : array_like
            ``[v, w]`` (m/s, rad/s).
        dt : float
            Step (s).
        """
        u = self._inputs(u)
        dt = check_positive("dt", dt)
        pts = unicycle_motion(sigma_points(self.x, self.P), u[:, None], dt)
        _, L = motion_jacobians(self.x, u, dt)
        mean = _mean(pts, ())
        d = pts - mean[:, None]
        self.P = np.einsum("k,nki,nkj->nij", _WC, d, d) + self.process_noise(u, L)
        self.P = 0.5 * (self.P + self.P.swapaxes(1, 2))
        mean[:, 2] = wrap(mean[:, 2])
        self.x = mean

    def _unscented_update(self, h, z, R, angles, mask):
        pts = sigma_points(self.x, self.P)
        zp = h(pts)
        zm = _mean(zp, angles)
        dz = _residual(zp, zm[:, None], angles)
        dx = pts - self.x[:, None]
        S = np.einsum("k,nki,nkj->nij", _WC, dz, dz) + R
        C = np.einsum("k,nki,nkj->nij", _WC, dx, dz)
        K = np.linalg.solve(S, C.swapaxes(1, 2)).swapaxes(1, 2)
        r = _residual(z, zm, angles)
        x_new = self.x + np.einsum("nij,nj->ni", K, r)
        x_new[:, 2] = wrap(x_new[:, 2])
        # P - K S K^T in Joseph form with the statistical linearization H = C^T P^-1:
        # (I - K H) P (I - K H)^T + K (S - H P H^T) K^T, equal in exact arithmetic, PSD in floating point
        H = np.linalg.solve(self.P, C).swapaxes(1, 2)
        N = S - H @ C
        N = 0.5 * (N + N.swapaxes(1, 2))
        IKH = np.eye(3) - K @ H
        P_new = IKH @ self.P @ IKH.swapaxes(1, 2) + K @ N @ K.swapaxes(1, 2)
        P_new = 0.5 * (P_new + P_new.swapaxes(1, 2))
        nis = np.einsum("ni,ni->n", r, np.linalg.solve(S, r[..., None])[..., 0])
        self.x = np.where(mask[:, None], x_new, self.x)
        self.P = np.where(mask[:, None, None], P_new, self.P)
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
        return self._unscented_update(lambda p: p[..., :2], z, np.eye(2) * self.position_noise ** 2, (), mask)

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
        for j, lm in enumerate(self.landmarks):
            def h(p, lm=lm):
                d = lm - p[..., :2]
                return np.stack([np.hypot(d[..., 0], d[..., 1]), wrap(np.arctan2(d[..., 1], d[..., 0]) - p[..., 2])],
                                axis=-1)
            nis += self._unscented_update(h, z[:, j], R, (1,), visible[:, j])
        return nis
