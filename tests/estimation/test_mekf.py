"""The multiplicative EKF: Jacobians against finite differences, Monte Carlo consistency in closed
loop, convergence without noise, determinism, bad input."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from flatpilot.control import SE3Controller
from flatpilot.errors import InvalidInput
from flatpilot.estimation._so3 import quat_exp, quat_multiply, quat_rotmat, yaw_zxy
from flatpilot.estimation.consistency import chi2_bounds, consistency
from flatpilot.estimation.flight import EstimatorSpec, QuadSensors, fly_on_estimates
from flatpilot.estimation.mekf import (
    mekf_error, mekf_predict, mekf_propagate_covariance, mekf_propagate_state, mekf_update_heading, mekf_workspace,
)
from flatpilot.estimation.sensors import HeadingFix, Imu, PositionFix, imu_for_preset
from flatpilot.sim import Hover
from flatpilot.vehicles import Quadrotor, preset

G = 9.81


def _random_state(rng, inverted=False):
    x = np.zeros(16)
    x[0:6] = rng.normal(size=6)
    q = rng.normal(size=4)
    x[6:10] = q / np.linalg.norm(q)
    if inverted:  # upside down: body z along -world z
        x[6:10] = [1.0, 0.0, 0.0, 0.0]
    x[10:16] = 0.05 * rng.normal(size=6)
    return x


def _plus(x, d):
    """The state ``x (+) d`` for an error-state vector ``d`` (15,)."""
    y = x.copy()
    y[0:6] += d[0:6]
    y[10:16] += d[9:15]
    dq, q = np.empty(4), np.empty(4)
    quat_exp(d[6:9].copy(), dq)
    quat_multiply(x[6:10].copy(), dq, q)
    y[6:10] = q / np.linalg.norm(q)
    return y


def _minus(y, x):
    e, ws = np.empty(15), mekf_workspace()
    mekf_error(x, y[0:3].copy(), y[3:6].copy(), y[6:10].copy(), y[10:13].copy(), y[13:16].copy(), e, ws)
    return e


@given(st.integers(0, 2 ** 31), st.booleans(), st.integers(1, 5))
def test_covariance_propagation_is_the_finite_difference_jacobian(seed, inverted, substeps):
    """F P F^T from the kernel equals J P J^T to first order in the interval, J the numerical
    Jacobian of the error-state map (perturb the state, propagate both with the same IMU samples,
    take the error), over one or several accumulated IMU steps, for any attitude (upside down too)."""
    rng = np.random.default_rng(seed)
    x = _random_state(rng, inverted)
    dt = 0.002
    imu = [(rng.normal(size=3), rng.normal(size=3) + [0, 0, G]) for _ in range(substeps)]

    def propagate(x0):
        y, ws = x0.copy(), mekf_workspace()
        for gyro, accel in imu:
            mekf_propagate_state(y, gyro, accel, G, dt, ws)
        return y, ws

    y, ws = propagate(x)
    J = np.empty((15, 15))
    eps = 1e-6
    for i in range(15):
        d = np.zeros(15)
        d[i] = eps
        J[:, i] = (_minus(propagate(_plus(x, d))[0], y) - _minus(propagate(_plus(x, -d))[0], y)) / (2 * eps)
    A = rng.normal(size=(15, 15))
    P = A @ A.T
    P_kernel = P.copy()
    mekf_propagate_covariance(y, P_kernel, np.zeros(4), ws)
    T = substeps * dt
    # first order in T: the neglected terms are O(T^2 |f| |w|); a wrong first-order block errs by O(T |f|)
    np.testing.assert_allclose(P_kernel, J @ P @ J.T, atol=50 * T * T * np.abs(P).max())


@given(st.integers(0, 2 ** 31), st.booleans())
def test_heading_jacobian_is_the_finite_difference(seed, inverted):
    """The analytic d(psi)/d(theta) in the heading update against central differences."""
    rng = np.random.default_rng(seed)
    x = _random_state(rng, inverted)
    R = np.empty((3, 3))

    def yaw(d):
        quat_rotmat(_plus(x, d)[6:10], R)
        return yaw_zxy(R)

    num = np.array([((yaw(e) - yaw(-e) + np.pi) % (2 * np.pi) - np.pi) / 2e-7 for e in np.eye(15) * 1e-7])
    quat_rotmat(x[6:10], R)
    a, b = R[0, 1], R[1, 1]
    if a * a + b * b < 1e-3:
        return  # yaw undefined at the Z-X-Y singularity (body y vertical)
    P = np.eye(15) * 1e-2
    xh = x.copy()
    ws = mekf_workspace()
    nis = mekf_update_heading(xh, P, yaw(np.zeros(15)) + 1e-3, 1e-2, ws)
    # one scalar update with P = 0.01 I and r = 0.01: nis = 1e-6 / (0.01 |h|^2 + 0.01)
    np.testing.assert_allclose(nis, 1e-6 / (1e-2 * num @ num + 1e-2), rtol=1e-5)


def test_predict_matches_propagating_state_then_covariance():
    rng = np.random.default_rng(3)
    x = _random_state(rng)
    P = np.eye(15) * 0.1
    x2, P2 = x.copy(), P.copy()
    noise = np.array([1e-4, 1e-3, 1e-8, 1e-6])
    ws, ws2 = mekf_workspace(), mekf_workspace()
    mekf_predict(x, P, np.ones(3), np.array([0, 0, G]), noise, G, 0.01, ws)
    mekf_propagate_state(x2, np.ones(3), np.array([0, 0, G]), G, 0.01, ws2)
    mekf_propagate_covariance(x2, P2, noise, ws2)
    np.testing.assert_array_equal(x, x2)
    np.testing.assert_array_equal(P, P2)


P_HB = preset("hummingbird")
EXACT = QuadSensors(position=PositionFix(rate=100.0, noise=0.002, latency=0.0, dropout=0.0))


def _fleet(n, spec, sensors=EXACT, duration=4.0, seed=0, record_every=25):
    return fly_on_estimates([Quadrotor(P_HB)] * n, SE3Controller(P_HB), Hover([0.0, 0.0, 1.0]), duration=duration,
                            sensors=sensors, estimator=spec, seed=seed, record_every=record_every)


def test_tuned_mekf_nees_inside_chi2_bounds_in_closed_loop():
    """40 seeded flights hovering on their estimates: the run-averaged NEES (15 dof) is inside the
    95 % bounds at most times and on average."""
    run = _fleet(40, EstimatorSpec())
    assert np.all(run.simulation.status_codes == 0)
    report = consistency(run.nees_batch.T, 15)
    lo, hi = report["bounds"]
    assert lo < report["mean"] < hi
    assert report["inside"] > 0.85


def test_overconfident_mekf_nees_far_outside():
    """The same flights with a filter that believes a 10x better IMU and fix: NEES explodes."""
    true = imu_for_preset("hummingbird")
    believed = Imu(true.gyro_noise / 10, true.accel_noise / 10, true.gyro_bias_walk / 10, true.accel_bias_walk / 10,
                   true.gyro_bias_initial, true.accel_bias_initial)
    run = _fleet(20, EstimatorSpec(imu=believed, position_noise=0.0002))
    _, hi = chi2_bounds(15, 20)
    assert run.nees_batch[10:].mean() > 3 * hi


def test_noise_free_estimate_converges_to_the_truth():
    """Exact IMU (no noise, no bias), exact fixes: an initial error of centimetres and degrees
    decays toward zero (the notes' lim e = 0) in every direction a hover makes observable:
    position, velocity, yaw, gyro bias, and the specific-force error ``db_a + g e3 x dtheta``
    (roll and pitch trade against the horizontal accelerometer bias while hovering)."""
    quiet = QuadSensors(imu=Imu(0.0, 0.0, 0.0, 0.0), position=PositionFix(rate=100.0, noise=0.0),
                        heading=HeadingFix(rate=50.0, noise=0.0))
    spec = EstimatorSpec(initial_position_std=0.05, initial_velocity_std=0.05, initial_attitude_std=0.05)
    run = _fleet(4, spec, sensors=quiet, duration=6.0)
    e0, e = run.errors_batch[0], run.errors_batch[-1]
    assert np.abs(e0[:, 0:9]).max() > 1e-2
    assert np.abs(e[:, 0:6]).max() < 1e-5
    assert np.abs(e[:, 8]).max() < 1e-4 and np.abs(e[:, 9:12]).max() < 1e-4
    assert np.abs(e[:, 12:15] + np.cross([0.0, 0.0, G], e[:, 6:9])).max() < 5e-4


def test_a_vehicle_flies_the_same_alone_and_in_a_batch():
    alone = _fleet(1, "mekf", duration=1.0, seed=7)
    batch = _fleet(3, "mekf", duration=1.0, seed=7)
    again = _fleet(3, "mekf", duration=1.0, seed=7)
    np.testing.assert_array_equal(alone.estimates_batch[:, 0], batch.estimates_batch[:, 0])
    np.testing.assert_array_equal(batch.estimates_batch, again.estimates_batch)
    assert not np.array_equal(batch.estimates_batch[:, 0], batch.estimates_batch[:, 1])


def test_filters_are_registered_estimator_kinds_of_simulate():
    """simulate(..., estimator=QuadFilter(...)) flies on the estimate and records it after the state."""
    from flatpilot.estimation.flight import EXTRA_OUTPUTS, ComplementaryFilter, QuadFilter
    from flatpilot.estimation.sensors import imu_for_preset
    from flatpilot.sim import simulate
    from flatpilot.sim.kinds import estimator_kind

    imu = imu_for_preset("hummingbird")
    for cls, name in ((QuadFilter, "mekf"), (ComplementaryFilter, "complementary")):
        spec = EstimatorSpec(kind=name)
        est = cls(spec, QuadSensors(), imu, 0.002, 9.81, 0, 1, True)
        assert estimator_kind(est).name == name
        res = simulate(Quadrotor(P_HB), SE3Controller(P_HB), Hover([0, 0, 1.0]), duration=0.2, estimator=est)
        assert res.estimates.shape == (101, 13 + EXTRA_OUTPUTS)
        assert not np.array_equal(res.estimates[:, :3], res.states[:, :3])      # the controller saw the estimate
        assert np.abs(res.estimates[:, :3] - res.states[:, :3]).max() < 0.1


@pytest.mark.parametrize("kind, tolerance", [("mekf", 0.03), ("complementary", 0.08)])
def test_filters_fly_a_hover_on_estimates(kind, tolerance):
    """Default sensors (biased IMU): both filters hold the hover; the complementary filter, which
    does not estimate the accelerometer bias, less tightly."""
    run = _fleet(2, kind, sensors=QuadSensors(), duration=5.0, record_every=50)
    assert np.all(run.simulation.status_codes == 0)
    final = np.linalg.norm(run.simulation.positions[-1] - [0, 0, 1], axis=-1)
    assert np.all(final < tolerance)
    assert np.all(run.estimation_rmse() < 0.02)


def test_bad_input_names_the_key():
    with pytest.raises(InvalidInput, match="imu.gyro_noise"):
        Imu(-1.0, 0.0, 0.0, 0.0)
    with pytest.raises(InvalidInput, match="position.rate"):
        PositionFix(rate=0.0)
    with pytest.raises(InvalidInput, match="heading.noise"):
        HeadingFix(noise=-0.1)
    with pytest.raises(InvalidInput, match="position.dropout"):
        PositionFix(dropout=1.0)
    with pytest.raises(InvalidInput, match="estimator.kind.*ground robots"):
        EstimatorSpec(kind="ekf")
    with pytest.raises(InvalidInput, match="position.rate: 1000.0 Hz is above the loop rate 500 Hz"):
        _fleet(1, "mekf", sensors=QuadSensors(position=PositionFix(rate=1000.0)), duration=0.1)
    with pytest.raises(InvalidInput, match="heading.rate"):
        _fleet(1, "mekf", sensors=QuadSensors(heading=HeadingFix(rate=600.0)), duration=0.1)
