"""Shared helpers: a unicycle Monte Carlo with seeded sensors, and the built-in scenarios on
estimates flown once per session with their reports written."""

import numpy as np
import pytest

from flatpilot.estimation.ekf import unicycle_motion, wrap
from flatpilot.estimation.sensors import Odometry, PositionFix, RangeBearing, odometry_samples, position_fixes, \
    range_bearing_samples

LANDMARKS = np.array([[2.0, 3.0], [6.0, -1.0], [-2.0, 4.0], [5.0, 5.0]])


def unicycle_truth(runs, steps, dt, rng):
    """True poses (K + 1, M, 3) and inputs (K, M, 2) of a weaving drive from the origin."""
    t = np.arange(steps) * dt
    u = np.stack([1.0 + 0.3 * np.sin(0.5 * t), 0.4 * np.sin(0.3 * t)], axis=1)
    u = np.broadcast_to(u[:, None], (steps, runs, 2)).copy()
    x = np.zeros((steps + 1, runs, 3))
    for k in range(steps):
        x[k + 1] = unicycle_motion(x[k], u[k], dt)
    x[..., 2] = wrap(x[..., 2])
    return x, u


@pytest.fixture
def drive():
    """A seeded Monte Carlo data set: truth, odometry, GPS fixes and landmark sightings."""
    def make(runs=100, steps=300, dt=0.05, seed=0, odometry=Odometry(0.05, 0.03, 0.03),
             fix=PositionFix(rate=2.0, noise=0.3), sensor=RangeBearing(0.1, 0.03, 6.0, 20.0)):
        rng = np.random.default_rng(seed)
        x, u = unicycle_truth(runs, steps, dt, rng)
        u_meas = odometry_samples(u, odometry, rng)
        z, valid = position_fixes(x[..., :2], dt, fix, rng)
        zl, vis = range_bearing_samples(x, LANDMARKS, sensor, rng)
        return dict(landmarks=LANDMARKS, x=x, u=u, u_meas=u_meas, z=z, valid=valid, zl=zl, vis=vis, dt=dt,
                    odometry=odometry, fix=fix, sensor=sensor, rng=rng)
    return make


def _flown_with_report(name, tmp_path_factory):
    from flatpilot.scenario import builtin_scenario
    from flatpilot.scenario.pipeline import fly
    from flatpilot.scenario.report import write_report

    report = fly(builtin_scenario(name))
    folder = write_report(report, tmp_path_factory.mktemp(name) / "report", animation=False)
    return report, folder


@pytest.fixture(scope="session")
def rubble_ekf(tmp_path_factory):
    """The built-in rubble-ekf flown once: (FlightReport, report folder)."""
    return _flown_with_report("rubble-ekf", tmp_path_factory)


@pytest.fixture(scope="session")
def warehouse_ekf(tmp_path_factory):
    """The built-in warehouse-ekf driven once: (FlightReport, report folder)."""
    return _flown_with_report("warehouse-ekf", tmp_path_factory)
