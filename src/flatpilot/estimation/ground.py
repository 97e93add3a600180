"""A ground robot's localization in its control loop: odometry, GPS and landmarks through an EKF or UKF.

:class:`GroundEstimator` is what :mod:`flatpilot.sim.ground` calls once per control step
(``estimate(pose, inputs, dt)``): it samples the sensors from the true pose and the inputs applied
over the last step, runs the filter (odometry prediction every step, a GPS fix and range-bearing
updates at their rates) and returns the estimated pose the controller reads. It keeps the
history (truth, estimate, covariance) for the report.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.ground import GroundEstimator
>>> est = GroundEstimator("ekf", [0.0, 0.0, 0.0], seed=1)
>>> pose = np.zeros(3)
>>> for k in range(100):
...     pose = pose + [0.01, 0.0, 0.0]                    # 1 m/s along x for 1 s
...     xh = est.estimate(pose, [1.0, 0.0], 0.01)
>>> bool(np.linalg.norm(xh[:2] - pose[:2]) < 0.2), est.covariances.shape
(True, (101, 3, 3))
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.estimation.ekf import UnicycleEKF, wrap
from flatpilot.estimation.sensors import Odometry, PositionFix, RangeBearing, fix_period_steps
from flatpilot.estimation.ukf import UnicycleUKF

__all__ = ["GroundEstimator", "GROUND_FILTERS"]

GROUND_FILTERS = {"ekf": UnicycleEKF, "ukf": UnicycleUKF}


class GroundEstimator:
    """Sensors and filter of one unicycle, stepped by the control loop.

    Parameters
    ----------
    kind : str
        ``"ekf"`` or ``"ukf"``.
    start : array_like, shape (3,)
        True start pose; the initial estimate is drawn around it from ``initial_std``.
    odometry : Odometry, optional
        Default ``Odometry()``.
    gps : PositionFix or None
        Default: 5 Hz, 0.1 m; ``None`` for landmarks only.
    landmarks : array_like, shape (L, 2), optional
        Known beacons (m).
    range_bearing : RangeBearing, optional
        Default ``RangeBearing()`` (used with ``landmarks``).
    initial_std : tuple of float
        ``(m, m, rad)``.
    seed : int
        Sensor noise and the initial estimate.

    Attributes
    ----------
    times : numpy.ndarray, shape (K,)
        Seconds since the start, at each call (and the start).
    truth, estimates : numpy.ndarray, shape (K, 3)
        At each call (and the start).
    covariances : numpy.ndarray, shape (K, 3, 3)
    """

    def __init__(self, kind: str, start, *, odometry: Odometry | None = None,
                 gps: PositionFix | None = PositionFix(rate=5.0, noise=0.1), landmarks=None,
                 range_bearing: RangeBearing | None = None, initial_std=(0.05, 0.05, 0.02), seed: int = 0):
        if kind not in GROUND_FILTERS:
            raise InvalidInput(f"estimation.filter: {kind!r} is not a ground-robot filter; expected one of "
                               f"{sorted(GROUND_FILTERS)} (quadrotors fly on 'ekf' = the MEKF or 'complementary')")
        start = check_array("start", start, shape=(3,))
        self.rng = np.random.default_rng(seed)
        self.odometry = odometry or Odometry()
        self.gps = gps
        self.range_bearing = range_bearing or RangeBearing()
        self.landmarks = None if landmarks is None else check_array("landmarks", landmarks)
        if self.gps is None and self.landmarks is None:
            raise InvalidInput("estimation: a ground filter needs GPS fixes or landmarks")
        std = np.array([check_positive("initial_std", s) for s in initial_std])
        x0 = start + std * self.rng.standard_normal(3)
        floor = 1e-6
        believed = Odometry(max(self.odometry.v_noise, floor), max(self.odometry.w_noise, floor), self.odometry.slip)
        rb = self.range_bearing
        self.filter = GROUND_FILTERS[kind](
            x0, np.diag(std ** 2), believed, position_noise=None if gps is None else max(gps.noise, floor),
            landmarks=self.landmarks,
            range_bearing=RangeBearing(max(rb.range_noise, floor), max(rb.bearing_noise, floor), rb.max_range, rb.rate))
        self._k = 0
        self._truth, self._est, self._cov = [start.copy()], [self.filter.x[0].copy()], [self.filter.P[0].copy()]
        self._t = [0.0]

    def estimate(self, pose, inputs, dt):
        """Advance one control step and return the estimated pose (3,).

        Parameters
        ----------
        pose : array_like, shape (3,)
            True pose at the end of the step.
        inputs : array_like, shape (2,)
            ``[v, w]`` applied over the step (what the wheel encoders measure, with noise and slip).
        dt : float
            Step (s).
        """
        dt = check_positive("dt", dt)
        if self._k == 0:
            self._periods = tuple(fix_period_steps(s.rate, dt, f"{s.where}.rate") if s is not None else 0
                                  for s in (self.gps, self.range_bearing if self.landmarks is not None else None))
        self._k += 1
        pose = np.asarray(pose, float)
        u = np.asarray(inputs, float)
        o = self.odometry
        u_meas = np.array([u[0] * (1.0 + o.slip * self.rng.standard_normal()) + o.v_noise * self.rng.standard_normal(),
                           u[1] + o.w_noise * self.rng.standard_normal()])
        self.filter.predict(u_meas, dt)
        gps_period, lm_period = self._periods
        if gps_period and self._k % gps_period == 0 and self.rng.random() >= self.gps.dropout:
            self.filter.update_position((pose[:2] + self.gps.noise * self.rng.standard_normal(2))[None])
        if lm_period and self._k % lm_period == 0:
            d = self.landmarks - pose[:2]
            r = np.hypot(d[:, 0], d[:, 1])
            b = wrap(np.arctan2(d[:, 1], d[:, 0]) - pose[2] + self.range_bearing.bearing_noise
                     * self.rng.standard_normal(len(r)))
            z = np.column_stack([r + self.range_bearing.range_noise * self.rng.standard_normal(len(r)), b])
            self.filter.update_landmarks(z[None], (r <= self.range_bearing.max_range)[None])
        self._t.append(self._t[-1] + dt)
        self._truth.append(pose.copy())
        self._est.append(self.filter.x[0].copy())
        self._cov.append(self.filter.P[0].copy())
        return self.filter.x[0].copy()

    @property
    def times(self) -> np.ndarray:
        """Times (K,) (s)."""
        return np.array(self._t)

    @property
    def truth(self) -> np.ndarray:
        """True poses (K, 3)."""
        return np.array(self._truth)

    @property
    def estimates(self) -> np.ndarray:
        """Estimated poses (K, 3)."""
        return np.array(self._est)

    @property
    def covariances(self) -> np.ndarray:
        """Covariances (K, 3, 3)."""
        return np.array(self._cov)

    def errors(self) -> np.ndarray:
        """Truth minus estimate (K, 3), heading wrapped."""
        e = self.truth - self.estimates
        e[:, 2] = wrap(e[:, 2])
        return e

    def nees(self) -> np.ndarray:
        """Normalized estimation error squared (K,), 3 degrees of freedom."""
        e = self.errors()
        return np.einsum("ki,ki->k", e, np.linalg.solve(self.covariances, e[..., None])[..., 0])

    def estimation_rmse(self) -> float:
        """Position estimation RMSE (m)."""
        return float(np.sqrt(np.mean(np.sum(self.errors()[:, :2] ** 2, axis=1))))
