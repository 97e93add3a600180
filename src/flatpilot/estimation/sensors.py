"""Sensor models: IMU, position fix, heading, wheel odometry, range-bearing to landmarks.

Every model is a frozen dataclass of its datasheet-like parameters (validated on construction:
an :class:`~flatpilot.errors.InvalidInput` names the key) and a batched sampler drawing from an
explicit :class:`numpy.random.Generator`. Time series are time-major, ``(K, N, ...)`` for K
samples of N vehicles.

IMU (delta-angle / delta-velocity type, as most flight IMUs integrate internally): the sample of
step ``k`` is the step's mean angular rate ``Log(R_k^T R_{k+1}) / dt`` and mean specific force
``R_k^T (v_{k+1} - v_k + g e3 dt) / dt`` (body frame), plus bias and white noise::

    gyro  = w_mean + b_g + sigma_g / sqrt(dt) n,     b_g <- b_g + sigma_bg sqrt(dt) n
    accel = f_mean + b_a + sigma_a / sqrt(dt) n,     b_a <- b_a + sigma_ba sqrt(dt) n

``sigma_g`` (rad/s/sqrt(Hz)) and ``sigma_a`` (m/s^2/sqrt(Hz)) are the datasheets' noise
densities; the bias random walks are Allan-variance rate-random-walk figures typical of the part's
class (datasheets give bias stability, not the walk). Presets (:func:`imu_for_preset`):

- ``"bmi088"`` (Crazyflie 2.1): Bosch BMI088 datasheet (BST-BMI088-DS001): gyro
  0.014 deg/s/sqrt(Hz), accelerometer 175 ug/sqrt(Hz);
- ``"mpu6000"`` (Hummingbird, Hector, Lee 2010, Nano+ class autopilots): InvenSense MPU-6000
  product specification (PS-MPU-6000A): gyro 0.005 deg/s/sqrt(Hz), accelerometer 400 ug/sqrt(Hz).

Position fix (motion capture or GPS): ``rate`` (Hz), per-axis ``noise`` (m), ``latency`` (s: the
fix of time ``t`` describes ``t - latency``), ``dropout`` (probability a fix is lost). Heading
(magnetometer): the Z-X-Y yaw with ``noise`` (rad) at ``rate`` (Hz). Odometry: measured
``v_m = v (1 + s) + n_v`` with slip ``s ~ N(0, slip^2)`` per sample, ``w_m = w + n_w``.
Range-bearing: to each landmark within ``max_range``, ``[r + n_r, wrap(bearing + n_b)]``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.sensors import PositionFix, position_fixes
>>> fix = PositionFix(rate=50.0, noise=0.01, latency=0.0, dropout=0.0)
>>> p = np.zeros((101, 2, 3))                         # 1 s at 100 Hz, two vehicles
>>> z, valid = position_fixes(p, 0.01, fix, np.random.default_rng(0))
>>> z.shape, int(valid[:, 0].sum())                   # every second step has a fix
((101, 2, 3), 51)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.estimation._random import normal_pair
from flatpilot.kernels import LOOP_KERNEL

__all__ = [
    "Imu", "PositionFix", "HeadingFix", "Odometry", "RangeBearing", "imu_for_preset", "IMU_PRESETS",
    "POSITION_PRESETS", "imu_samples", "position_fixes", "heading_fixes", "odometry_samples",
    "range_bearing_samples", "fix_period_steps", "imu_step",
]

_DEG = math.pi / 180.0
_UG = 9.80665e-6


def _validated(obj, where, positive=(), fraction=()):
    for f in fields(obj):
        if f.name in ("where", "source"):
            continue
        value = getattr(obj, f.name)
        key = f"{where}.{f.name}"
        if f.name in fraction:
            x = check_positive(key, value, allow_zero=True)
            if x >= 1.0:
                raise InvalidInput(f"{key}: must be a probability in [0, 1), got {value!r}")
        else:
            check_positive(key, value, allow_zero=f.name not in positive)


@dataclass(frozen=True)
class Imu:
    """A 3-axis gyro + accelerometer sampled at the loop rate (module docstring for the model).

    Attributes
    ----------
    gyro_noise : float
        Noise density, rad/s/sqrt(Hz).
    accel_noise : float
        Noise density, m/s^2/sqrt(Hz).
    gyro_bias_walk : float
        Bias random walk, rad/s/sqrt(s).
    accel_bias_walk : float
        Bias random walk, m/s^2/sqrt(s).
    gyro_bias_initial : float
        Standard deviation of the turn-on bias, rad/s.
    accel_bias_initial : float
        Standard deviation of the turn-on bias, m/s^2.
    source : str
        Where the figures come from.
    where : str
        Prefix of the keys named in error messages.
    """

    gyro_noise: float
    accel_noise: float
    gyro_bias_walk: float
    accel_bias_walk: float
    gyro_bias_initial: float = 0.0
    accel_bias_initial: float = 0.0
    source: str = "user"
    where: str = "imu"

    def __post_init__(self):
        _validated(self, self.where)

    def noise_vector(self) -> np.ndarray:
        """``[sigma_g^2, sigma_a^2, sigma_bg^2, sigma_ba^2]`` as the MEKF reads it, shape (4,)."""
        return np.square([self.gyro_noise, self.accel_noise, self.gyro_bias_walk, self.accel_bias_walk])


IMU_PRESETS = {
    "bmi088": Imu(gyro_noise=0.014 * _DEG, accel_noise=175 * _UG, gyro_bias_walk=2e-5, accel_bias_walk=3e-4,
                  gyro_bias_initial=0.01, accel_bias_initial=0.05,
                  source="Bosch BMI088 datasheet BST-BMI088-DS001 (noise densities); walks typical of the class"),
    "mpu6000": Imu(gyro_noise=0.005 * _DEG, accel_noise=400 * _UG, gyro_bias_walk=4e-5, accel_bias_walk=6e-4,
                   gyro_bias_initial=0.01, accel_bias_initial=0.08,
                   source="InvenSense MPU-6000 specification PS-MPU-6000A (noise densities); walks typical of the class"),
}
_IMU_OF_PRESET = {"crazyflie": "bmi088", "hector": "mpu6000", "lee2010": "mpu6000", "hummingbird": "mpu6000",
                  "nanoplus": "mpu6000"}


def imu_for_preset(name: str) -> Imu:
    """The default IMU of a vehicle preset (``flatpilot.vehicles.preset`` names).

    Parameters
    ----------
    name : str
        Vehicle preset name; an unknown one gets the MPU-6000 figures.
    """
    return IMU_PRESETS[_IMU_OF_PRESET.get(name, "mpu6000")]


@dataclass(frozen=True)
class PositionFix:
    """Position fixes from motion capture or GPS.

    Attributes
    ----------
    rate : float
        Fixes per second (Hz), at most the loop rate.
    noise : float
        Standard deviation per axis (m).
    latency : float
        Age of each fix when it arrives (s).
    dropout : float
        Probability that a fix is lost, in [0, 1).
    where : str
        Prefix of the keys named in error messages.
    """

    rate: float = 100.0
    noise: float = 0.002
    latency: float = 0.0
    dropout: float = 0.0
    where: str = "position"

    def __post_init__(self):
        _validated(self, self.where, positive=("rate",), fraction=("dropout",))


POSITION_PRESETS = {
    "mocap": PositionFix(rate=100.0, noise=0.002, latency=0.004, dropout=0.01),
    "gps": PositionFix(rate=10.0, noise=1.5, latency=0.1, dropout=0.05),
    "rtk": PositionFix(rate=10.0, noise=0.02, latency=0.05, dropout=0.02),
}


@dataclass(frozen=True)
class HeadingFix:
    """Heading (yaw) from a magnetometer.

    Attributes
    ----------
    rate : float
        Hz.
    noise : float
        Standard deviation (rad).
    where : str
        Prefix of the keys named in error messages.
    """

    rate: float = 50.0
    noise: float = 0.02
    where: str = "heading"

    def __post_init__(self):
        _validated(self, self.where, positive=("rate",))


@dataclass(frozen=True)
class Odometry:
    """Wheel odometry ``[v, w]`` of a ground robot.

    Attributes
    ----------
    v_noise : float
        m/s.
    w_noise : float
        rad/s.
    slip : float
        Standard deviation of the relative speed error per sample (dimensionless).
    where : str
        Prefix of the keys named in error messages.
    """

    v_noise: float = 0.02
    w_noise: float = 0.02
    slip: float = 0.02
    where: str = "odometry"

    def __post_init__(self):
        _validated(self, self.where)


@dataclass(frozen=True)
class RangeBearing:
    """Range and bearing to known landmarks.

    Attributes
    ----------
    range_noise : float
        m.
    bearing_noise : float
        rad.
    max_range : float
        m; farther landmarks are not seen.
    rate : float
        Hz.
    where : str
        Prefix of the keys named in error messages.
    """

    range_noise: float = 0.05
    bearing_noise: float = 0.02
    max_range: float = 8.0
    rate: float = 10.0
    where: str = "landmarks"

    def __post_init__(self):
        _validated(self, self.where, positive=("max_range", "rate"))


def fix_period_steps(rate: float, dt: float, key: str) -> int:
    """Loop steps between fixes at ``rate`` (Hz) with loop step ``dt`` (s).

    Parameters
    ----------
    rate : float
        Sensor rate (Hz).
    dt : float
        Loop step (s).
    key : str
        Name in the error message.

    Raises
    ------
    InvalidInput
        When the sensor is faster than the loop.
    """
    if rate * dt > 1.0 + 1e-9:
        raise InvalidInput(f"{key}: {rate} Hz is above the loop rate {1.0 / dt:g} Hz")
    return max(1, int(round(1.0 / (rate * dt))))


def _check_series(name, x, last):
    x = check_array(name, x)
    if x.ndim < 2 or (last is not None and x.shape[-1] != last):
        raise InvalidInput(f"{name}: expected shape (K, N{', ' + str(last) if last else ''}), got {x.shape}")
    return x


def imu_samples(rates, specific_force, dt, imu: Imu, rng: np.random.Generator):
    """IMU samples for given true mean rates and specific forces (body frame).

    Parameters
    ----------
    rates : array_like, shape (K, N, 3)
        Mean angular rate of each step (rad/s, body).
    specific_force : array_like, shape (K, N, 3)
        Mean specific force of each step (m/s^2, body).
    dt : float
        Sample period (s).
    imu : Imu
        The sensor.
    rng : numpy.random.Generator
        Source of the noise and the turn-on biases.

    Returns
    -------
    gyro, accel, gyro_bias, accel_bias : numpy.ndarray, shape (K, N, 3) each
        Measurements and the true biases during each sample.
    """
    w = _check_series("rates", rates, 3)
    f = _check_series("specific_force", specific_force, 3)
    if w.shape != f.shape:
        raise InvalidInput(f"specific_force: shape {f.shape} differs from rates {w.shape}")
    dt = check_positive("dt", dt)
    K, N, _ = w.shape
    bg = imu.gyro_bias_initial * rng.standard_normal((N, 3)) + np.cumsum(
        imu.gyro_bias_walk * np.sqrt(dt) * rng.standard_normal((K, N, 3)), axis=0)
    ba = imu.accel_bias_initial * rng.standard_normal((N, 3)) + np.cumsum(
        imu.accel_bias_walk * np.sqrt(dt) * rng.standard_normal((K, N, 3)), axis=0)
    gyro = w + bg + imu.gyro_noise / np.sqrt(dt) * rng.standard_normal((K, N, 3))
    accel = f + ba + imu.accel_noise / np.sqrt(dt) * rng.standard_normal((K, N, 3))
    return gyro, accel, bg, ba


def position_fixes(positions, dt, fix: PositionFix, rng: np.random.Generator):
    """Position fixes of true positions sampled every ``dt``.

    Parameters
    ----------
    positions : array_like, shape (K, N, d)
        True positions (m) at ``t_k = k dt``.
    dt : float
        Loop step (s).
    fix : PositionFix
        The sensor (rate at most ``1 / dt``).
    rng : numpy.random.Generator
        Noise and dropouts.

    Returns
    -------
    z : numpy.ndarray, shape (K, N, d)
        Fix available at step k (of the position ``latency`` earlier, held at the first sample
        before the start); meaningful where ``valid``.
    valid : numpy.ndarray of bool, shape (K, N)
        A fix arrived at step k.
    """
    p = _check_series("positions", positions, None)
    period = fix_period_steps(fix.rate, check_positive("dt", dt), f"{fix.where}.rate")
    K, N = p.shape[:2]
    lag = int(round(fix.latency / dt))
    src = np.clip(np.arange(K) - lag, 0, None)
    z = p[src] + fix.noise * rng.standard_normal(p.shape)
    valid = (np.arange(K) % period == 0)[:, None] & (rng.random((K, N)) >= fix.dropout)
    return z, valid


def heading_fixes(yaw, dt, heading: HeadingFix, rng: np.random.Generator):
    """Heading fixes of true yaw angles sampled every ``dt``.

    Parameters
    ----------
    yaw : array_like, shape (K, N)
        True heading (rad).
    dt : float
        Loop step (s).
    heading : HeadingFix
        The sensor.
    rng : numpy.random.Generator
        Noise.

    Returns
    -------
    z : numpy.ndarray, shape (K, N)
        Wrapped to ``(-pi, pi]``.
    valid : numpy.ndarray of bool, shape (K, N)
    """
    psi = _check_series("yaw", yaw, None)
    period = fix_period_steps(heading.rate, check_positive("dt", dt), f"{heading.where}.rate")
    z = np.angle(np.exp(1j * (psi + heading.noise * rng.standard_normal(psi.shape))))
    valid = np.broadcast_to((np.arange(psi.shape[0]) % period == 0)[:, None], psi.shape).copy()
    return z, valid


def odometry_samples(inputs, odometry: Odometry, rng: np.random.Generator):
    """Wheel odometry of true inputs ``[v, w]``.

    Parameters
    ----------
    inputs : array_like, shape (K, N, 2)
        True forward speed (m/s) and turn rate (rad/s).
    odometry : Odometry
        The sensor.
    rng : numpy.random.Generator
        Noise and slip.

    Returns
    -------
    numpy.ndarray, shape (K, N, 2)
    """
    u = _check_series("inputs", inputs, 2)
    out = np.empty_like(u)
    out[..., 0] = u[..., 0] * (1.0 + odometry.slip * rng.standard_normal(u.shape[:-1])) \
        + odometry.v_noise * rng.standard_normal(u.shape[:-1])
    out[..., 1] = u[..., 1] + odometry.w_noise * rng.standard_normal(u.shape[:-1])
    return out


def range_bearing_samples(poses, landmarks, sensor: RangeBearing, rng: np.random.Generator):
    """Range and bearing from each pose to each landmark.

    Parameters
    ----------
    poses : array_like, shape (K, N, 3)
        ``[x, y, theta]`` (m, rad).
    landmarks : array_like, shape (L, 2)
        Landmark positions (m).
    sensor : RangeBearing
        The sensor.
    rng : numpy.random.Generator
        Noise.

    Returns
    -------
    z : numpy.ndarray, shape (K, N, L, 2)
        ``[range, bearing]`` (m, rad, bearing relative to the heading, wrapped).
    visible : numpy.ndarray of bool, shape (K, N, L)
        Within ``max_range``.
    """
    x = _check_series("poses", poses, 3)
    lm = check_array("landmarks", landmarks)
    if lm.ndim != 2 or lm.shape[1] != 2:
        raise InvalidInput(f"landmarks: expected shape (L, 2), got {lm.shape}")
    d = lm[None, None] - x[..., None, :2]
    r = np.hypot(d[..., 0], d[..., 1])
    b = np.arctan2(d[..., 1], d[..., 0]) - x[..., None, 2]
    z = np.stack([r + sensor.range_noise * rng.standard_normal(r.shape),
                  np.angle(np.exp(1j * (b + sensor.bearing_noise * rng.standard_normal(b.shape))))], axis=-1)
    return z, r <= sensor.max_range


BIAS_WALK_STEPS = 8


@nb.njit(**LOOP_KERNEL)
def imu_step(rng, rate_mean, force_mean, bias, imu, dt, k, gyro, accel):
    """In-loop IMU sample ``k`` (compiled); the biases take a random-walk step every 8th sample.

    ``rng`` a splitmix64 state (1,) uint64 (:mod:`flatpilot.estimation._random`); ``rate_mean``,
    ``force_mean`` (3,) body frame; ``bias`` (6,) ``[b_g, b_a]`` updated in place (every
    :data:`BIAS_WALK_STEPS` samples by the walk over that span, ``sigma sqrt(8 dt)``: the same
    random walk seen at a coarser grid, an eighth of the draws); ``imu`` (4,)
    ``[sigma_g, sigma_a, sigma_bg, sigma_ba]``; outputs ``gyro``, ``accel`` (3,). The normals are
    drawn in pairs, one pair per axis: (gyro, accelerometer) noise, then (gyro, accelerometer) walk.
    """
    sg = imu[0] / np.sqrt(dt)
    sa = imu[1] / np.sqrt(dt)
    for i in range(3):
        n_g, n_a = normal_pair(rng)
        gyro[i] = rate_mean[i] + bias[i] + sg * n_g
        accel[i] = force_mean[i] + bias[3 + i] + sa * n_a
    if k % BIAS_WALK_STEPS == 0:
        span = np.sqrt(BIAS_WALK_STEPS * dt)
        for i in range(3):
            n_g, n_a = normal_pair(rng)
            bias[i] += imu[2] * span * n_g
            bias[3 + i] += imu[3] * span * n_a
