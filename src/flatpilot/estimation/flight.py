"""Fly quadrotors on their estimates: sensors -> filter -> controller -> allocation -> RK4, batched.

:func:`fly_on_estimates` is :func:`flatpilot.sim.simulate` with the state the controller reads
replaced by a filter's estimate. Per vehicle and step ``k`` (``t_k = k dt``):

1. the IMU reports the step ``[t_{k-1}, t_k]`` (:mod:`flatpilot.estimation.sensors`) and the filter
   predicts to ``t_k``;
   (the covariance over ``covariance_period``);
2. a position fix, when one is due and not dropped, is fused (of the position ``latency``
   earlier, moved forward by the estimated velocity times the latency), then a heading fix;
3. the controller reads ``[p_hat, v_hat, q_hat, gyro - b_g_hat]`` and the loop proceeds as in
   :mod:`flatpilot.sim.closed_loop`.

The filters are estimator kinds of the closed loop (:mod:`flatpilot.sim.kinds`), registered
here as ``mekf`` (:class:`QuadFilter`) and ``complementary`` (:class:`ComplementaryFilter`):
:func:`fly_on_estimates` is :func:`flatpilot.sim.simulate` with one of them as ``estimator``.

Filters (``estimator``): ``"mekf"`` (:mod:`flatpilot.estimation.mekf`), ``"complementary"``
(:mod:`flatpilot.estimation.complementary`), ``"none"`` (the true state, for comparison). Each
vehicle draws its noise from its own splitmix64 stream in the estimator memory (seeded through
``numpy.random.SeedSequence(seed).spawn``), so a vehicle's flight does not depend on the batch it
flies in or on the threads.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.control import SE3Controller
>>> from flatpilot.sim import Hover
>>> from flatpilot.estimation.flight import fly_on_estimates
>>> p = preset("hummingbird")
>>> run = fly_on_estimates(Quadrotor(p), SE3Controller(p), Hover([0.0, 0.0, 1.0]), duration=2.0, seed=1)
>>> bool(run.simulation.status), run.estimates.shape
(True, (1001, 16))
>>> bool(run.estimation_rmse() < 0.01 and np.linalg.norm(run.simulation.positions[-1] - [0, 0, 1]) < 0.05)
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.estimation._random import normal_pair, uniform
from flatpilot.estimation._so3 import quat_exp, quat_log, quat_multiply, quat_rotmat, yaw_zxy
from flatpilot.estimation.complementary import complementary_fix, complementary_heading, complementary_step
from flatpilot.estimation.mekf import (
    MEKF_ERROR_DIM, MEKF_STATE_DIM, initial_covariance, mekf_error, mekf_nees, mekf_propagate_covariance,
    mekf_propagate_state, mekf_update_heading, mekf_update_position,
)
from flatpilot.estimation.sensors import HeadingFix, Imu, PositionFix, fix_period_steps, imu_for_preset, imu_step
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.disturbances import Disturbances
from flatpilot.sim.kinds import EstimatorKind, register_estimator
from flatpilot.sim.simulate import simulate
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["QuadSensors", "EstimatorSpec", "EstimatedFlight", "QuadFilter", "ComplementaryFilter", "fly_on_estimates",
           "quad_filter_kernel", "ESTIMATORS", "EXTRA_OUTPUTS"]

ESTIMATORS = {"none": 0, "mekf": 1, "complementary": 2}
_FLOOR = 1e-6  # smallest noise (in each sensor's unit) the filter is told about: keeps P positive definite


@dataclass(frozen=True)
class QuadSensors:
    """What a quadrotor carries: an IMU at the loop rate, a position fix, optionally a heading fix.

    Attributes
    ----------
    imu : Imu or None
        Default: the vehicle preset's (:func:`flatpilot.estimation.sensors.imu_for_preset`).
    position : PositionFix
        Motion capture by default.
    heading : HeadingFix or None
        Magnetometer; ``None`` flies without one.
    """

    imu: Imu | None = None
    position: PositionFix = field(default_factory=PositionFix)
    heading: HeadingFix | None = field(default_factory=HeadingFix)


@dataclass(frozen=True)
class EstimatorSpec:
    """The filter and what it believes.

    Attributes
    ----------
    kind : str
        ``"mekf"``, ``"complementary"`` or ``"none"``.
    imu : Imu or None
        The noise the filter assumes (default: the sensor's; a different one mistunes it).
    position_noise : float or None
        Fix noise the filter assumes (m; default: the sensor's).
    heading_noise : float or None
        rad; default: the sensor's.
    initial_position_std, initial_velocity_std, initial_attitude_std : float
        Initial uncertainty (m, m/s, rad); the initial estimate is drawn from it.
    covariance_period : float
        The MEKF propagates its covariance over intervals of about this length (s), and always
        before an update or a recorded step; the state follows every IMU sample.
    gains : tuple of float
        Complementary filter ``(k_p, k_v, k_R, k_b)``: position and velocity correction (1/s,
        1/s^2), attitude correction (1/s) and gyro-bias integral gain (1/s^2).
    """

    kind: str = "mekf"
    imu: Imu | None = None
    position_noise: float | None = None
    heading_noise: float | None = None
    initial_position_std: float = 0.02
    initial_velocity_std: float = 0.02
    initial_attitude_std: float = 0.02
    gains: tuple = (8.0, 16.0, 2.0, 0.1)
    covariance_period: float = 0.01

    def __post_init__(self):
        if self.kind not in ESTIMATORS:
            raise InvalidInput(f"estimator.kind: unknown filter {self.kind!r}; expected one of {sorted(ESTIMATORS)}"
                               " (ground robots use 'ekf' or 'ukf')")
        for key in ("position_noise", "heading_noise"):
            if getattr(self, key) is not None:
                check_positive(f"estimator.{key}", getattr(self, key), allow_zero=True)
        for key in ("initial_position_std", "initial_velocity_std", "initial_attitude_std", "covariance_period"):
            check_positive(f"estimator.{key}", getattr(self, key))
        if len(self.gains) != 4:
            raise InvalidInput(f"estimator.gains: expected 4 gains (k_p, k_v, k_R, k_b), got {len(self.gains)}")
        for g in self.gains:
            check_positive("estimator.gains", g, allow_zero=True)


@dataclass(eq=False)
class EstimatedFlight:
    """Truth, estimate and uncertainty of a flight on estimates.

    Attributes
    ----------
    simulation : SimulationResult
        The true flight (states, commands, statuses).
    estimates_batch : numpy.ndarray, shape (K, N, 16)
        Filter state ``[p, v, q_xyzw, b_g, b_a]`` at each recorded step.
    covariances_batch : numpy.ndarray, shape (K, N, 15, 15)
        The filter's error-state covariance (``[dp, dv, dtheta, db_g, db_a]``; zero for filters
        without covariance).
    nees_batch : numpy.ndarray, shape (K, N)
        Normalized estimation error squared (15 degrees of freedom; NaN-free, 0 without covariance).
    errors_batch : numpy.ndarray, shape (K, N, 15)
        True error state (truth minus estimate, attitude in the body frame).
    """

    simulation: SimulationResult
    estimates_batch: np.ndarray
    covariances_batch: np.ndarray
    nees_batch: np.ndarray
    errors_batch: np.ndarray

    def _out(self, a):
        return a[:, 0] if self.simulation.single else a

    @property
    def estimates(self) -> np.ndarray:
        """(K, 16) or (K, N, 16)."""
        return self._out(self.estimates_batch)

    @property
    def sigmas_batch(self) -> np.ndarray:
        """Square roots of the covariance diagonal, (K, N, 15)."""
        return np.sqrt(np.diagonal(self.covariances_batch, axis1=-2, axis2=-1))

    @property
    def sigmas(self) -> np.ndarray:
        """(K, 15) or (K, N, 15)."""
        return self._out(self.sigmas_batch)

    @property
    def covariances(self) -> np.ndarray:
        """(K, 15, 15) or (K, N, 15, 15)."""
        return self._out(self.covariances_batch)

    @property
    def nees(self) -> np.ndarray:
        """(K,) or (K, N)."""
        return self._out(self.nees_batch)

    @property
    def errors(self) -> np.ndarray:
        """(K, 15) or (K, N, 15)."""
        return self._out(self.errors_batch)

    def estimation_rmse(self):
        """Position estimation RMSE (m) over the flight, per vehicle (float for one vehicle)."""
        r = np.sqrt(np.mean(np.sum(self.errors_batch[..., 0:3] ** 2, axis=-1), axis=0))
        return float(r[0]) if self.simulation.single else r

    def nees_mean(self):
        """Time-averaged NEES per vehicle (15 for a consistent filter)."""
        m = np.mean(self.nees_batch, axis=0)
        return float(m[0]) if self.simulation.single else m


class QuadFilter:
    """A quadrotor filter as the closed loop's estimator (``simulate(..., estimator=QuadFilter(...))``).

    Built by :func:`fly_on_estimates`; the registered kinds are ``mekf`` (this class) and
    ``complementary`` (:class:`ComplementaryFilter`). The controller's state is followed, in the
    result's ``estimates``, by the filter state (16), the covariance's upper triangle row by row
    (120), the true error state (15) and the NEES (1); see :data:`EXTRA_OUTPUTS`.

    Parameters
    ----------
    spec : EstimatorSpec
        The filter and its beliefs.
    sensors : QuadSensors
        What the vehicles carry.
    imu : Imu
        The IMU actually flown.
    dt : float
        Loop step (s).
    gravity : float
        m/s^2.
    seed : int
        Sensor noise, turn-on biases, initial estimate errors.
    record_every : int
        The loop's recording stride (the NEES is computed at recorded steps).
    with_nees : bool
        Compute the NEES.
    """

    def __init__(self, spec, sensors, imu, dt, gravity, seed, record_every, with_nees):
        self.spec, self.sensors, self.imu, self.dt, self.seed = spec, sensors, imu, dt, seed
        code = ESTIMATORS[spec.kind]
        self.params = np.concatenate([_filter_config(spec, sensors, imu, dt),
                                      [record_every, float(with_nees), gravity, code]])
        self.lag = int(self.params[9])

    def memory(self, x0):
        """Initial memory (N, W) for true initial states ``x0`` (N, n).

        Parameters
        ----------
        x0 : numpy.ndarray, shape (N, n)
            True initial states.
        """
        n = x0.shape[0]
        mem = np.zeros((n, _HIST + 3 * (self.lag + 1)))
        belief = self.spec.imu or self.imu
        P0 = initial_covariance(self.spec.initial_position_std, self.spec.initial_velocity_std,
                                self.spec.initial_attitude_std, max(belief.gyro_bias_initial, 1e-4),
                                max(belief.accel_bias_initial, 1e-4))
        for v, seq in enumerate(np.random.SeedSequence(self.seed).spawn(n)):
            rng = np.random.default_rng(seq)
            mem[v, _BIAS:_BIAS + 6] = np.concatenate([self.imu.gyro_bias_initial * rng.standard_normal(3),
                                                      self.imu.accel_bias_initial * rng.standard_normal(3)])
            mem[v, _XH:_XH + 16] = _initial_estimate(x0[v], P0, rng)
            mem[v, _P:_P + 225] = P0.ravel()
            mem[v, _RNG:_RNG + 1].view(np.uint64)[0] = seq.generate_state(1, np.uint64)[0]
        return mem


class ComplementaryFilter(QuadFilter):
    """The complementary filter as an estimator kind (parameters as :class:`QuadFilter`)."""


_TRIANGLE = MEKF_ERROR_DIM * (MEKF_ERROR_DIM + 1) // 2
#: Entries after the controller's state in each estimate row: filter state, covariance (upper
#: triangle), error, NEES.
EXTRA_OUTPUTS = MEKF_STATE_DIM + _TRIANGLE + MEKF_ERROR_DIM + 1

# estimator memory layout (per vehicle)
_XH, _P, _BIAS, _XPREV, _GYRO, _AUX, _RNG, _WS = 0, 16, 241, 247, 260, 263, 266, 267
_SCR = _WS + 4 * 225
_HIST = _SCR + 48


def fly_on_estimates(vehicle, controller, reference, duration=None, dt: float = 0.002, *,
                     sensors: QuadSensors | None = None, estimator: EstimatorSpec | str = "mekf",
                     initial_state=None, disturbances: Disturbances | None = None, seed: int = 0,
                     record_every: int = 1, with_nees: bool = True) -> EstimatedFlight:
    """Fly one vehicle or a batch with the controller reading a filter's estimate.

    Parameters
    ----------
    vehicle : Quadrotor or sequence of Quadrotor
        The plant(s) (as :func:`flatpilot.sim.simulate`).
    controller : QuadController or sequence of QuadController
        One class for the batch.
    reference : reference or sequence of references
        What to follow.
    duration : float, optional
        Simulated time (s); default the longest finite reference duration.
    dt : float
        Loop step (s); the IMU samples at this rate.
    sensors : QuadSensors, optional
        Default: the preset's IMU, motion capture, a magnetometer.
    estimator : EstimatorSpec or str
        The filter (a name uses its default settings).
    initial_state : array_like, shape (n,) or (N, n), optional
        True initial state(s); default at rest on the reference start.
    disturbances : Disturbances, optional
        Wind, gusts, impulses (their sensor-noise part is ignored: the sensors here replace it).
    seed : int
        Seeds the sensor noise, the turn-on biases and the initial estimate errors.
    record_every : int
        Keep every ``record_every``-th step.
    with_nees : bool
        Compute the NEES at recorded steps (a 15 x 15 Cholesky each).

    Returns
    -------
    EstimatedFlight

    Raises
    ------
    InvalidInput
        Bad arguments, a sensor faster than the loop, a filter for another robot.
    """
    spec = EstimatorSpec(kind=estimator) if isinstance(estimator, str) else estimator
    if not isinstance(spec, EstimatorSpec):
        raise InvalidInput(f"estimator: expected an EstimatorSpec or a name, got {type(estimator).__name__}")
    dt = check_positive("dt", dt)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise InvalidInput(f"record_every: expected a positive integer, got {record_every!r}")
    first = vehicle[0] if isinstance(vehicle, (list, tuple)) and vehicle else vehicle
    if not isinstance(first, Quadrotor):
        raise InvalidInput(f"vehicle: expected a Quadrotor, got {type(first).__name__}")
    sensors = sensors or QuadSensors()
    imu = sensors.imu or imu_for_preset(first.params.name)
    cls = ComplementaryFilter if spec.kind == "complementary" else QuadFilter
    filt = cls(spec, sensors, imu, dt, first.params.gravity, seed, int(record_every), with_nees)
    res = simulate(vehicle, controller, reference, duration=duration, dt=dt, initial_state=initial_state,
                   disturbances=disturbances, record_every=int(record_every), estimator=filt)
    est = res.estimates_batch
    n = res.states_batch.shape[-1]
    a = n + MEKF_STATE_DIM
    b = a + _TRIANGLE
    c = b + MEKF_ERROR_DIM
    rows, cols = np.triu_indices(MEKF_ERROR_DIM)
    P = np.empty(est.shape[:-1] + (MEKF_ERROR_DIM, MEKF_ERROR_DIM))
    P[..., rows, cols] = est[..., a:b]
    P[..., cols, rows] = est[..., a:b]
    return EstimatedFlight(res, est[..., n:a], P, est[..., c], est[..., b:c])


def _filter_config(spec, sensors, imu, dt):
    """Packed sensor and filter settings (the kernel's ``params``) after the rate checks."""
    belief = spec.imu or imu
    fix, head = sensors.position, sensors.heading
    period = fix_period_steps(fix.rate, dt, f"{fix.where}.rate")
    head_period = fix_period_steps(head.rate, dt, f"{head.where}.rate") if head is not None else 0
    fix_belief = fix.noise if spec.position_noise is None else spec.position_noise
    head_noise = head.noise if head is not None else 0.0
    head_belief = head_noise if spec.heading_noise is None else spec.heading_noise
    return np.array([
        imu.gyro_noise, imu.accel_noise, imu.gyro_bias_walk, imu.accel_bias_walk,            # 0-3 truth
        *np.maximum(belief.noise_vector(), _FLOOR ** 2),                                   # 4-7 belief
        period, round(fix.latency / dt), fix.noise, fix.dropout, max(fix_belief, _FLOOR) ** 2, fix.latency,  # 8-13
        head_period, head_noise, max(head_belief, _FLOOR) ** 2,                              # 14-16
        *spec.gains,                                                                       # 17-20
        max(1, int(round(spec.covariance_period / dt))),                                     # 21
    ])


def _initial_estimate(x0, P0, rng):
    """A filter state (16,) drawn around the true state with covariance ``P0`` (zero biases)."""
    e = np.sqrt(np.diag(P0)) * rng.standard_normal(MEKF_ERROR_DIM)
    xhat = np.zeros(MEKF_STATE_DIM)
    xhat[0:6] = x0[0:6] - e[0:6]
    dq = np.empty(4)
    quat_exp(-e[6:9], dq)
    q = np.empty(4)
    quat_multiply(x0[6:10] / np.linalg.norm(x0[6:10]), dq, q)
    xhat[6:10] = q / np.linalg.norm(q)
    return xhat


@nb.njit(**LOOP_KERNEL)
def _imu_truth(x_prev, x, gravity, dt, rate, force, R, q_inv, dq):
    """Mean body rate and specific force (body frame at the step start) over one step."""
    quat_rotmat(x_prev[6:10], R)
    s = 1.0 / np.sqrt(x_prev[6] ** 2 + x_prev[7] ** 2 + x_prev[8] ** 2 + x_prev[9] ** 2)
    t = 1.0 / np.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    for i in range(3):
        q_inv[i] = -x_prev[6 + i] * s
    q_inv[3] = x_prev[9] * s
    for i in range(4):
        dq[i] = x[6 + i] * t
    tmp0 = q_inv[3] * dq[0] + dq[3] * q_inv[0] + q_inv[1] * dq[2] - q_inv[2] * dq[1]
    tmp1 = q_inv[3] * dq[1] + dq[3] * q_inv[1] + q_inv[2] * dq[0] - q_inv[0] * dq[2]
    tmp2 = q_inv[3] * dq[2] + dq[3] * q_inv[2] + q_inv[0] * dq[1] - q_inv[1] * dq[0]
    tmp3 = q_inv[3] * dq[3] - q_inv[0] * dq[0] - q_inv[1] * dq[1] - q_inv[2] * dq[2]
    dq[0], dq[1], dq[2], dq[3] = tmp0, tmp1, tmp2, tmp3
    quat_log(dq, rate)
    a0 = (x[3] - x_prev[3]) / dt
    a1 = (x[4] - x_prev[4]) / dt
    a2 = (x[5] - x_prev[5]) / dt + gravity
    for i in range(3):
        rate[i] /= dt
        force[i] = R[0, i] * a0 + R[1, i] * a1 + R[2, i] * a2


@nb.njit(**LOOP_KERNEL)
def quad_filter_kernel(k, dt, x, noise, params, memory, inputs, out):
    """Estimator-kind kernel of :class:`QuadFilter` and :class:`ComplementaryFilter` (module docstring)."""
    n = x.shape[0]
    code = int(params[25])
    gravity = params[24]
    xh = memory[_XH:_XH + 16]
    P = memory[_P:_P + 225].reshape((15, 15))
    bias = memory[_BIAS:_BIAS + 6]
    x_prev = memory[_XPREV:_XPREV + 13]
    gyro = memory[_GYRO:_GYRO + 3]
    aux = memory[_AUX:_AUX + 3]
    rng = memory[_RNG:_RNG + 1].view(np.uint64)
    ws = memory[_WS:_WS + 900].reshape((4, 15, 15))
    rate = memory[_SCR:_SCR + 3]
    force = memory[_SCR + 3:_SCR + 6]
    accel = memory[_SCR + 6:_SCR + 9]
    z = memory[_SCR + 9:_SCR + 12]
    e = memory[_SCR + 12:_SCR + 27]
    R = memory[_SCR + 27:_SCR + 36].reshape((3, 3))
    qa = memory[_SCR + 36:_SCR + 40]
    qb = memory[_SCR + 40:_SCR + 44]
    period, lag = int(params[8]), int(params[9])
    fix_sigma, dropout, fix_var, latency = params[10], params[11], params[12], params[13]
    head_period, head_sigma, head_var = int(params[14]), params[15], params[16]
    gains = params[17:21]
    cov_every = int(params[21])
    hist = memory[_HIST:_HIST + 3 * (lag + 1)].reshape((lag + 1, 3))
    if k == 0:
        for i in range(3):
            gyro[i] = x[10 + i] + bias[i]
            for j in range(lag + 1):
                hist[j, i] = x[i]
    elif code != 0:
        _imu_truth(x_prev, x, gravity, dt, rate, force, R, qa, qb)
        imu_step(rng, rate, force, bias, params[0:4], dt, k, gyro, accel)
        if code == 1:
            mekf_propagate_state(xh, gyro, accel, gravity, dt, ws)
            if k % cov_every == 0:
                mekf_propagate_covariance(xh, P, params[4:8], ws)
        else:
            complementary_step(xh, aux, gyro, accel, gravity, dt, gains, ws)
    for i in range(13):
        x_prev[i] = x[i]
    for i in range(3):
        hist[k % (lag + 1), i] = x[i]
    if code != 0 and k % period == 0 and uniform(rng) >= dropout:
        z[0], z[1] = normal_pair(rng)
        z[2], _ = normal_pair(rng)
        for i in range(3):
            z[i] = hist[(k - lag) % (lag + 1) if k >= lag else 0, i] + fix_sigma * z[i] + xh[3 + i] * latency
        if code == 1:
            mekf_propagate_covariance(xh, P, params[4:8], ws)
            mekf_update_position(xh, P, z, fix_var, ws)
        else:
            complementary_fix(xh, aux, z, gains, period * dt)
    if code != 0 and head_period > 0 and k % head_period == 0:
        quat_rotmat(x[6:10], R)
        psi = yaw_zxy(R) + head_sigma * normal_pair(rng)[0]
        if code == 1:
            mekf_propagate_covariance(xh, P, params[4:8], ws)
            mekf_update_heading(xh, P, psi, head_var, ws)
        else:
            complementary_heading(xh, psi, gains, head_period * dt, ws)
    if code == 0:
        for i in range(10):
            xh[i] = x[i]
        for i in range(6):
            xh[10 + i] = bias[i]
        for i in range(n):
            out[i] = x[i]
    else:
        for i in range(10):
            out[i] = xh[i]
        for i in range(3):
            out[10 + i] = gyro[i] - xh[10 + i]
        for i in range(13, n):
            out[i] = x[i]
    if k % int(params[22]) == 0:
        if code == 1:
            mekf_propagate_covariance(xh, P, params[4:8], ws)
        mekf_error(xh, x[0:3], x[3:6], x[6:10], bias[0:3], bias[3:6], e, ws)
        for i in range(MEKF_STATE_DIM):
            out[n + i] = xh[i]
        j = n + MEKF_STATE_DIM
        for r in range(MEKF_ERROR_DIM):
            for c in range(r, MEKF_ERROR_DIM):
                out[j] = P[r, c] if code == 1 else 0.0
                j += 1
        for i in range(MEKF_ERROR_DIM):
            out[j + i] = e[i]
        out[j + MEKF_ERROR_DIM] = mekf_nees(P, e, ws) if code == 1 and params[23] > 0 else 0.0


def _register():
    common = dict(memory=lambda est, x0: est.memory(x0), params=lambda est: est.params,
                  output_dim=lambda est, n: n + EXTRA_OUTPUTS, kernel=quad_filter_kernel)
    register_estimator(EstimatorKind(name="mekf", cls=QuadFilter, **common))
    register_estimator(EstimatorKind(name="complementary", cls=ComplementaryFilter, **common))


_register()
