"""Ground-robot EKF and UKF: filterpy as the reference, Monte Carlo consistency, SPD covariances."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.estimation.consistency import chi2_bounds, consistency
from flatpilot.estimation.ekf import UnicycleEKF, landmark_model, motion_jacobians, unicycle_motion, wrap
from flatpilot.estimation.sensors import Odometry, PositionFix, RangeBearing
from flatpilot.estimation.ukf import UnicycleUKF

LANDMARKS = np.array([[2.0, 3.0], [6.0, -1.0], [-2.0, 4.0], [5.0, 5.0]])  # as the drive fixture's

P0 = np.diag([0.2, 0.2, 0.1]) ** 2


def _run(cls, data, odometry=None, position_noise=None, sensor=None, landmarks=True, gps=True, seed=1):
    """Filter every run of ``data``; returns NEES (M, K) and the filter."""
    x, M = data["x"], data["x"].shape[1]
    rng = np.random.default_rng(seed)
    x0 = x[0] - rng.standard_normal((M, 3)) * np.sqrt(np.diag(P0))
    f = cls(x0, P0, odometry or data["odometry"], position_noise=position_noise or data["fix"].noise,
            landmarks=LANDMARKS if landmarks else None, range_bearing=sensor or data["sensor"])
    nees, nis = [], []
    for k in range(len(data["u"])):
        f.predict(data["u_meas"][k], data["dt"])
        if gps and data["valid"][k + 1].any():
            nis.append(f.update_position(data["z"][k + 1], data["valid"][k + 1]))
        if landmarks and k % 5 == 4:
            f.update_landmarks(data["zl"][k + 1], data["vis"][k + 1])
        e = x[k + 1] - f.x
        e[:, 2] = wrap(e[:, 2])
        nees.append(np.einsum("ni,ni->n", e, np.linalg.solve(f.P, e[..., None])[..., 0]))
    return np.array(nees).T, f, np.array(nis).T


def test_ekf_matches_filterpy_step_by_step(drive):
    """The batched EKF reproduces filterpy's ExtendedKalmanFilter (Joseph update) to 1e-10."""
    filterpy = pytest.importorskip("filterpy.kalman")
    data = drive(runs=1, steps=120)
    mine = UnicycleEKF(data["x"][0, 0], P0, data["odometry"], position_noise=data["fix"].noise,
                       landmarks=LANDMARKS, range_bearing=data["sensor"])
    ref = filterpy.ExtendedKalmanFilter(dim_x=3, dim_z=2)
    ref.x, ref.P = data["x"][0, 0].copy(), P0.copy()
    for k in range(120):
        u = data["u_meas"][k, 0]
        F, L = motion_jacobians(ref.x[None], u[None], data["dt"])
        ref.F, ref.Q = F[0], mine.process_noise(u[None], L)[0]
        ref.predict_x = lambda u_: setattr(ref, "x", unicycle_motion(ref.x[None], u_[None], data["dt"])[0])
        ref.predict(u)
        ref.x[2] = wrap(ref.x[2])
        mine.predict(u, data["dt"])
        if data["valid"][k + 1, 0]:
            ref.update(data["z"][k + 1, 0], lambda x: np.eye(2, 3), lambda x: x[:2], R=np.eye(2) * data["fix"].noise ** 2)
            mine.update_position(data["z"][k + 1])
        for j, lm in enumerate(LANDMARKS):
            h = lambda x, lm=lm: landmark_model(x[None], lm)[0][0]
            H = lambda x, lm=lm: landmark_model(x[None], lm)[1][0]
            def residual(a, b):
                d = a - b
                d[1] = wrap(d[1])
                return d
            ref.update(data["zl"][k + 1, 0, j], H, h, R=np.diag([0.1 ** 2, 0.03 ** 2]), residual=residual)
            ref.x[2] = wrap(ref.x[2])
        mine.update_landmarks(data["zl"][k + 1])
        np.testing.assert_allclose(mine.x[0], ref.x, atol=1e-10)
        np.testing.assert_allclose(mine.P[0], ref.P, atol=1e-12)


@pytest.mark.parametrize("cls", [UnicycleEKF, UnicycleUKF])
def test_tuned_filter_nees_and_nis_inside_chi2_bounds(cls, drive):
    """100 runs: the run-averaged NEES (3 dof) and GPS NIS (2 dof) stay in the 95 % bounds."""
    nees, _, nis = _run(cls, drive())
    report = consistency(nees, 3)
    lo, hi = report["bounds"]
    assert lo < report["mean"] < hi
    assert report["inside"] > 0.85
    nis_report = consistency(nis, 2)
    assert nis_report["bounds"][0] < nis_report["mean"] < nis_report["bounds"][1]


@pytest.mark.parametrize("cls", [UnicycleEKF, UnicycleUKF])
def test_overconfident_filter_nees_far_above_bounds(cls, drive):
    """A filter told the odometry and landmarks are 10x better than they are is inconsistent."""
    data = drive()
    nees, _, _ = _run(cls, data, odometry=Odometry(0.005, 0.003, 0.003), sensor=RangeBearing(0.01, 0.003, 6.0, 20.0))
    lo, hi = chi2_bounds(3, nees.shape[0])
    assert nees.mean() > 3 * hi
    assert consistency(nees, 3)["inside"] < 0.2


@pytest.mark.parametrize("cls", [UnicycleEKF, UnicycleUKF])
def test_noise_free_estimation_error_goes_to_zero(cls, drive):
    """Exact odometry and fixes: the estimate converges onto the truth (the notes' limit)."""
    data = drive(runs=5, steps=400, odometry=Odometry(0.0, 0.0, 0.0), fix=PositionFix(rate=20.0, noise=0.0),
                 sensor=RangeBearing(0.0, 0.0, 6.0, 20.0))
    x = data["x"]
    f = cls(x[0] + [0.3, -0.2, 0.1], P0, Odometry(1e-3, 1e-3, 0.0), position_noise=1e-3,
            landmarks=LANDMARKS, range_bearing=RangeBearing(1e-3, 1e-3, 6.0, 20.0))
    errors = [np.abs(wrap(x[0] - f.x)).max()]
    for k in range(len(data["u"])):
        f.predict(data["u_meas"][k], data["dt"])
        f.update_position(data["z"][k + 1], data["valid"][k + 1])
        if k % 10 == 9:
            f.update_landmarks(data["zl"][k + 1], data["vis"][k + 1])
        errors.append(np.abs(wrap(x[k + 1] - f.x)).max())
    assert errors[0] > 0.1 and max(errors[-50:]) < 1e-6


@given(st.floats(1e-4, 1.0), st.floats(1e-2, 1e2), st.integers(0, 2 ** 31))
def test_joseph_update_keeps_covariance_spd(meas_noise, prior_scale, seed):
    """Mixed scales (a near-perfect fix on a wide prior, condition numbers up to 1e10, inverted
    headings): P stays symmetric positive definite through fix and landmark updates."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((3, 3))
    P = prior_scale * (A @ A.T + 1e-3 * np.eye(3))
    for cls in (UnicycleEKF, UnicycleUKF):
        f = cls(rng.standard_normal(3), P, Odometry(), position_noise=meas_noise,
                landmarks=LANDMARKS, range_bearing=RangeBearing(meas_noise, meas_noise, 1e9, 1.0))
        f.update_position(rng.standard_normal((1, 2)))
        f.update_landmarks(np.column_stack([np.full(4, 3.0), rng.uniform(-3, 3, 4)])[None])
        assert np.allclose(f.P, f.P.swapaxes(1, 2))
        assert np.all(np.linalg.eigvalsh(f.P) > 0)


def test_ukf_and_ekf_agree_when_nearly_linear(drive):
    """Small uncertainty makes the models nearly linear: the two filters coincide closely."""
    data = drive(runs=3, steps=100)
    small = np.diag([1e-3, 1e-3, 1e-3]) ** 2
    e = UnicycleEKF(data["x"][0], small, Odometry(1e-3, 1e-3, 0.0), position_noise=1e-3)
    u = UnicycleUKF(data["x"][0], small, Odometry(1e-3, 1e-3, 0.0), position_noise=1e-3)
    for k in range(100):
        for f in (e, u):
            f.predict(data["u"][k], data["dt"])
            f.update_position(data["x"][k + 1, :, :2])
    np.testing.assert_allclose(e.x, u.x, atol=1e-7)
    np.testing.assert_allclose(e.P, u.P, rtol=1e-3, atol=1e-12)


def test_bad_inputs_name_the_argument():
    with pytest.raises(InvalidInput, match="P0"):
        UnicycleEKF([0, 0, 0], -np.eye(3), Odometry())
    with pytest.raises(InvalidInput, match="odometry.v_noise"):
        Odometry(v_noise=-0.1)
    with pytest.raises(InvalidInput, match="range_bearing"):
        UnicycleEKF([0, 0, 0], np.eye(3), Odometry(), landmarks=LANDMARKS)
    f = UnicycleEKF([0, 0, 0], np.eye(3), Odometry())
    with pytest.raises(InvalidInput, match="position_noise"):
        f.update_position([[0.0, 0.0]])
    with pytest.raises(InvalidInput, match="u:"):
        f.predict([1.0, 2.0, 3.0], 0.1)
    with pytest.raises(InvalidInput, match="dt"):
        f.predict([1.0, 0.0], 0.0)
