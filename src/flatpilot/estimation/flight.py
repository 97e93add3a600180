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

Filters (``estimator``): ``"mekf"`` (:mod:`flatpilot.estimation.mekf`), ``"complementary"``
(:mod:`flatpilot.estimation.complementary`), ``"none"`` (the true state, for comparison). Each
vehicle draws its noise from its own generator (spawned from ``seed``), so a vehicle's flight does
not depend on the batch it flies in or on the threads; vehicles run in parallel threads.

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

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from flatpilot.control.base import CONTROL_OUT_DIM, QuadController
from flatpilot.control.dispatch import check_reference, controller_kernel
from flatpilot.errors import InvalidInput, check_positive
from flatpilot.estimation._so3 import quat_exp, quat_log, quat_multiply, quat_rotmat, yaw_zxy
from flatpilot.estimation.complementary import complementary_fix, complementary_heading, complementary_step
from flatpilot.estimation.mekf import (
    MEKF_ERROR_DIM, MEKF_STATE_DIM, initial_covariance, mekf_error, mekf_nees, mekf_propagate_covariance,
    mekf_propagate_state, mekf_update_heading, mekf_update_position, mekf_workspace,
)
from flatpilot.estimation.sensors import HeadingFix, Imu, PositionFix, fix_period_steps, imu_for_preset, imu_step
from flatpilot.sim.closed_loop import STATUS_COMPLETE, STATUS_DIVERGED, STATUS_NONFINITE, _rotor_inputs, _state_ok
from flatpilot.sim.disturbances import Disturbances
from flatpilot.sim.integrate import quad_rk4_one
from flatpilot.sim.result import SimulationResult
from flatpilot.sim.simulate import _as_list, _batch_size, _distinct_references, _index, _initial_states
from flatpilot.vehicles.mixing import allocate_one
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["QuadSensors", "EstimatorSpec", "EstimatedFlight", "fly_on_estimates", "ESTIMATORS"]

ESTIMATORS = {"none": 0, "mekf": 1, "complementary": 2}
_A_INV, _FMIN, _FMAX = 43, 41, 42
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
    sigmas_batch : numpy.ndarray, shape (K, N, 15)
        Square roots of the covariance diagonal (``[dp, dv, dtheta, db_g, db_a]``; zero for
        filters without covariance).
    nees_batch : numpy.ndarray, shape (K, N)
        Normalized estimation error squared (15 degrees of freedom; NaN-free, 0 without covariance).
    errors_batch : numpy.ndarray, shape (K, N, 15)
        True error state (truth minus estimate, attitude in the body frame).
    """

    simulation: SimulationResult
    estimates_batch: np.ndarray
    sigmas_batch: np.ndarray
    nees_batch: np.ndarray
    errors_batch: np.ndarray

    def _out(self, a):
        return a[:, 0] if self.simulation.single else a

    @property
    def estimates(self) -> np.ndarray:
        """(K, 16) or (K, N, 16)."""
        return self._out(self.estimates_batch)

    @property
    def sigmas(self) -> np.ndarray:
        """(K, 15) or (K, N, 15)."""
        return self._out(self.sigmas_batch)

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


def fly_on_estimates(vehicle, controller, reference, duration=None, dt: float = 0.002, *,
                     sensors: QuadSensors | None = None, estimator: EstimatorSpec | str = "mekf",
                     initial_state=None, disturbances: Disturbances | None = None, seed: int = 0,
                     record_every: int = 1, with_nees: bool = True, threads: int | None = None) -> EstimatedFlight:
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
    threads : int, optional
        Worker threads (default: the CPU count).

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
    vehicles = _as_list("vehicle", vehicle, Quadrotor)
    controllers = _as_list("controller", controller, QuadController)
    references = _as_list("reference", reference, None)
    if len({type(c) for c in controllers}) > 1:
        raise InvalidInput("controller: a batch must use one controller class")
    for ref in references:
        check_reference(controllers[0], ref)
    dt = check_positive("dt", dt)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise InvalidInput(f"record_every: expected a positive integer, got {record_every!r}")
    sensors = sensors or QuadSensors()
    imu = sensors.imu or imu_for_preset(vehicles[0].params.name)
    config = _filter_config(spec, sensors, imu, dt)
    if duration is None:
        finite = [r.duration for r in references if np.isfinite(getattr(r, "duration", np.inf))]
        if not finite:
            raise InvalidInput("duration: required when every reference is open-ended")
        duration = max(finite)
    steps = int(round(check_positive("duration", duration) / dt))
    if steps < 1:
        raise InvalidInput(f"duration: {duration} s is shorter than one step dt = {dt} s")
    t = np.arange(steps + 1) * dt
    n_states = 1 if initial_state is None else np.atleast_2d(np.asarray(initial_state)).shape[0]
    n = _batch_size(vehicle=len(vehicles), controller=len(controllers), reference=len(references),
                    initial_state=n_states)
    refs, ref_index = _distinct_references(references, t, n)
    x0 = _initial_states(initial_state, vehicles, refs[ref_index, 0], n)
    single = n == 1 and (initial_state is None or np.ndim(initial_state) == 1)
    dist = (disturbances or Disturbances()).sample(t, n)
    return _run(vehicles, controllers, refs, ref_index, x0, dist, dt, steps, int(record_every), t, single,
                spec, imu, config, seed, with_nees, threads)


def _filter_config(spec, sensors, imu, dt):
    """Packed sensor and filter settings (the kernel's ``cfg`` vector) after the rate checks."""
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


def _run(vehicles, controllers, refs, ref_index, x0, dist, dt, steps, stride, t, single, spec, imu, cfg, seed,
         with_nees, threads):
    n, dim = x0.shape
    gains = np.stack([c.gains_vector() for c in controllers])
    models = np.stack([c.packed_model() for c in controllers])
    plants = np.stack([v.plant for v in vehicles])
    take = lambda a: np.ascontiguousarray(np.broadcast_to(a, (n,) + a.shape[1:]))  # noqa: E731
    gains, models, plants = take(gains), take(models), take(plants)
    rows = steps // stride + 1
    out = {
        "states": np.empty((n, rows, dim)), "control": np.empty((n, rows, CONTROL_OUT_DIM)),
        "thrusts": np.empty((n, rows, 4)), "est": np.empty((n, rows, MEKF_STATE_DIM)),
        "sig": np.empty((n, rows, MEKF_ERROR_DIM)), "nees": np.zeros((n, rows)),
        "err": np.empty((n, rows, MEKF_ERROR_DIM)), "info": np.zeros((n, 3), dtype=np.int64),
    }
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]
    belief = spec.imu or imu
    floor = 1e-4
    P0 = initial_covariance(spec.initial_position_std, spec.initial_velocity_std, spec.initial_attitude_std,
                            max(belief.gyro_bias_initial, floor), max(belief.accel_bias_initial, floor))
    wind_i, force_i = _index(len(dist["wind"]), n), _index(len(dist["force"]), n)
    torque_i = _index(len(dist["torque"]), n)
    p0 = vehicles[0].params
    kind = ESTIMATORS[spec.kind]

    def fly(v):
        rng = rngs[v]
        bias0 = np.concatenate([imu.gyro_bias_initial * rng.standard_normal(3),
                                imu.accel_bias_initial * rng.standard_normal(3)])
        xhat0 = _initial_estimate(x0[v], P0, rng)
        _fly_one(rng, controllers[0].kind, kind, x0[v], xhat0, P0.copy(), bias0, refs[ref_index[v]], gains[v],
                 models[v], plants[v], dist["wind"][wind_i[v]], dist["force"][force_i[v]],
                 dist["torque"][torque_i[v]], vehicles[0].motor_dynamics, p0.rotor_speed_min or 0.0,
                 p0.rotor_speed_max or 0.0, p0.gravity, dt, steps, stride, cfg, with_nees,
                 out["states"][v], out["control"][v], out["thrusts"][v], out["est"][v], out["sig"][v],
                 out["nees"][v], out["err"][v], out["info"][v])

    workers = threads or os.cpu_count() or 1
    if workers == 1 or n == 1:
        for v in range(n):
            fly(v)
    else:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(fly, range(n)))
    info = out["info"]
    sim = SimulationResult(
        time=t[::stride][:rows], states_batch=out["states"].swapaxes(0, 1),
        control_batch=out["control"].swapaxes(0, 1), thrusts_batch=out["thrusts"].swapaxes(0, 1),
        refs=np.ascontiguousarray(refs[:, ::stride][:, :rows]), ref_index=ref_index,
        status_codes=info[:, 0].copy(), end_time=info[:, 1] * dt, saturated_fraction=info[:, 2] / steps,
        dt=dt, single=single,
    )
    return EstimatedFlight(sim, out["est"].swapaxes(0, 1), out["sig"].swapaxes(0, 1), out["nees"].swapaxes(0, 1),
                           out["err"].swapaxes(0, 1))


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


@nb.njit(cache=True, error_model="numpy")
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


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _fly_one(rng, ctrl_kind, filter_kind, x0, xhat0, P, bias, ref_v, gains_v, model_v, plant, wind_v, force_v,
             torque_v, motors, speed_min, speed_max, gravity, dt, steps, stride, cfg, with_nees,
             states_out, control_out, thrust_out, est_out, sig_out, nees_out, err_out, info):
    """The closed loop on estimates of one vehicle; ``info`` (3,) <- status, end step, saturated steps."""
    n = x0.shape[0]
    A_inv = np.empty((4, 4))
    x = np.empty(n)
    x_prev = np.empty(n)
    x_next = np.empty(n)
    meas = np.empty(n)
    ctrl = np.empty(5)
    f = np.empty(4)
    u = np.empty(4)
    work = np.empty((5, n))
    ws = mekf_workspace()
    xh = xhat0.copy()
    aux = np.zeros(3)
    rate = np.zeros(3)
    force = np.zeros(3)
    gyro = np.zeros(3)
    accel = np.zeros(3)
    R = np.empty((3, 3))
    qa = np.empty(4)
    qb = np.empty(4)
    z = np.empty(3)
    e = np.empty(15)
    imu_truth = cfg[0:4]
    belief = cfg[4:8]
    period, lag = int(cfg[8]), int(cfg[9])
    fix_sigma, dropout, fix_var, latency = cfg[10], cfg[11], cfg[12], cfg[13]
    head_period, head_sigma, head_var = int(cfg[14]), cfg[15], cfg[16]
    cov_every = int(cfg[21])
    hist = np.empty((lag + 1, 3))
    for r in range(4):
        for c in range(4):
            A_inv[r, c] = plant[_A_INV + 4 * r + c]
    fmin, fmax = plant[_FMIN], plant[_FMAX]
    for i in range(n):
        x[i] = x0[i]
    for i in range(3):
        gyro[i] = x0[10 + i] + bias[i]
        for j in range(lag + 1):
            hist[j, i] = x0[i]
    info[0], info[1], info[2] = STATUS_COMPLETE, steps, 0
    last_row = 0
    for k in range(steps + 1):
        if k > 0 and filter_kind != 0:
            _imu_truth(x_prev, x, gravity, dt, rate, force, R, qa, qb)
            imu_step(rng, rate, force, bias, imu_truth, dt, k, gyro, accel)
            if filter_kind == 1:
                mekf_propagate_state(xh, gyro, accel, gravity, dt, ws)
                if k % cov_every == 0:
                    mekf_propagate_covariance(xh, P, belief, ws)
            elif filter_kind == 2:
                complementary_step(xh, aux, gyro, accel, gravity, dt, cfg[17:21], ws)
        for i in range(3):
            hist[k % (lag + 1), i] = x[i]
        if filter_kind != 0 and k % period == 0 and rng.random() >= dropout:
            for i in range(3):
                z[i] = hist[(k - lag) % (lag + 1) if k >= lag else 0, i] + fix_sigma * rng.standard_normal() \
                    + xh[3 + i] * latency
            if filter_kind == 1:
                mekf_propagate_covariance(xh, P, belief, ws)
                mekf_update_position(xh, P, z, fix_var, ws)
            else:
                complementary_fix(xh, aux, z, cfg[17:21], period * dt)
        if filter_kind != 0 and head_period > 0 and k % head_period == 0:
            quat_rotmat(x[6:10], R)
            psi = yaw_zxy(R) + head_sigma * rng.standard_normal()
            if filter_kind == 1:
                mekf_propagate_covariance(xh, P, belief, ws)
                mekf_update_heading(xh, P, psi, head_var, ws)
            else:
                complementary_heading(xh, psi, cfg[17:21], head_period * dt, ws)
        if filter_kind == 0:
            for i in range(n):
                meas[i] = x[i]
            for i in range(10):
                xh[i] = x[i]
            for i in range(6):
                xh[10 + i] = bias[i]
        else:
            for i in range(10):
                meas[i] = xh[i]
            for i in range(3):
                meas[10 + i] = gyro[i] - xh[10 + i]
            for i in range(13, n):
                meas[i] = x[i]
        record = k % stride == 0
        row = k // stride
        if record:
            if filter_kind == 1:
                mekf_propagate_covariance(xh, P, belief, ws)
            _record(x, xh, P, bias, filter_kind, with_nees, e, ws, states_out[row], est_out[row], sig_out[row],
                    err_out[row], nees_out, row)
            last_row = row
        controller_kernel(ctrl_kind, meas, ref_v[k], gains_v, model_v, ctrl)
        finite = True
        for i in range(5):
            if not np.isfinite(ctrl[i]):
                finite = False
        if not finite:
            info[0], info[1] = STATUS_NONFINITE, k
            if record:
                for i in range(5):
                    control_out[row, i] = control_out[row - 1, i] if row > 0 else 0.0
                for i in range(4):
                    thrust_out[row, i] = thrust_out[row - 1, i] if row > 0 else 0.0
            break
        if allocate_one(ctrl, A_inv, fmin, fmax, f) and k < steps:
            info[2] += 1
        if record:
            for i in range(5):
                control_out[row, i] = ctrl[i]
            for i in range(4):
                thrust_out[row, i] = f[i]
        if k == steps:
            break
        _rotor_inputs(f, plant, motors, speed_min, speed_max, u)
        quad_rk4_one(x, u, plant, wind_v[k] if wind_v.shape[0] > 1 else wind_v[0],
                     force_v[k] if force_v.shape[0] > 1 else force_v[0],
                     torque_v[k] if torque_v.shape[0] > 1 else torque_v[0], motors, dt, x_next, work)
        if not _state_ok(x_next):
            info[0], info[1] = STATUS_DIVERGED, k
            break
        for i in range(n):
            x_prev[i] = x[i]
            x[i] = x_next[i]
    for row in range(last_row + 1, states_out.shape[0]):
        states_out[row] = states_out[last_row]
        control_out[row] = control_out[last_row]
        thrust_out[row] = thrust_out[last_row]
        est_out[row] = est_out[last_row]
        sig_out[row] = sig_out[last_row]
        err_out[row] = err_out[last_row]
        nees_out[row] = nees_out[last_row]


@nb.njit(cache=True, error_model="numpy")
def _record(x, xh, P, bias, filter_kind, with_nees, e, ws, state_row, est_row, sig_row, err_row, nees_out, row):
    """Write one recorded row: truth, estimate, sigmas, error state and NEES."""
    for i in range(x.shape[0]):
        state_row[i] = x[i]
    for i in range(MEKF_STATE_DIM):
        est_row[i] = xh[i]
    mekf_error(xh, x[0:3], x[3:6], x[6:10], bias[0:3], bias[3:6], e, ws)
    for i in range(MEKF_ERROR_DIM):
        err_row[i] = e[i]
        sig_row[i] = np.sqrt(P[i, i]) if filter_kind == 1 else 0.0
    nees_out[row] = mekf_nees(P, e, ws) if filter_kind == 1 and with_nees else 0.0
