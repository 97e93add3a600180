"""Estimation plots: 3-sigma bands drawn from the filter's sigmas, ellipses from the covariance."""

import numpy as np
import pytest

from flatpilot.control import SE3Controller
from flatpilot.errors import InvalidInput
from flatpilot.estimation.ellipses import covariance_ellipse, ellipse_points
from flatpilot.estimation.flight import fly_on_estimates
from flatpilot.sim import Hover
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.viz.estimation import nees_bounds, plot_ellipses, plot_estimate


def test_estimate_plot_bands_are_three_sigma(tmp_path):
    p = preset("hummingbird")
    run = fly_on_estimates(Quadrotor(p), SE3Controller(p), Hover([0, 0, 1.0]), duration=0.5, seed=2)
    fig = plot_estimate(run, tmp_path / "est.png")
    assert (tmp_path / "est.png").stat().st_size > 0
    true_x, est_x = fig.axes[0].lines[0].get_ydata(), fig.axes[0].lines[1].get_ydata()
    np.testing.assert_array_equal(true_x, run.simulation.positions[:, 0])
    np.testing.assert_array_equal(est_x, run.estimates[:, 0])
    band = fig.axes[1].collections[0].get_paths()[0].vertices     # x position error: +-3 sigma
    assert np.isclose(band[:, 1].max(), 3 * run.sigmas[:, 0].max())
    assert np.isclose(band[:, 1].min(), -3 * run.sigmas[:, 0].max())
    nees_lines = fig.axes[3].lines
    np.testing.assert_array_equal(nees_lines[0].get_ydata(), np.maximum(run.nees, 1e-6))
    assert [line.get_ydata()[0] for line in nees_lines[2:]] == pytest.approx(list(nees_bounds(15)))
    with pytest.raises(InvalidInput, match="vehicle"):
        plot_estimate(run, vehicle=3)


def test_ellipse_outline_is_the_n_sigma_contour_of_the_covariance():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(2, 2))
    P = A @ A.T + 0.1 * np.eye(2)
    pts = ellipse_points([1.0, -2.0], P, n_sigma=3.0) - [1.0, -2.0]
    np.testing.assert_allclose(np.einsum("ki,ij,kj->k", pts, np.linalg.inv(P), pts), 9.0)
    axes, angle = covariance_ellipse(P, n_sigma=1.0)
    np.testing.assert_allclose(axes ** 2, np.linalg.eigvalsh(P)[::-1])
    R = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    axes_r, angle_r = covariance_ellipse(R @ P @ R.T)
    np.testing.assert_allclose(axes_r, axes)
    assert np.isclose(np.cos(2 * (angle_r - angle - 0.3)), 1.0)
    with pytest.raises(InvalidInput, match="symmetric"):
        covariance_ellipse(np.array([[1.0, 0.5], [0.0, 1.0]]))


def test_ellipse_plot_draws_one_ellipse_per_interval():
    t = np.linspace(0, 2, 41)
    truth = np.column_stack([t, np.sin(t), np.zeros_like(t)])
    P = np.broadcast_to(np.diag([0.01, 0.04, 0.001]), (41, 3, 3))
    fig = plot_ellipses(truth, truth, P, every=10)
    assert len(fig.axes[0].lines) == 2 + 5 + 1
    with pytest.raises(InvalidInput, match="every"):
        plot_ellipses(truth, truth, P, every=0)
