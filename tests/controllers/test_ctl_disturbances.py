"""Gauss-Markov and Dryden gusts (variance, correlation, direction, seeds), model mismatch, and the extended metrics."""

import numpy as np
import pytest

from flatpilot.control import SE3Controller
from flatpilot.errors import InvalidInput
from flatpilot.geometry import euler_zxy_to_rotmat, rotmat_to_quat
from flatpilot.sim import Disturbances, Hover, simulate
from flatpilot.sim.disturbances import mismatched_model
from flatpilot.vehicles import Quadrotor, preset

T = np.arange(4001) * 0.01


def _gusts(**kw):
    d = Disturbances(wind=[3.0, 4.0, 0.0], gust_std=0.8, gust_model="dryden", gust_length_scale=10.0, seed=7, **kw)
    return d, d.sample(T, n_vehicles=400)["wind"] - d.wind


def _corr(x, lag):
    return np.mean(x[:, :-lag] * x[:, lag:]) if lag else np.mean(x * x)


def test_dryden_gusts_have_the_variance_and_correlation_of_the_spectra():
    d, g = _gusts()
    tau = d.dryden_time_constant
    assert tau == pytest.approx(10.0 / 5.0)  # L / |wind|
    along, across = np.array([0.6, 0.8, 0.0]), np.array([-0.8, 0.6, 0.0])
    u, v, w = g @ along, g @ across, g[..., 2]
    for comp in (u, v, w):
        assert np.std(comp) == pytest.approx(0.8, rel=0.05)
    for lag_s in (0.5, 1.0, 3.0):
        lag = int(round(lag_s / 0.01))
        # first order: exp(-r / tau); Dryden lateral / vertical: (1 - r / (2 tau)) exp(-r / tau)
        assert _corr(u, lag) / _corr(u, 0) == pytest.approx(np.exp(-lag_s / tau), abs=0.04)
        for comp in (v, w):
            assert _corr(comp, lag) / _corr(comp, 0) == pytest.approx((1 - lag_s / (2 * tau)) * np.exp(-lag_s / tau), abs=0.04)


@pytest.mark.parametrize("grid", ["uniform", "uneven"])
def test_gauss_markov_gusts_are_stationary_with_the_exponential_correlation(grid):
    """Started in the stationary law, the AR(1) keeps variance sigma^2 at every sample and correlates
    as exp(-|t - s| / T), on an even grid and on one whose steps change (a stretched clock)."""
    t = T if grid == "uniform" else 40.0 * (T / 40.0) ** 1.5
    d = Disturbances(wind=[1.0, 0.0, 0.0], gust_std=0.5, gust_time_constant=0.7, seed=3)
    g = d.sample(t, n_vehicles=1000)["wind"] - d.wind
    for k in (0, 10, 2000, 4000):
        assert np.std(g[:, k]) == pytest.approx(0.5, rel=0.06)
    for i, j in ((100, 130), (3000, 3020)):
        rho = np.mean(g[:, i] * g[:, j]) / 0.25
        assert rho == pytest.approx(np.exp(-(t[j] - t[i]) / 0.7), abs=0.06)


def test_dryden_gusts_are_seeded_and_validated():
    a, b = _gusts()[1], _gusts()[1]
    np.testing.assert_array_equal(a, b)
    with pytest.raises(InvalidInput, match="gust_model"):
        Disturbances(gust_model="von-karman")
    with pytest.raises(InvalidInput, match="gust_length_scale"):
        Disturbances(gust_length_scale=0.0)


def test_mass_mismatch_leaves_the_predicted_height_offset():
    """The controller believes m_hat = m / 1.2: in steady hover k_x e_z = (m_hat - m) g."""
    p = preset("hummingbird")
    model = mismatched_model(p, mass_scale=1 / 1.2, inertia_scale=0.8)
    ctrl = SE3Controller(model)
    res = simulate(Quadrotor(p), ctrl, Hover([0, 0, 1.0]), duration=8.0, dt=0.002)
    assert res.status
    expected = (model.mass - p.mass) * p.gravity / ctrl.k_x
    assert res.positions[-1, 2] - 1.0 == pytest.approx(expected, rel=1e-3)
    with pytest.raises(InvalidInput, match="mass_scale"):
        mismatched_model(p, mass_scale=0.0)


def test_metrics_attitude_error_effort_and_saturation():
    p = preset("crazyflie")
    quad = Quadrotor(p)
    x0 = quad.hover_state([0, 0, 1.0])
    x0[6:10] = rotmat_to_quat(euler_zxy_to_rotmat(np.pi / 3, 0.0, 0.0))  # 60 degrees of roll at the set point
    res = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=2.0, dt=0.002, initial_state=x0)
    m = res.metrics()
    assert np.arccos(1 - res.psi[0]) == pytest.approx(np.pi / 3, rel=1e-9)  # Psi = 1 - cos(angle)
    assert m["max_attitude_error"] == pytest.approx(np.arccos(1 - res.psi.max()))
    assert m["max_attitude_error"] >= np.pi / 3
    assert m["saturated_time"] == pytest.approx(m["saturated_fraction"] * 2.0) and m["saturated_time"] > 0
    assert m["peak_rotor_thrust"] == pytest.approx(res.rotor_thrusts.max())
    assert m["moment_effort"] == pytest.approx(np.trapezoid((res.wrench[:, 1:] ** 2).sum(1), res.time))
    assert m["thrust_effort"] == pytest.approx(np.trapezoid(res.wrench[:, 0] ** 2, res.time))
    assert 0 < m["rms_attitude_error"] < m["max_attitude_error"]
